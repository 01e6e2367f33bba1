#include "api/json_fields.h"

#include <gtest/gtest.h>

namespace mg::api {
namespace {

TEST(ParseJson, AcceptsDocument) {
  auto j = ParseJson(R"({"a": [1, 2.5, "x"], "b": {"c": null}})");
  ASSERT_TRUE(j.ok()) << j.error().message;
  EXPECT_EQ(j.value()["a"][1].get<double>(), 2.5);
}

TEST(ParseJson, MalformedSaysWhere) {
  auto j = ParseJson("{\"a\": 1,", "body");
  ASSERT_FALSE(j.ok());
  EXPECT_EQ(j.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(j.error().message.find("body: malformed JSON"), std::string::npos) << j.error().message;
  EXPECT_NE(j.error().message.find("line 1"), std::string::npos) << j.error().message;
}

TEST(ParseJson, RefusesOverflowingNumbers) {
  // JSON has no NaN / inf; 1e400 is the way a client sends "infinity".
  for (const char* text : {R"({"x": 1e400})", R"({"x": -1e400})", R"([[0, 1e999]])"}) {
    auto j = ParseJson(text);
    ASSERT_FALSE(j.ok()) << text;
    EXPECT_NE(j.error().message.find("finite"), std::string::npos) << j.error().message;
  }
}

TEST(ParseJson, RefusesDuplicateFields) {
  auto j = ParseJson(R"({"path": [], "path": [[0, 0]]})");
  ASSERT_FALSE(j.ok());
  EXPECT_EQ(j.error().message, "body: duplicate field 'path'");
  // The same key in sibling objects is fine.
  EXPECT_TRUE(ParseJson(R"([{"a": 1}, {"a": 2}])").ok());
}

TEST(ReadNumber, NamesFieldAndType) {
  const Json v = Json::parse(R"({"fps": "30", "n": null, "ok": 2})");
  double d = 0;
  Status s = ReadNumber(v["fps"], "params.fps", &d);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, "params.fps: expected number, got string");
  s = ReadNumber(v["n"], "path[1][0]", &d);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, "path[1][0]: expected number, got null");
  ASSERT_TRUE(ReadNumber(v["ok"], "ok", &d).ok());
  EXPECT_EQ(d, 2);
  // The field and what is wrong with it are the error's own members (the CLI names
  // the constraints file's fields from them).
  EXPECT_EQ(s.error().field, "path[1][0]");
  EXPECT_EQ(s.error().detail, "expected number, got null");
  const Error e = FieldError("constraints.poses[0].time_s", "expected >= 0 s, got -1");
  EXPECT_EQ(e.message, "constraints.poses[0].time_s: expected >= 0 s, got -1");
  EXPECT_EQ(e.field, "constraints.poses[0].time_s");
  EXPECT_EQ(e.detail, "expected >= 0 s, got -1");
  EXPECT_TRUE(MakeError(ErrorCode::kInvalidArgument, "path fitting: options out of range").field.empty());
}

TEST(ReadInt64, IntegralAndRange) {
  long long out = 0;
  EXPECT_FALSE(ReadInt64(Json(2000.0), "deadline_ms", 1, 10, &out).ok());
  Status s = ReadInt64(Json(1.5), "deadline_ms", 1, 100, &out);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, "deadline_ms: expected integer, got 1.5");
  s = ReadInt64(Json(-1), "frame", 0, 5, &out);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, "frame: expected 0..5, got -1");
  ASSERT_TRUE(ReadInt64(Json(7.0), "x", 0, 10, &out).ok());
  EXPECT_EQ(out, 7);
  s = ReadInt64(Json(18446744073709551615ull), "x", 0, 10, &out);
  EXPECT_FALSE(s.ok());
}

TEST(ReadUint64, FullRangeAndNegative) {
  uint64_t out = 0;
  ASSERT_TRUE(ReadUint64(Json::parse("18446744073709551615"), "seed", &out).ok());
  EXPECT_EQ(out, 18446744073709551615ull);
  Status s = ReadUint64(Json(-3), "seed", &out);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, "seed: expected non-negative integer, got -3");
}

TEST(ReadPoint2, ShapeAndTypes) {
  double x = 0, z = 0;
  ASSERT_TRUE(ReadPoint2(Json::parse("[1, -2.5]"), "p", &x, &z).ok());
  EXPECT_EQ(x, 1);
  EXPECT_EQ(z, -2.5);
  Status s = ReadPoint2(Json::parse("[1, 2, 3]"), "path[0]", &x, &z);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, "path[0]: expected [x, z] (2 numbers), got 3 values");
  s = ReadPoint2(Json::parse("{}"), "path[0]", &x, &z);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, "path[0]: expected [x, z], got object");
}

TEST(ObjectReader, UnknownFieldNamed) {
  const Json v = Json::parse(R"({"fps": 30, "fpz": 1})");
  auto r = ObjectReader::Make(v, "params");
  ASSERT_TRUE(r.ok());
  double fps = 0;
  ASSERT_TRUE(r->Number("fps", &fps).ok());
  Status s = r->Finish();
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message.rfind("params.fpz: unknown field", 0), 0u) << s.error().message;
}

TEST(ObjectReader, RootPathsAndNonObject) {
  auto r = ObjectReader::Make(Json::parse("[1]"), "");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "body: expected object, got array");
  const Json v = Json::parse(R"({"seed": true})");
  auto ok = ObjectReader::Make(v, "");
  ASSERT_TRUE(ok.ok());
  uint64_t seed = 0;
  Status s = ok->Uint64("seed", &seed);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, "seed: expected non-negative integer, got boolean");
}

TEST(DumpJson, InvalidUtf8IsReplacedNotThrown) {
  Json j;
  j["message"] = std::string("bad \xff byte");
  std::string out;
  ASSERT_NO_THROW(out = DumpJson(j));
  EXPECT_NE(out.find("bad "), std::string::npos);
}

}  // namespace
}  // namespace mg::api

namespace mg::api {
namespace {

// Size and nesting are refused on the text, before the tree is built: a body of a
// million '[' neither builds a tree nor recurses.
TEST(ParseJsonShape, DepthAndElementsCheckedBeforeParsing) {
  const std::string deep = std::string(1'000'000, '[') + std::string(1'000'000, ']');
  auto r = ParseJson(deep, "body");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "body: JSON nested deeper than 64 levels at byte 64 (--json-max-depth)");
  JsonShapeLimits small{4, 10};
  EXPECT_TRUE(ParseJson(R"({"a":[[1,2],[3]]})", "body", small).ok());
  auto wide = ParseJson("[1,2,3,4,5,6,7,8,9,10,11]", "body", small);
  ASSERT_FALSE(wide.ok());
  EXPECT_EQ(wide.error().message, "body: more than 10 JSON values (--json-max-elements)");
  // Brackets and quotes inside strings do not count.
  EXPECT_TRUE(ParseJson(R"(["[[[[[[", "\"{{{{{{"])", "body", small).ok());
  auto objects = ParseJson(R"({"a":{"b":{"c":{"d":{"e":1}}}}})", "body", small);
  ASSERT_FALSE(objects.ok());
  EXPECT_NE(objects.error().message.find("nested deeper than 4 levels"), std::string::npos);
}

}  // namespace
}  // namespace mg::api
