#include "api/api_error.h"

#include <gtest/gtest.h>

#include "api/json_fields.h"

namespace mg::api {
namespace {

TEST(ApiError, StatusMapping) {
  EXPECT_EQ(HttpStatusFor(ErrorCode::kInvalidArgument), 400);
  EXPECT_EQ(HttpStatusFor(ErrorCode::kParse), 400);
  EXPECT_EQ(HttpStatusFor(ErrorCode::kNotFound), 404);
  EXPECT_EQ(HttpStatusFor(ErrorCode::kFailedPrecondition), 409);
  EXPECT_EQ(HttpStatusFor(ErrorCode::kUnsatisfiable), 422);
  EXPECT_EQ(HttpStatusFor(ErrorCode::kCancelled), 503);
  EXPECT_EQ(HttpStatusFor(ErrorCode::kIo), 500);
  EXPECT_EQ(HttpStatusFor(ErrorCode::kCorrupt), 500);
  EXPECT_EQ(HttpStatusFor(ErrorCode::kInternal), 500);
  const ApiError e = ToApiError(MakeError(ErrorCode::kParse, "bvh: x: line 3: expected 'ROOT'"));
  EXPECT_EQ(e.status, 400);
  EXPECT_EQ(e.code, "parse_error");
  EXPECT_EQ(e.message, "bvh: x: line 3: expected 'ROOT'");
}

TEST(ApiError, EnvelopeShape) {
  const std::string text = ErrorEnvelope("invalid_argument", "path: expected at least 2 points, got 1");
  EXPECT_EQ(text, R"({"error":{"code":"invalid_argument","message":"path: expected at least 2 points, got 1"}})");
  auto back = ParseJson(ErrorEnvelope("x", "quote \" and \xff"));
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back.value()["error"]["code"], "x");
}

}  // namespace
}  // namespace mg::api
