#include "api/build_params_json.h"

#include <gtest/gtest.h>

namespace mg::api {
namespace {

TEST(BuildParamsJson, RoundTrip) {
  graph::BuildParams p;
  p.fps = 60;
  p.window_s = 0.25;
  p.threshold = 0.05;
  p.contacts = false;
  p.mode = graph::BuildMode::kCandidates;
  p.knn = 16;
  p.image_size = 256;
  p.up_axis = core::UpAxis::kZ;
  EXPECT_EQ(BuildParamsToJson(p)["up_axis"], "z");
  auto back = BuildParamsFromJson(BuildParamsToJson(p));
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->fps, 60);
  EXPECT_EQ(back->window_s, 0.25);
  ASSERT_TRUE(back->threshold.has_value());
  EXPECT_EQ(*back->threshold, 0.05);
  EXPECT_FALSE(back->contacts);
  EXPECT_EQ(back->mode, graph::BuildMode::kCandidates);
  EXPECT_EQ(back->knn, 16);
  EXPECT_EQ(back->image_size, 256);
  EXPECT_EQ(back->up_axis, core::UpAxis::kZ);

  p.threshold.reset();
  const Json j = BuildParamsToJson(p);
  EXPECT_EQ(j["threshold"], "auto");
  auto auto_back = BuildParamsFromJson(j);
  ASSERT_TRUE(auto_back.ok());
  EXPECT_FALSE(auto_back->threshold.has_value());
}

TEST(BuildParamsJson, ThresholdNullIsAuto) {
  auto p = BuildParamsFromJson(Json::parse(R"({"threshold": null})"));
  ASSERT_TRUE(p.ok());
  EXPECT_FALSE(p->threshold.has_value());
}

TEST(BuildParamsJson, EmptyObjectGivesDefaults) {
  auto p = BuildParamsFromJson(Json::object());
  ASSERT_TRUE(p.ok());
  const graph::BuildParams d;
  EXPECT_EQ(p->fps, d.fps);
  EXPECT_EQ(p->window_s, d.window_s);
  EXPECT_EQ(p->contacts, d.contacts);
  EXPECT_EQ(p->up_axis, core::UpAxis::kAuto);
}

// Absent fields come from the caller's defaults (the server's, e.g. serve --up z);
// present ones override them.
TEST(BuildParamsJson, AbsentFieldsTakeTheGivenDefaults) {
  graph::BuildParams defaults;
  defaults.up_axis = core::UpAxis::kZ;
  defaults.fps = 60;
  auto p = BuildParamsFromJson(Json::parse(R"({"knn": 7})"), "params", defaults);
  ASSERT_TRUE(p.ok()) << p.error().message;
  EXPECT_EQ(p->up_axis, core::UpAxis::kZ);
  EXPECT_EQ(p->fps, 60);
  EXPECT_EQ(p->knn, 7);
  auto y = BuildParamsFromJson(Json::parse(R"({"up_axis": "y"})"), "params", defaults);
  ASSERT_TRUE(y.ok());
  EXPECT_EQ(y->up_axis, core::UpAxis::kY);
}

TEST(BuildParamsJson, Errors) {
  auto e = [](const char* text) {
    auto p = BuildParamsFromJson(Json::parse(text));
    EXPECT_FALSE(p.ok()) << text;
    return p.ok() ? std::string("ok") : p.error().message;
  };
  EXPECT_EQ(e(R"({"fps": "30"})"), "params.fps: expected number, got string");
  EXPECT_EQ(e(R"({"threshold": "high"})"), "params.threshold: expected number or \"auto\", got string");
  EXPECT_EQ(e(R"({"mode": "fast"})"), "params.mode: expected auto, dense or candidates, got 'fast'");
  EXPECT_EQ(e(R"({"knn": 2.5})"), "params.knn: expected integer, got 2.5");
  EXPECT_EQ(e(R"({"up_axis": "x"})"), "params.up_axis: expected auto, y or z, got 'x'");
  EXPECT_EQ(e(R"({"up_axis": 1})"), "params.up_axis: expected string, got number");
  EXPECT_EQ(e(R"({"fsp": 30})").rfind("params.fsp: unknown field", 0), 0u);
  // Ranges come from graph::ValidateBuildParams.
  EXPECT_EQ(e(R"({"fps": 0})"), "params.fps: expected 1..240, got 0");
  EXPECT_EQ(e("[]"), "params: expected object, got array");
}

}  // namespace
}  // namespace mg::api
