#include "api/graph_info.h"

#include <gtest/gtest.h>

namespace mg::api {
namespace {

TEST(GraphInfoJson, RoundTripOfMetadata) {
  GraphInfo info;
  info.id = "abcdefghij01";
  info.name = "walks";
  info.status = GraphStatus::kFailed;
  info.progress = 0.25;
  info.error = "interrupted by restart";
  info.clips = {"c00000000001", "c00000000002"};
  info.origin = "clips";
  info.params.fps = 24;
  info.created_at = "2024-01-01T00:00:00.000Z";
  info.finished_at = "2024-01-01T00:00:01.000Z";
  graph::BuildReport report;
  report.nodes = 7;
  info.report = report;
  const Json j = GraphInfoToJson(info);
  EXPECT_EQ(j["status"], "failed");
  EXPECT_EQ(j["stats"]["nodes"], 7);
  auto back = GraphInfoFromJson(j, "graphs/x.json");
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->id, info.id);
  EXPECT_EQ(back->name, info.name);
  EXPECT_EQ(back->status, GraphStatus::kFailed);
  EXPECT_EQ(back->progress, 0.25);
  EXPECT_EQ(back->error, info.error);
  EXPECT_EQ(back->clips, info.clips);
  EXPECT_EQ(back->origin, "clips");
  EXPECT_EQ(back->params.fps, 24);
  EXPECT_EQ(back->created_at, info.created_at);
  EXPECT_EQ(back->finished_at, info.finished_at);
  EXPECT_FALSE(back->report.has_value());  // stats come from the graph file
}

TEST(GraphInfoJson, RefusesBadIdsAndStatus) {
  GraphInfo info;
  info.id = "abcdefghij01";
  info.name = "g";
  Json j = GraphInfoToJson(info);
  j["id"] = "../../etc/passwd";
  auto r = GraphInfoFromJson(j, "graphs/x.json");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("not a graph id"), std::string::npos);
  j["id"] = "abcdefghij01";
  j["status"] = "done";
  r = GraphInfoFromJson(j, "graphs/x.json");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "graphs/x.json.status: expected building, ready or failed, got 'done'");
}

TEST(ParseGraphCreateRequest, EmptyBodyAndFields) {
  auto empty = ParseGraphCreateRequest("  \n");
  ASSERT_TRUE(empty.ok());
  EXPECT_FALSE(empty->name.has_value());
  EXPECT_FALSE(empty->clips.has_value());

  auto full = ParseGraphCreateRequest(R"({"name": "run-1", "clips": ["abcdefghij01", "07_01"], "params": {"fps": 24}})");
  ASSERT_TRUE(full.ok()) << full.error().message;
  EXPECT_EQ(*full->name, "run-1");
  ASSERT_EQ(full->clips->size(), 2u);
  EXPECT_EQ(full->params.fps, 24);
}

// A relative threshold over 0.5 bl (a value meant in file units, "4") is refused
// before the build is queued, saying what the number is relative to; 0.5 is the
// largest taken, auto and null are the automatic one.
TEST(ParseGraphCreateRequest, ThresholdOverHalfABodyLengthIsRefused) {
  auto big = ParseGraphCreateRequest(R"({"params": {"threshold": 4}})");
  ASSERT_FALSE(big.ok());
  EXPECT_EQ(big.error().message.rfind("params.threshold: 4 is relative to the body length (bl)", 0), 0u)
      << big.error().message;
  EXPECT_NE(big.error().message.find("expected (0, 0.5]"), std::string::npos);
  EXPECT_FALSE(ParseGraphCreateRequest(R"({"params": {"threshold": 0.5000001}})").ok());
  EXPECT_FALSE(ParseGraphCreateRequest(R"({"params": {"threshold": 0}})").ok());
  EXPECT_FALSE(ParseGraphCreateRequest(R"({"params": {"threshold": -0.1}})").ok());
  for (const char* ok : {R"({"params": {"threshold": 0.5}})", R"({"params": {"threshold": 0.04}})",
                         R"({"params": {"threshold": "auto"}})", R"({"params": {"threshold": null}})"})
    EXPECT_TRUE(ParseGraphCreateRequest(ok).ok()) << ok;
}

// The server's build defaults (mograph serve --up z) fill what the body leaves out.
TEST(ParseGraphCreateRequest, ServerDefaultsFillAbsentParams) {
  graph::BuildParams defaults;
  defaults.up_axis = core::UpAxis::kZ;
  for (const char* body : {"", "{}", R"({"params": {"fps": 24}})"}) {
    auto r = ParseGraphCreateRequest(body, Limits{}, defaults);
    ASSERT_TRUE(r.ok()) << body << ": " << r.error().message;
    EXPECT_EQ(r->params.up_axis, core::UpAxis::kZ) << body;
  }
  auto y = ParseGraphCreateRequest(R"({"params": {"up_axis": "y"}})", Limits{}, defaults);
  ASSERT_TRUE(y.ok());
  EXPECT_EQ(y->params.up_axis, core::UpAxis::kY);
  auto none = ParseGraphCreateRequest("{}");
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->params.up_axis, core::UpAxis::kAuto);
}

TEST(ParseGraphCreateRequest, Errors) {
  auto e = [](const char* body) {
    auto r = ParseGraphCreateRequest(body);
    EXPECT_FALSE(r.ok()) << body;
    return r.ok() ? std::string("ok") : r.error().message;
  };
  EXPECT_EQ(e(R"({"name": 3})"), "name: expected string, got number");
  EXPECT_NE(e(R"({"name": "a b"})").find("name: expected 1..64 characters"), std::string::npos);
  EXPECT_EQ(e(R"({"clips": "all"})"), "clips: expected array of clip ids or names, got string");
  EXPECT_EQ(e(R"({"clips": [1]})"), "clips[0]: expected string, got number");
  EXPECT_NE(e(R"({"clips": ["../x"]})").find("clips[0]: expected 1..64 characters"), std::string::npos);
  EXPECT_EQ(e(R"({"params": {"fps": "fast"}})"), "params.fps: expected number, got string");
  EXPECT_EQ(e(R"({"parms": {}})").rfind("parms: unknown field", 0), 0u);
  EXPECT_NE(e("{").find("malformed JSON"), std::string::npos);
}

}  // namespace
}  // namespace mg::api
