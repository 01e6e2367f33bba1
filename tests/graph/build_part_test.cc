// Sharded transition search and its part files (graph/build_part.h,
// transition_finder.h FindTransitionMinima / SelectTransitions): shards of the dense
// search joined give exactly the one-run result for several shard counts; the part
// file round-trips and refuses damaged bytes; CheckPartsJoin refuses parts of other
// builds; the database fingerprint sees a changed value.
#include "graph/build_part.h"

#include <gtest/gtest.h>

#include <set>
#include <utility>

#include "core/locomotion_generator.h"
#include "graph/graph_builder.h"
#include "graph/graph_file.h"

#include "transition_result_compare.h"

namespace mg::graph {
namespace {

using Mode = TransitionFinderParams::Mode;

// The generated walking set's database, as the builder finalizes it.
const MotionDatabase& Walks() {
  static const MotionGraphPtr graph = [] {
    auto out = BuildGraph(core::GenerateLocomotionSet(), {}, BuildParams{});
    EXPECT_TRUE(out.ok()) << out.error().message;
    return out.ok() ? out->graph : nullptr;
  }();
  return graph->database();
}

TransitionFinderParams DenseParams() {
  TransitionFinderParams p;
  p.window_frames = 10;
  p.mode = Mode::kDense;
  p.image_size = 64;
  p.num_threads = 2;
  return p;
}


TEST(ShardedTransitions, ShardsJoinedGiveTheOneRunResult) {
  const MotionDatabase& db = Walks();
  for (const bool automatic : {true, false}) {
    TransitionFinderParams p = DenseParams();
    if (!automatic) p.threshold = 0.05;
    auto whole = FindTransitions(db, p);
    ASSERT_TRUE(whole.ok()) << whole.error().message;
    ASSERT_GT(whole->candidates.size(), 10u);
    for (const int count : {1, 2, 3, 7}) {
      std::vector<TransitionMinima> shards;
      std::set<std::pair<int, int>> seen;
      size_t total = 0;
      for (int i = count - 1; i >= 0; --i) {  // any order
        auto s = FindTransitionMinima(db, p, MinimaShard{i, count});
        ASSERT_TRUE(s.ok()) << s.error().message;
        for (const TransitionMinimum& m : s->minima) seen.insert({m.a, m.b});
        total += s->minima.size();
        if (count == 2) {
          EXPECT_FALSE(s->minima.empty()) << "shard " << i;
        }
        shards.push_back(std::move(s).value());
      }
      EXPECT_EQ(seen.size(), total) << "shards overlap, count " << count;
      auto joined = SelectTransitions(db, p, std::move(shards));
      ASSERT_TRUE(joined.ok()) << joined.error().message;
      ExpectSameTransitionResult(*joined, *whole, (automatic ? "auto, " : "fixed, ") + std::to_string(count) + " shards");
    }
  }
}

TEST(ShardedTransitions, RefusesBadShards) {
  const MotionDatabase& db = Walks();
  const TransitionFinderParams p = DenseParams();
  EXPECT_FALSE(FindTransitionMinima(db, p, MinimaShard{2, 2}).ok());
  EXPECT_FALSE(FindTransitionMinima(db, p, MinimaShard{-1, 2}).ok());
  TransitionFinderParams cand = p;
  cand.mode = Mode::kCandidates;
  auto c = FindTransitionMinima(db, cand, MinimaShard{0, 2});
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().message.find("candidate mode"), std::string::npos) << c.error().message;

  auto s0 = FindTransitionMinima(db, p, MinimaShard{0, 3});
  auto s1 = FindTransitionMinima(db, p, MinimaShard{1, 3});
  ASSERT_TRUE(s0.ok() && s1.ok());
  auto missing = SelectTransitions(db, p, {*s0, *s1});
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find("shard 2/3 missing"), std::string::npos) << missing.error().message;
  auto twice = SelectTransitions(db, p, {*s0, *s1, *s1});
  ASSERT_FALSE(twice.ok());
  EXPECT_NE(twice.error().message.find("given twice"), std::string::npos) << twice.error().message;
}

BuildPart SamplePart(int index, int count) {
  BuildPart part;
  part.params.threshold = 0.04;
  part.inputs = {{"a", "/data/a.bvh", 0x1234, 0, 120}, {"b", "/data/b.bvh", 0x5678, 0, 60}};
  part.database_fingerprint = 0xfeedbeef;
  part.seconds = 1.5;
  part.minima.shard = {index, count};
  part.minima.num_frames = 100;
  part.minima.mode_used = "dense";
  part.minima.pairs_evaluated = 4242;
  part.minima.minima = {{1, 20, 3.5f}, {1, 40, 0.25f}, {7, 99, 0}};
  return part;
}

