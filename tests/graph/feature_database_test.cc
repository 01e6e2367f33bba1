// Motion-matching features against a hand computation on generated clips, the
// search against brute force, and the graph file's FEAT section.
#include "graph/feature_database.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "core/rotation.h"
#include "generated_graph.h"
#include "graph/feature_search.h"
#include "graph/graph_file.h"

namespace mg::graph {
namespace {

using core::Channel;

core::Joint J(const std::string& name, int parent, Eigen::Vector3d offset, bool root = false) {
  core::Joint j;
  j.name = name;
  j.parent = parent;
  j.offset = offset;
  if (root) j.channels = {Channel::kXposition, Channel::kYposition, Channel::kZposition};
  for (Channel c : {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation}) j.channels.push_back(c);
  return j;
}

// Root 10 units up; legs at x = +-2, ankles 9 below the root, toe End Sites on the floor.
core::SkeletonPtr Biped() {
  std::vector<core::Joint> js = {J("a", -1, {0, 0, 0}, true), J("b", 0, {0, 5, 0}),
                                 J("c", 0, {2, -1, 0}),       J("d", 2, {0, -4, 0}),
                                 J("e", 3, {0, -4, 0}),       J("f", 0, {-2, -1, 0}),
                                 J("g", 5, {0, -4, 0}),       J("h", 6, {0, -4, 0})};
  js[4].end_site = Eigen::Vector3d(0, -1, 1);
  js[7].end_site = Eigen::Vector3d(0, -1, 1);
  auto sk = core::Skeleton::Create(std::move(js));
  EXPECT_TRUE(sk.ok()) << sk.error().message;
  return std::make_shared<const core::Skeleton>(std::move(sk).value());
}

constexpr double kDt = 1.0 / 30;
constexpr int kFrames = 121;

// Circle of radius r at angular rate w (heading w t, turning towards +X); w = 0: straight at speed r.
core::Motion Clip(const core::SkeletonPtr& sk, double r, double w, const std::string& name) {
  core::Motion m(sk, kDt, kFrames);
  m.set_name(name);
  for (int f = 0; f < kFrames; ++f) {
    const double t = f * kDt;
    m.translation(f, 0) = w == 0 ? Eigen::Vector3d(0, 10, r * t) : Eigen::Vector3d(r * (1 - std::cos(w * t)), 10, r * std::sin(w * t));
    m.rotation(f, 0) = core::YawRotation(w * t);
  }
  return m;
}

MotionDatabase Database() {
  auto sk = Biped();
  MotionDatabase db;
  db.skeleton = sk;
  db.frame_time = kDt;
  db.clips = {Clip(sk, 50, 0.5, "circle"), Clip(sk, 40, 0, "straight")};
  EXPECT_TRUE(db.Finalize().ok());
  return db;
}

TEST(FeatureDatabase, MatchesHandComputation) {
  const MotionDatabase db = Database();
  ASSERT_EQ(db.travel.joint, 0);
  auto fd = BuildFeatureDatabase(db);
  ASSERT_TRUE(fd.ok()) << fd.error().message;
  EXPECT_EQ(fd->num_frames, 2 * kFrames);
  EXPECT_EQ(fd->future_frames, (std::array<int, 3>{10, 20, 30}));
  EXPECT_EQ(fd->feet[0], 4);
  EXPECT_EQ(fd->feet[1], 7);
  const double r = 50, w = 0.5, s = std::sin(w * kDt) / kDt;
  // The travel heading is the root's yaw plus a constant delta: EstimateTravelFrame's
  // forward axis comes from finite-difference chords, which on the circle lead the
  // yaw by half a frame's turn. The expected floor frame turns by delta too.
  const double delta = db.floor[0].heading[0];
  ASSERT_LT(std::abs(delta), 0.01);
  for (int f = 0; f < kFrames; ++f) {
    ASSERT_NEAR(db.floor[0].heading[f], w * f * kDt + delta, 1e-9);
    ASSERT_NEAR(db.floor[1].heading[f], delta, 1e-9);
  }
  // Ry(-delta) on (x, z).
  auto turn = [&](double* v, int at, int stride) {
    const double x = v[at], z = v[at + stride];
    v[at] = x * std::cos(delta) - z * std::sin(delta);
    v[at + stride] = x * std::sin(delta) + z * std::cos(delta);
  };
  for (int f = 1; f + 1 < kFrames; ++f) {
    SCOPED_TRACE("circle frame " + std::to_string(f));
    const float* row = fd->row(f);
    const double expect[kFeatureDims] = {
        2, 1, 0, -2, 1, 0,                          // ankles: under the hips at x = +-2, 1 above the floor
        0, 0, (r - 2) * s, 0, 0, (r + 2) * s,       // the inner (left, +X) foot is slower
        0, 0, r * s,                                // travel joint: forward at the chord speed
        0, 0, 0, 0, 0, 0,                           // trajectory: filled below
        0, 0, 0, 0, 0, 0};
    double traj[kFeatureDims];
    std::copy(expect, expect + kFeatureDims, traj);
    for (int k = 0; k < 3; ++k) {
      const int ff = std::min(kFrames - 1, f + 10 * (k + 1));
      const double tau = (ff - f) * kDt;
      traj[15 + 2 * k] = r * (1 - std::cos(w * tau));
      traj[16 + 2 * k] = r * std::sin(w * tau);
      traj[21 + 2 * k] = std::sin(w * tau);
      traj[22 + 2 * k] = std::cos(w * tau);
      turn(traj, 15 + 2 * k, 1);
    }
    for (int at : {0, 3, 6, 9, 12}) turn(traj, at, 2);
    for (int d = 0; d < kFeatureDims; ++d) EXPECT_NEAR(row[d], traj[d], 1e-3) << "dimension " << d;
  }
  // Straight clip: everything forward, feet at rest under the hips.
  for (int f = 1; f + 1 < kFrames; ++f) {
    const float* row = fd->row(kFrames + f);
    EXPECT_NEAR(row[8], 40 * std::cos(delta), 1e-3);
    EXPECT_NEAR(row[12], -40 * std::sin(delta), 1e-3);
    EXPECT_NEAR(row[14], 40 * std::cos(delta), 1e-3);
    if (f + 30 < kFrames) {
      EXPECT_NEAR(row[20], 40 * std::cos(delta), 1e-3);
    }
    EXPECT_NEAR(row[26], 1, 1e-6);
  }
  // Candidates: 1 <= f <= n - 1 - 30 - 10.
  for (int f = 0; f < kFrames; ++f) EXPECT_EQ(fd->candidate[f], f >= 1 && f <= kFrames - 41) << f;
  // Normalisation: the travel velocity is (-sin delta, 0, cos delta) times r s on 80
  // candidates and times 40 on 80: stds |r s - 40| / 2 times sin delta, 0, cos delta;
  // the group's scale is their mean.
  EXPECT_EQ(fd->num_candidates(), 2 * (kFrames - 41));
  EXPECT_NEAR(fd->mean[14], 0.5 * (r * s + 40) * std::cos(delta), 1e-3);
  EXPECT_NEAR(fd->scale[kTravelVelocity], std::abs(r * s - 40) / 2 * (std::abs(std::sin(delta)) + std::cos(delta)) / 3, 1e-4);
  EXPECT_EQ(fd->scale[kFootPosition], 1.f);  // constant group
  EXPECT_TRUE(CheckFeatureDatabase(*fd, db).ok());
}

TEST(FeatureDatabase, RejectsSkeletonWithoutFeetAndShortClips) {
  std::vector<core::Joint> js = {J("a", -1, {0, 0, 0}, true), J("b", 0, {0, 5, 0})};
  auto sk = std::make_shared<const core::Skeleton>(core::Skeleton::Create(std::move(js)).value());
  MotionDatabase db;
  db.skeleton = sk;
  db.clips = {core::Motion(sk, kDt, 60)};
  ASSERT_TRUE(db.Finalize().ok());
  auto fd = BuildFeatureDatabase(db);
  ASSERT_FALSE(fd.ok());
  EXPECT_NE(fd.error().message.find("two feet"), std::string::npos) << fd.error().message;

  MotionDatabase shortdb;
  shortdb.skeleton = Biped();
  shortdb.clips = {Clip(shortdb.skeleton, 40, 0, "short").Slice(0, 40)};
  ASSERT_TRUE(shortdb.Finalize().ok());
  auto fs = BuildFeatureDatabase(shortdb);
  ASSERT_FALSE(fs.ok());
  EXPECT_NE(fs.error().message.find("long enough"), std::string::npos) << fs.error().message;
}

TEST(FeatureSearch, EqualsBruteForceOnRandomQueries) {
  ASSERT_TRUE(test::GeneratedServing());
  const MatchingTables* mt = test::GeneratedServing()->matching();
  ASSERT_TRUE(mt) << test::GeneratedServing()->matching_error();
  const FeatureIndex& ix = mt->index;
  ASSERT_GT(ix.size(), 100);
  std::mt19937 rng(7);
  std::normal_distribution<float> n(0, 1);
  std::uniform_int_distribution<int> pick(0, ix.size() - 1);
  for (int q = 0; q < 400; ++q) {
    FeatureWeights w;
    if (q % 4 == 1)
      for (double& x : w.w) x = std::uniform_real_distribution<double>(0, 2)(rng);
    const auto w2 = FeatureIndex::SquaredWeights(w);
    float query[kFeatureDims], base[kFeatureDims];
    // Half near a database row (the realistic case), half anywhere.
    ix.CopyRow(pick(rng), base);
    for (int d = 0; d < kFeatureDims; ++d) query[d] = (q % 2 ? base[d] + 0.1f * n(rng) : 2 * n(rng));
    const FeatureMatch a = ix.Nearest(query, w2), b = ix.NearestBruteForce(query, w2);
    ASSERT_EQ(a.frame, b.frame) << "query " << q;
    ASSERT_EQ(a.cost, b.cost) << "query " << q;
    // With a bound: the same answer when it is below the bound, else none.
    const float bound = q % 3 == 0 ? 0.5f * b.cost : 2 * b.cost + 1;
    const FeatureMatch c = ix.Nearest(query, w2, bound), d = ix.NearestBruteForce(query, w2, bound);
    ASSERT_EQ(c.frame, d.frame) << "query " << q;
    ASSERT_EQ(c.frame, q % 3 == 0 ? -1 : b.frame) << "query " << q;
  }
  // A row of the index is its own nearest neighbour at cost 0.
  const int i = ix.size() / 2;
  float own[kFeatureDims];
  ix.CopyRow(i, own);
  const FeatureMatch m = ix.Nearest(own, FeatureIndex::SquaredWeights({}));
  EXPECT_EQ(m.cost, 0.f);
  // The index's cost of a row is the plain sum up to rounding.
  float other[kFeatureDims];
  ix.CopyRow(i + 1, other);
  const auto w2 = FeatureIndex::SquaredWeights({});
  EXPECT_NEAR(ix.Cost(i + 1, own, w2), FeatureCost(other, own, w2), 1e-4 * FeatureCost(other, own, w2));
}

// A hand-made database that stresses the fast path's pruning margin: correlated
// dimensions of very different spreads, exact duplicate rows (ties: the first
// wins), rows a few float ulps apart (near ties the rotated arithmetic cannot tell
// apart), frames that are not candidates, weights constant per group and not.
// Every search kernel must give NearestBruteForce's frame and cost exactly.
FeatureDatabase TieDatabase() {
  std::mt19937 rng(3);
  std::normal_distribution<float> n(0, 1);
  FeatureDatabase fd;
  fd.num_frames = 1500;
  fd.raw.resize(static_cast<size_t>(fd.num_frames) * kFeatureDims);
  fd.candidate.assign(fd.num_frames, 1);
  for (int f = 0; f < fd.num_frames; ++f) {
    float* r = &fd.raw[static_cast<size_t>(f) * kFeatureDims];
    if (f >= 100 && f % 5 == 0) {  // an exact copy of an earlier row
      std::memcpy(r, fd.row(f / 5), kFeatureDims * sizeof(float));
    } else if (f >= 100 && f % 5 == 1) {  // an earlier row moved by a few ulps
      std::memcpy(r, fd.row(f - 100), kFeatureDims * sizeof(float));
      for (int d = 0; d < kFeatureDims; d += 3) r[d] = std::nextafter(r[d], f % 2 ? 1e9f : -1e9f);
    } else {
      const float a = n(rng), b = n(rng);
      for (int d = 0; d < kFeatureDims; ++d) r[d] = (d % 3 == 0 ? 40 : 1) * a + (d % 4) * b + 0.3f * n(rng);
    }
    if (f % 97 == 3) fd.candidate[f] = 0;
  }
  for (int d = 0; d < kFeatureDims; ++d) fd.mean[d] = 0.5f;
  fd.scale = {2, 1, 0.5, 3, 1};
  return fd;
}

TEST(FeatureSearch, EveryKernelEqualsBruteForceOnTiesAndNearTies) {
  const FeatureDatabase fd = TieDatabase();
  std::mt19937 rng(9);
  std::normal_distribution<float> n(0, 1);
  int kernels = 0;
  for (const SearchKernel k : {SearchKernel::kPortable, SearchKernel::kSse, SearchKernel::kAvx2}) {
    if (!FeatureIndex::Supported(k)) continue;
    ++kernels;
    const FeatureIndex ix(fd, k);
    ASSERT_EQ(ix.kernel(), k);
    std::uniform_int_distribution<int> pick(0, ix.size() - 1);
    for (int q = 0; q < 300; ++q) {
      std::array<float, kFeatureDims> w2 = FeatureIndex::SquaredWeights({});
      if (q % 3 == 1)  // per dimension, not constant within a group
        for (float& x : w2) x = std::uniform_real_distribution<float>(0, 3)(rng);
      float query[kFeatureDims];
      ix.CopyRow(pick(rng), query);
      if (q % 4 == 1)  // a few ulps off a row, or far away
        for (float& x : query) x = std::nextafter(x, 1e9f);
      if (q % 4 == 2)
        for (float& x : query) x += 1e-4f * n(rng);
      if (q % 4 == 3)
        for (float& x : query) x = 30 * n(rng);
      const FeatureMatch a = ix.Nearest(query, w2), b = ix.NearestBruteForce(query, w2);
      ASSERT_EQ(a.frame, b.frame) << "query " << q;
      ASSERT_EQ(a.cost, b.cost) << "query " << q;
      // The bound is the best cost itself (none is strictly below) or just above it.
      const float bounds[] = {b.cost, std::nextafter(b.cost, 1e30f)};
      for (const float bound : bounds) {
        const FeatureMatch c = ix.Nearest(query, w2, bound), d = ix.NearestBruteForce(query, w2, bound);
        ASSERT_EQ(c.frame, d.frame) << "query " << q << " bound " << bound;
        ASSERT_EQ(c.cost, d.cost) << "query " << q << " bound " << bound;
      }
    }
    // Exact ties: a duplicated row's query finds the first copy, at cost 0.
    float dup[kFeatureDims];
    fd.Normalize(fd.row(7), dup);
    const FeatureMatch m = ix.Nearest(dup, FeatureIndex::SquaredWeights({}));
    EXPECT_EQ(m.frame, 7);
    EXPECT_EQ(m.cost, 0.f);
    // Not finite: the same answer as the reference (none: every cost is NaN or inf).
    float bad[kFeatureDims];
    std::memcpy(bad, dup, sizeof bad);
    bad[4] = std::numeric_limits<float>::quiet_NaN();
    EXPECT_EQ(ix.Nearest(bad, FeatureIndex::SquaredWeights({})).frame,
              ix.NearestBruteForce(bad, FeatureIndex::SquaredWeights({})).frame);
  }
  EXPECT_GE(kernels, 2);  // the portable one and at least the target's baseline
}

// Removes one section from a graph file and fixes the checksums (an older writer's file).
std::string WithoutSection(const std::string& file, const char* tag) {
  std::string payload;
  size_t at = kGraphFileHeaderSize;
  while (at < file.size()) {
    uint64_t size = 0;
    std::memcpy(&size, file.data() + at + 4, 8);
    if (std::memcmp(file.data() + at, tag, 4) != 0) payload += file.substr(at, 12 + size);
    at += 12 + size;
  }
  std::string header = file.substr(0, 16);
  auto put64 = [&](uint64_t v) {
    for (int b = 0; b < 8; ++b) header.push_back(static_cast<char>((v >> (8 * b)) & 0xff));
  };
  put64(payload.size());
  put64(Fnv1a64(payload));
  put64(Fnv1a64(header));
  return header + payload;
}

TEST(FeatureDatabase, StoredInGraphFileAndBuiltForOldFiles) {
  const MotionGraphPtr& g = test::GeneratedGraph();
  ASSERT_TRUE(g);
  const std::string bytes = SerializeGraph(*g, BuildParams{}, BuildReport{});
  ASSERT_NE(bytes.find("FEAT"), std::string::npos);
  auto tables = BuildMatchingTables(g->database());
  ASSERT_TRUE(tables.ok()) << tables.error().message;
  const FeatureDatabase& built = tables.value()->features;
  for (const std::string& file : {bytes, WithoutSection(bytes, "FEAT")}) {
    auto loaded = ParseGraph(file);
    ASSERT_TRUE(loaded.ok()) << loaded.error().message;
    // The stored section is returned beside the graph; without it the serving
    // bundle builds the same tables.
    EXPECT_EQ(loaded->matching != nullptr, file == bytes);
    const ServingGraphPtr serving = ServingGraph::Make(loaded->graph, loaded->matching);
    const MatchingTables* mt = serving->matching();
    ASSERT_TRUE(mt) << serving->matching_error();
    if (loaded->matching) {
      EXPECT_EQ(mt, loaded->matching.get());
    }
    EXPECT_EQ(mt->features.raw, built.raw);
    EXPECT_EQ(mt->features.candidate, built.candidate);
    EXPECT_EQ(mt->features.mean, built.mean);
    EXPECT_EQ(mt->features.scale, built.scale);
    EXPECT_EQ(mt->index.size(), tables.value()->index.size());
  }
  // A stored feature section that does not fit the clips is refused.
  auto loaded = ParseGraph(bytes);
  ASSERT_TRUE(loaded.ok());
  std::string bad = bytes;
  const size_t feat = bad.find("FEAT");
  // The u32 frame count sits after tag (4), size (8), version (4), frame time (8), futures (12), feet (8).
  const size_t frames_at = feat + 4 + 8 + 4 + 8 + 12 + 8;
  bad[frames_at] = static_cast<char>(bad[frames_at] + 1);
  auto refused = ParseGraph(WithoutSection(bad, "none"));
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().message.find("section FEAT"), std::string::npos) << refused.error().message;
}

}  // namespace
}  // namespace mg::graph
