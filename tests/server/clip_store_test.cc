#include "server/clip_store.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "api/names.h"
#include "core/file_io.h"
#include "http_test_support.h"
#include "test_data.h"

namespace mg::server {
namespace {

using testing::GeneratedBvh;

void Quiet(std::string_view) {}

TEST(ClipStore, AddListGetRemoveAndReopen) {
  const auto dir = test::TempDir() / "clip_store_basic";
  auto store = ClipStore::Open(dir, Quiet);
  ASSERT_TRUE(store.ok()) << store.error().message;
  const std::string text = GeneratedBvh("s1");
  auto a = (*store)->Add("s1", text);
  ASSERT_TRUE(a.ok()) << a.error().message;
  EXPECT_TRUE(api::IsValidId(a->id));
  EXPECT_EQ(a->bytes, text.size());
  auto b = (*store)->Add("", GeneratedBvh("s2", 30));
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->name, b->id);  // no name: the id
  EXPECT_EQ((*store)->List().size(), 2u);
  EXPECT_EQ((*store)->Resolve("s1")->id, a->id);
  EXPECT_FALSE((*store)->Get("s1").has_value());  // Get takes ids only
  auto read = (*store)->ReadBvh(a->id);
  ASSERT_TRUE(read.ok());
  EXPECT_EQ(read.value(), text);
  auto motion = (*store)->LoadMotion(a->id);
  ASSERT_TRUE(motion.ok());
  EXPECT_EQ(motion->name(), "s1");
  EXPECT_EQ(motion->num_frames(), a->frames);

  auto dup = (*store)->Add("s1", text);
  ASSERT_FALSE(dup.ok());
  EXPECT_EQ(dup.error().code, ErrorCode::kFailedPrecondition);

  // Reopen: same clips; junk in the folder is ignored or removed.
  ASSERT_TRUE(core::WriteFileAtomic(dir / "zzzzzzzzzzzz.bvh", text).ok());   // .bvh without .json
  ASSERT_TRUE(core::WriteFileAtomic(dir / "yyyyyyyyyyyy.json", "{not json").ok());
  std::vector<std::string> log;
  auto again = ClipStore::Open(dir, [&log](std::string_view l) { log.emplace_back(l); });
  ASSERT_TRUE(again.ok());
  EXPECT_EQ((*again)->List().size(), 2u);
  EXPECT_EQ((*again)->Get(a->id)->checksum, a->checksum);
  bool logged = false;
  for (const auto& l : log) logged = logged || l.find("yyyyyyyyyyyy") != std::string::npos;
  EXPECT_TRUE(logged);
  // The .bvh without its .json (an upload that never completed) is removed at Open.
  EXPECT_FALSE(std::filesystem::exists(dir / "zzzzzzzzzzzz.bvh"));

  ASSERT_TRUE((*again)->Remove(a->id).ok());
  EXPECT_FALSE(std::filesystem::exists(dir / (a->id + ".bvh")));
  EXPECT_FALSE(std::filesystem::exists(dir / (a->id + ".json")));
  EXPECT_EQ((*again)->Remove(a->id).error().code, ErrorCode::kNotFound);
  EXPECT_EQ((*again)->ReadBvh("../../etc/pa").error().code, ErrorCode::kNotFound);
}

TEST(ClipStore, ParseErrorCarriesLine) {
  auto store = ClipStore::Open(test::TempDir() / "clip_store_bad", Quiet);
  ASSERT_TRUE(store.ok());
  auto r = (*store)->Add("bad", "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n}\n");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kParse);
  EXPECT_NE(r.error().message.find("line 4"), std::string::npos) << r.error().message;
  EXPECT_EQ((*store)->size(), 0u);
}

}  // namespace
}  // namespace mg::server