// Re-signs a payload edited in place, so the checks behind the checksums are reached.
std::string Resign(std::string bytes) {
  const std::string_view payload(bytes.data() + 40, bytes.size() - 40);
  uint64_t h = Fnv1a64(payload);
  for (int b = 0; b < 8; ++b) bytes[24 + b] = static_cast<char>((h >> (8 * b)) & 0xff);
  h = Fnv1a64(std::string_view(bytes.data(), 32));
  for (int b = 0; b < 8; ++b) bytes[32 + b] = static_cast<char>((h >> (8 * b)) & 0xff);
  return bytes;
}

TEST(BuildPartFile, RoundTripAndDamage) {
  const BuildPart part = SamplePart(1, 3);
  const std::string bytes = SerializeBuildPart(part);
  auto back = ParseBuildPart(bytes, "p.mgpart");
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(SerializeBuildPart(*back), bytes);
  EXPECT_EQ(back->minima.shard.index, 1);
  EXPECT_EQ(back->minima.shard.count, 3);
  EXPECT_EQ(back->inputs[1].path, "/data/b.bvh");
  EXPECT_EQ(back->inputs[1].source_checksum, 0x5678u);
  EXPECT_EQ(*back->params.threshold, 0.04);
  ASSERT_EQ(back->minima.minima.size(), 3u);
  EXPECT_EQ(back->minima.minima[1].d, 0.25f);

  auto expect_error = [](const std::string& b, const std::string& fragment) {
    auto r = ParseBuildPart(b, "p.mgpart");
    ASSERT_FALSE(r.ok()) << fragment;
    EXPECT_NE(r.error().message.find(fragment), std::string::npos) << r.error().message;
    EXPECT_NE(r.error().message.find("p.mgpart"), std::string::npos) << r.error().message;
  };
  expect_error("", "empty file");
  expect_error(bytes.substr(0, 39), "truncated");
  expect_error(bytes.substr(0, bytes.size() - 1), "truncated");
  std::string magic = bytes;
  magic[0] = 'X';
  expect_error(magic, "bad magic");
  std::string flipped = bytes;
  flipped[bytes.size() - 5] ^= 1;
  expect_error(flipped, "checksum mismatch");
  std::string version = bytes;
  version[8] = 3;
  expect_error(version, "version 3, expected 2");
  // Past the checksums: a minimum outside the frames, an unsorted list, a bad shard.
  std::string far = bytes;
  far[far.size() - 12 + 4] = static_cast<char>(200);  // last minimum's b = 200 > 100 frames
  expect_error(Resign(far), "minimum 2");
  std::string order = bytes;
  order[order.size() - 24 + 4] = 10;  // second minimum (1, 10) after (1, 20)
  expect_error(Resign(order), "not sorted");
  std::string shard = bytes;
  shard[40] = 5;  // index 5 of 3
  expect_error(Resign(shard), "shard 5/3");
  std::string count = bytes;
  count[count.size() - 3 * 12 - 4] = static_cast<char>(0xff);  // minima count huge
  expect_error(Resign(count), "minima: count");
}

TEST(BuildPartFile, JoinRefusesOtherBuilds) {
  const std::vector<std::string> names = {"p0", "p1", "p2"};
  std::vector<BuildPart> parts = {SamplePart(0, 3), SamplePart(1, 3), SamplePart(2, 3)};
  EXPECT_TRUE(CheckPartsJoin(parts, names).ok());
  auto expect_refused = [&](std::vector<BuildPart> ps, const std::string& fragment) {
    const Status s = CheckPartsJoin(ps, std::vector<std::string>(names.begin(), names.begin() + ps.size()));
    ASSERT_FALSE(s.ok()) << fragment;
    EXPECT_NE(s.error().message.find(fragment), std::string::npos) << s.error().message;
  };
  auto params = parts;
  params[2].params.threshold = 0.05;
  expect_refused(params, "p2: built with other params than p0");
  auto input = parts;
  input[1].inputs[0].source_checksum = 99;
  expect_refused(input, "p1: input 1 is /data/a.bvh");
  auto database = parts;
  database[1].database_fingerprint ^= 1;
  expect_refused(database, "p1: searched another database");
  auto counts = parts;
  counts[2].minima.shard = {2, 4};
  expect_refused(counts, "p2: shard 2 of 4");
  auto again = parts;
  again[2].minima.shard = {1, 3};
  expect_refused(again, "p2: shard 1/3 again (also p1)");
  expect_refused({parts[0], parts[2]}, "shard 1/3 missing");
}

TEST(BuildPartFile, FingerprintSeesTheData) {
  MotionDatabase db = Walks();
  std::vector<uint8_t> mask(db.num_frames(), 1);
  const uint64_t h = DatabaseFingerprint(db, mask);
  EXPECT_EQ(DatabaseFingerprint(db, mask), h);
  mask[17] = 2;
  EXPECT_NE(DatabaseFingerprint(db, mask), h);
  mask[17] = 1;
  db.clips[1].rotation(3, 2).x() += 1e-12;
  EXPECT_NE(DatabaseFingerprint(db, mask), h);
}

}  // namespace
}  // namespace mg::graph
