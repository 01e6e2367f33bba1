#include "api/clip_info.h"

#include <gtest/gtest.h>

#include "api/names.h"
#include "core/locomotion_generator.h"

namespace mg::api {
namespace {

TEST(ClipInfoJson, DescribeAndRoundTrip) {
  core::WalkSpec spec;
  spec.name = "w";
  spec.seconds = 2.0;
  const core::Motion m = core::GenerateWalk(spec);
  core::HygieneReport hygiene;
  hygiene.findings.push_back({core::HygieneKind::kFrozen, 3, 5, "frames 3-5: frozen"});
  ClipInfo info;
  info.id = "0123456789ab";
  info.name = "walk_1";
  DescribeMotion(m, hygiene, &info);
  EXPECT_EQ(info.frames, m.num_frames());
  EXPECT_EQ(info.joints, m.num_joints());
  EXPECT_DOUBLE_EQ(info.duration_s, m.duration());
  ASSERT_EQ(info.hygiene.size(), 1u);
  EXPECT_EQ(info.hygiene[0].kind, "frozen");
  info.checksum = 0xdeadbeef01234567ull;
  info.bytes = 1234;
  info.created_at = "2024-01-01T00:00:00.000Z";
  const Json j = ClipInfoToJson(info);
  EXPECT_EQ(j["checksum"], "deadbeef01234567");
  auto back = ClipInfoFromJson(j, "clips/x.json");
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->id, info.id);
  EXPECT_EQ(back->name, info.name);
  EXPECT_EQ(back->frames, info.frames);
  EXPECT_EQ(back->fps, info.fps);
  EXPECT_EQ(back->checksum, info.checksum);
  EXPECT_EQ(back->bytes, 1234u);
  ASSERT_EQ(back->hygiene.size(), 1u);
  EXPECT_EQ(back->hygiene[0].first_frame, 3);
  EXPECT_EQ(back->hygiene[0].last_frame, 5);
}

TEST(Names, IdsAndNames) {
  EXPECT_TRUE(IsValidId("abcdefghij01"));
  EXPECT_FALSE(IsValidId("abcdefghij0"));
  EXPECT_FALSE(IsValidId("ABCDEFGHIJ01"));
  EXPECT_FALSE(IsValidId("../../../etc"));
  EXPECT_FALSE(IsValidId("abcdefghij/1"));
  EXPECT_TRUE(ValidateName("07_01").ok());
  EXPECT_TRUE(ValidateName("walk-1.take2").ok());
  EXPECT_FALSE(ValidateName("").ok());
  EXPECT_FALSE(ValidateName(".hidden").ok());
  EXPECT_FALSE(ValidateName("a/b").ok());
  EXPECT_FALSE(ValidateName(std::string(65, 'a')).ok());
  EXPECT_EQ(ValidateName("a b", "name").error().message,
            "name: expected 1..64 characters of [A-Za-z0-9._-] (not starting with '.'), got 'a b'");
  EXPECT_EQ(Printable("a\nb\xff"), "a?b?");
}

}  // namespace
}  // namespace mg::api
