#include "graph/transition_finder.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <set>
#include <tuple>

#include "core/floor_transform.h"
#include "core/kinematics.h"
#include "core/locomotion_generator.h"
#include "core/rotation.h"
#include "graph/build_stages.h"
#include "graph/distance_kernel.h"
#include "graph/window_distance.h"
#include "transition_result_compare.h"
#include "test_data.h"

namespace mg::graph {
namespace {

using Mode = TransitionFinderParams::Mode;
constexpr int kK = 10;

core::Motion MoveOnFloor(const core::Motion& m, const core::FloorTransform& t) {
  core::Motion out = m;
  const int slot = m.skeleton().translation_slot(0);
  for (int f = 0; f < m.num_frames(); ++f) {
    out.translation(f, slot) = core::Apply(t, m.translation(f, slot));
    out.rotation(f, 0) = (core::YawRotation(t.theta) * m.rotation(f, 0)).normalized();
  }
  return out;
}

std::vector<std::filesystem::path> CmuFiles(const std::vector<std::string>& names) {
  std::vector<std::filesystem::path> out;
  for (const auto& n : names) out.push_back(test::DataDir() / "cmu" / (n + ".bvh"));
  return out;
}

// The Database stage on clips already at the working rate (30 fps).
Result<MotionDatabase> DatabaseOf(std::vector<core::Motion> clips) {
  auto db = DatabaseStage(ClipSet{std::move(clips), {}}, BuildParams{});
  if (!db.ok()) return db.error();
  return std::move(*db.value());
}

// The database a build makes of `files`.
MotionDatabase* LoadOrDie(const std::vector<std::filesystem::path>& files) {
  auto db = DatabaseFromFiles(files, BuildParams{});
  EXPECT_TRUE(db.ok()) << db.error().message;
  return db.ok() ? new MotionDatabase(std::move(*db.value())) : nullptr;
}

// The contacts a build uses.
Result<ContactMask> ContactMaskOf(const MotionDatabase& db) { return ContactsStage(db, BuildParams{}); }

// Canonical matrix entry (window starts, a < b) of a transition.
std::pair<int, int> Canonical(const MotionDatabase& db, const Transition& t, int k) {
  const int a = db.clip_offset[t.from_clip] + t.from_frame;
  const int b = db.clip_offset[t.to_clip] + t.to_frame - k + 1;
  return {std::min(a, b), std::max(a, b)};
}

class TransitionFinderTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (test::BvhFiles("cmu").empty() || test::BvhFiles("cmu_daz").empty()) return;  // SetUp says so
    walks_ = LoadOrDie(CmuFiles({"07_01", "07_02", "07_03", "07_04", "07_05", "07_06", "08_01", "08_02"}));
    std::vector<std::filesystem::path> daz = test::BvhFiles("cmu_daz");
    daz_ = LoadOrDie(daz);
  }
  static void TearDownTestSuite() {
    delete walks_;
    delete daz_;
  }
  void SetUp() override {
    if (!walks_ && !daz_) MOGRAPH_DATA_MISSING() << "cmu/ or cmu_daz/ not found under " << test::DataDir();
  }
  static MotionDatabase* walks_;
  static MotionDatabase* daz_;
};
MotionDatabase* TransitionFinderTest::walks_ = nullptr;
MotionDatabase* TransitionFinderTest::daz_ = nullptr;

TEST_F(TransitionFinderTest, AClipAndItsMovedCopyGiveTheObviousTransitions) {
  ASSERT_TRUE(walks_);
  const core::FloorTransform move{2.2, -80.0, 40.0};
  std::vector<core::Motion> clips = {walks_->clips[0], MoveOnFloor(walks_->clips[0], move)};
  clips[1].set_name("copy");
  auto db = DatabaseOf(std::move(clips));
  ASSERT_TRUE(db.ok());
  TransitionFinderParams p;
  p.window_frames = kK;
  p.threshold = 0.03;
  p.mode = Mode::kDense;
  auto r = FindTransitions(*db, p);
  ASSERT_TRUE(r.ok()) << r.error().message;
  const core::FloorTransform inv = core::Inverse(move);
  int forward = 0, backward = 0;
  for (const Transition& t : r->candidates) {
    if (t.from_clip == t.to_clip) continue;
    if (t.cost < 1e-3) {
      // Zero cost only where the copies match frame for frame: A_i -> B_{i+k-1}.
      EXPECT_EQ(t.to_frame, t.from_frame + kK - 1) << t.from_clip << ":" << t.from_frame << " -> " << t.to_frame;
      const core::FloorTransform& expect = t.from_clip == 0 ? inv : move;  // align maps B onto A
      EXPECT_NEAR(core::WrapAngle(t.align.theta - expect.theta), 0.0, 1e-6);
      EXPECT_NEAR(t.align.tx, expect.tx, 1e-4);
      EXPECT_NEAR(t.align.tz, expect.tz, 1e-4);
      (t.from_clip == 0 ? forward : backward)++;
    }
  }
  EXPECT_GE(forward, 1);
  EXPECT_GE(backward, 1);
}

TEST_F(TransitionFinderTest, DenseMinimaMatchABruteForceScanOfTheFullMatrix) {
  ASSERT_TRUE(walks_);
  TransitionFinderParams p;
  p.window_frames = kK;
  p.threshold = 0.05;
  p.mode = Mode::kDense;
  auto r = FindTransitions(*walks_, p);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->mode_used, "dense");
  // The whole N x N matrix with the same kernel, then the header's definition.
  auto cloud = BuildPoseCloud(*walks_);
  ASSERT_TRUE(cloud.ok());
  auto kernel = DistanceKernel::Create(*cloud, kK);
  ASSERT_TRUE(kernel.ok());
  const int n = cloud->num_frames;
  std::vector<float> m(static_cast<size_t>(n) * n);
  DistanceKernel::Workspace ws;
  kernel->ComputeBlock(0, n, 0, n, m.data(), n, &ws);
  const float cap = static_cast<float>(0.05 * 0.05);  // D in body lengths^2
  std::set<std::pair<int, int>> brute;
  auto clip = [&](int g) { return cloud->frame_clip[g]; };
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b) {
      const float d = m[static_cast<size_t>(a) * n + b];
      if (!(d < cap) || (clip(a) == clip(b) && b - a < kK)) continue;
      bool is_min = true;
      for (int da = -1; da <= 1 && is_min; ++da)
        for (int db = -1; db <= 1 && is_min; ++db) {
          const int a2 = a + da, b2 = b + db;
          if ((da == 0 && db == 0) || a2 < 0 || b2 < 0 || a2 >= n || b2 >= n) continue;
          if (clip(a2) != clip(a) || clip(b2) != clip(b)) continue;
          const float v = m[static_cast<size_t>(a2) * n + b2];
          const bool before = da < 0 || (da == 0 && db < 0);
          is_min = before ? d < v : d <= v;
        }
      if (!is_min) continue;
      // Keep it when at least one direction is a playable transition.
      const int ca = clip(a), cb = clip(b);
      const int la = a - walks_->clip_offset[ca], lb = b - walks_->clip_offset[cb];
      const int na = walks_->clips[ca].num_frames(), nb = walks_->clips[cb].num_frames();
      if (lb + kK < nb || la + kK < na) brute.insert({a, b});
    }
  std::set<std::pair<int, int>> found;
  for (const Transition& t : r->candidates) found.insert(Canonical(*walks_, t, kK));
  EXPECT_EQ(found, brute);
  EXPECT_GT(brute.size(), 20u);
  EXPECT_EQ(r->minima_below_threshold, r->local_minima);  // fixed threshold = collection cap
}

TEST_F(TransitionFinderTest, ResultsDoNotDependOnTheThreadCount) {
  ASSERT_TRUE(walks_);
  TransitionFinderParams p;
  p.mode = Mode::kDense;
  p.image_size = 64;
  p.num_threads = 1;
  auto one = FindTransitions(*walks_, p);
  p.num_threads = 2;
  auto two = FindTransitions(*walks_, p);
  ASSERT_TRUE(one.ok() && two.ok());
  ASSERT_EQ(one->candidates.size(), two->candidates.size());
  for (size_t i = 0; i < one->candidates.size(); ++i) {
    const Transition &x = one->candidates[i], &y = two->candidates[i];
    EXPECT_EQ(std::tie(x.from_clip, x.from_frame, x.to_clip, x.to_frame),
              std::tie(y.from_clip, y.from_frame, y.to_clip, y.to_frame));
    EXPECT_EQ(x.cost, y.cost);
  }
  EXPECT_EQ(one->image.values, two->image.values);
  EXPECT_EQ(one->threshold_used, two->threshold_used);
}

TEST_F(TransitionFinderTest, EachAlignMapsTheArrivingWindowOntoTheLeavingOne) {
  ASSERT_TRUE(walks_);
  TransitionFinderParams p;
  p.window_frames = kK;
  auto r = FindTransitions(*walks_, p);
  ASSERT_TRUE(r.ok());
  ASSERT_FALSE(r->candidates.empty());
  auto cloud = BuildPoseCloud(*walks_);
  ASSERT_TRUE(cloud.ok());
  const double L = walks_->skeleton->CharacteristicLength();
  for (const Transition& t : r->candidates) {
    // Window A_i .. A_{i+k-1} against B_{j-k+1} .. B_j, B moved by align (FK here, not the cloud).
    double sum = 0, wsum = 0;
    for (int s = 0; s < kK; ++s) {
      const core::GlobalPose pa = core::ForwardKinematics(walks_->clips[t.from_clip], t.from_frame + s);
      const core::GlobalPose pb = core::ForwardKinematics(walks_->clips[t.to_clip], t.to_frame - kK + 1 + s);
      for (int q = 0; q < cloud->num_points(); ++q) {
        const int j = cloud->points.joint[q];
        const bool site = cloud->points.end_site[q];
        const Eigen::Vector3d xa = site ? core::EndSitePosition(*walks_->skeleton, j, pa) : pa.positions[j];
        const Eigen::Vector3d xb = site ? core::EndSitePosition(*walks_->skeleton, j, pb) : pb.positions[j];
        const double w = cloud->points.weight[q] / kK;
        sum += w * (xa - core::Apply(t.align, xb)).squaredNorm();
        wsum += w;
      }
    }
    EXPECT_NEAR(wsum, 1.0, 1e-9);
    EXPECT_NEAR(std::sqrt(sum) / L, t.cost, 1e-6);
    EXPECT_LT(t.cost, r->threshold_used * 1.001);
    EXPECT_TRUE(t.from_frame + kK <= walks_->clips[t.from_clip].num_frames());
    EXPECT_TRUE(t.to_frame + 1 < walks_->clips[t.to_clip].num_frames());
    EXPECT_GE(t.to_frame - kK + 1, 0);
  }
}

TEST_F(TransitionFinderTest, AutoThresholdGivesSensibleCountsOnTwoSkeletons) {
  ASSERT_TRUE(walks_ && daz_);
  EXPECT_NE(walks_->skeleton->num_joints(), daz_->skeleton->num_joints());  // 31 vs 43
  for (MotionDatabase* db : {walks_, daz_}) {
    TransitionFinderParams p;
    p.window_frames = kK;
    auto contacts = ContactMaskOf(*db);
    ASSERT_TRUE(contacts.ok()) << contacts.error().message;
    p.contact_mask = contacts.value();
    auto r = FindTransitions(*db, p);
    ASSERT_TRUE(r.ok()) << r.error().message;
    const double per_frame = static_cast<double>(r->candidates.size()) / db->num_frames();
    std::printf("[ info ] %d joints, %d frames, L = %.1f: %s; %zu transitions (%.3f per frame), %d minima, "
                "%d dropped by contacts, %.2f s\n",
                db->skeleton->num_joints(), db->num_frames(), db->skeleton->CharacteristicLength(),
                r->threshold_mode.c_str(), r->candidates.size(), per_frame, r->local_minima, r->dropped_by_contacts,
                r->seconds);
    EXPECT_EQ(r->threshold_mode.rfind("auto:", 0), 0u);
    // Within the clamps, give or take the step clear of the costs next to them
    // (ThresholdClearOfCosts: a threshold clamped to one never crosses a cost outwards).
    EXPECT_GE(r->threshold_used, kAutoThresholdMin * (1 - kThresholdMaxShift));
    EXPECT_LE(r->threshold_used, kAutoThresholdMax);
    EXPECT_NEAR(r->threshold_used_units, r->threshold_used * db->skeleton->CharacteristicLength(), 1e-9);
    // Sensible: a handful of transitions per second of motion, not one per frame.
    EXPECT_GT(per_frame, 0.03);
    EXPECT_LT(per_frame, 0.5);
    EXPECT_GT(r->dropped_by_contacts, 0);
  }
}

TEST(AutoThreshold, QuantileRuleAndClamps) {
  std::vector<float> costs;
  for (int i = 0; i < 1000; ++i) costs.push_back(0.0001f * i);  // 0 .. 0.0999
  // m = 0.1 * 3000 = 300 -> 300th smallest = 0.0299.
  // m = 0.1 * 3000 = 300 -> 300th smallest = 0.0299, a cost itself: the threshold goes
  // kFloatTieD (in D = cost^2) above the cost below it, keeping the same 299 costs.
  AutoThreshold a = ResolveAutoThreshold(costs, 3000);
  const double c298 = 0.0001f * 298;
  EXPECT_GT(a.threshold, c298);
  EXPECT_LT(a.threshold, 0.0299);
  EXPECT_NEAR(a.threshold * a.threshold - c298 * c298, kFloatTieD, 1e-12);
  EXPECT_NE(a.description.find("300-th"), std::string::npos) << a.description;
  // m = 10 -> 0.0009, clamped to the minimum 0.02 (a cost too): moved by less than 1 %.
  const double low = ResolveAutoThreshold(costs, 100).threshold;
  EXPECT_NEAR(low, kAutoThresholdMin, kThresholdMaxShift * kAutoThresholdMin);
  EXPECT_GT(std::abs(std::round(low / 0.0001) * 0.0001 - low), 1e-5) << low;  // between costs
  // Too few minima: the cap (0.0001f * 600 rounds to just below it: moved down, by less
  // than 1 %).
  const double high = ResolveAutoThreshold(costs, 100000).threshold;
  EXPECT_LE(high, kAutoThresholdMax);
  EXPECT_NEAR(high, kAutoThresholdMax, kThresholdMaxShift * kAutoThresholdMax);
  EXPECT_NEAR(ResolveAutoThreshold({}, 100).threshold, kAutoThresholdMax, 1e-12);
}

TEST(AutoThreshold, ThresholdGoesClearOfTheCostsNextToIt) {
  auto sq = [](double c) { return c * c; };
  // Costs 0.0300 .. 0.0310 every 1e-4 (D steps of 6e-6), and one 2e-9 above 0.0305:
  // a threshold at 0.0305 would leave that pair to rounding.
  std::vector<float> levels;
  for (int i = 0; i <= 10; ++i) levels.push_back(0.030f + 0.0001f * i);
  levels.push_back(0.0305f + 2e-9f);
  std::sort(levels.begin(), levels.end());
  levels.erase(std::unique(levels.begin(), levels.end()), levels.end());
  ASSERT_EQ(levels.size(), 12u);
  const double t = ThresholdClearOfCosts(levels, 0.0305, -8, 8, 0.06);
  EXPECT_NEAR(t, 0.0305, kThresholdMaxShift * 0.0305);
  EXPECT_EQ(levels[5] < t, levels[6] < t) << "the pair near 0.0305 split";
  for (float c : levels) EXPECT_GE(std::abs(sq(c) - sq(t)), 0.999 * kFloatTieD) << c;
  // A threshold already clear of both costs of its gap stays where it is.
  EXPECT_DOUBLE_EQ(ThresholdClearOfCosts(levels, 0.03025, 0, 0, 0.06), 0.03025);

  // Dense costs (D steps of 1e-8, none 2 kFloatTieD wide) with one wider step of 5e-8
  // between the 20th and 21st: from the 17th, eight places up reach it: its middle.
  std::vector<float> dense;
  for (int i = 0; i < 40; ++i) dense.push_back(static_cast<float>(std::sqrt(0.0009 + 1e-8 * i + (i > 20 ? 4e-8 : 0))));
  const double td = ThresholdClearOfCosts(dense, std::nextafter(dense[17], 1.0f), 0, 8, 0.06);
  EXPECT_GT(td, dense[20]);
  EXPECT_LT(td, dense[21]);
  EXPECT_NEAR(sq(td), 0.5 * (sq(dense[20]) + sq(dense[21])), 1e-12);
  // Two places are not enough to reach it: the widest of those (all alike), never the 21st.
  EXPECT_LT(ThresholdClearOfCosts(dense, std::nextafter(dense[17], 1.0f), 0, 2, 0.06), dense[20]);
  // Only costs within kThresholdMaxShift change side: a wide gap further up is not taken.
  std::vector<float> far = {0.0300f, 0.03000001f, 0.0400f};
  const double tf = ThresholdClearOfCosts(far, 0.03000001, 0, 8, 0.06);
  EXPECT_GT(tf, far[1]);
  EXPECT_LT(tf, far[2]);
}

TEST_F(TransitionFinderTest, ContactRuleComparesBothEndsOfTheBlend) {
  ASSERT_TRUE(walks_);
  TransitionFinderParams p;
  p.window_frames = kK;
  p.threshold = 0.04;
  p.mode = Mode::kDense;
  auto none = FindTransitions(*walks_, p);
  ASSERT_TRUE(none.ok());
  // Clip 0 in state 1, every other clip in state 2: only transitions inside clip 0 or
  // between other clips survive.
  p.contact_mask.assign(walks_->num_frames(), 2);
  for (int g = 0; g < walks_->clip_offset[1]; ++g) p.contact_mask[g] = 1;
  auto split = FindTransitions(*walks_, p);
  ASSERT_TRUE(split.ok());
  int crossing = 0;
  for (const Transition& t : none->candidates) crossing += (t.from_clip == 0) != (t.to_clip == 0);
  EXPECT_GT(crossing, 0);
  EXPECT_EQ(split->candidates.size() + crossing, none->candidates.size());
  for (const Transition& t : split->candidates) EXPECT_EQ(t.from_clip == 0, t.to_clip == 0);
  // Switched off, the mask is ignored.
  p.require_contact_match = false;
  auto off = FindTransitions(*walks_, p);
  ASSERT_TRUE(off.ok());
  EXPECT_EQ(off->candidates.size(), none->candidates.size());
  // Real contacts: every kept transition agrees at both ends.
  p.require_contact_match = true;
  auto mask = ContactMaskOf(*walks_);
  ASSERT_TRUE(mask.ok());
  p.contact_mask = mask.value();
  auto real = FindTransitions(*walks_, p);
  ASSERT_TRUE(real.ok());
  for (const Transition& t : real->candidates) {
    const int a = walks_->clip_offset[t.from_clip] + t.from_frame;
    const int b = walks_->clip_offset[t.to_clip] + t.to_frame - kK + 1;
    EXPECT_EQ(p.contact_mask[a], p.contact_mask[b]);
    EXPECT_EQ(p.contact_mask[a + kK - 1], p.contact_mask[b + kK - 1]);
  }
  EXPECT_LT(real->candidates.size(), none->candidates.size());
}

TEST_F(TransitionFinderTest, ImageIsASymmetricMinPoolOfTheMatrix) {
  ASSERT_TRUE(walks_);
  TransitionFinderParams p;
  p.image_size = 100;
  auto r = FindTransitions(*walks_, p);
  ASSERT_TRUE(r.ok());
  const DistanceImage& im = r->image;
  ASSERT_EQ(im.width, 100);
  ASSERT_EQ(im.height, 100);
  ASSERT_EQ(im.values.size(), 100u * 100u);
  EXPECT_NEAR(im.frames_per_pixel, walks_->num_frames() / 100.0, 1e-12);
  auto cloud = BuildPoseCloud(*walks_);
  ASSERT_TRUE(cloud.ok());
  for (int y = 0; y < 100; ++y) {
    bool any_window = false;  // pixels covering only clip ends (no whole window) stay +inf
    for (int g = 0; g < walks_->num_frames(); ++g)
      if (static_cast<long long>(g) * 100 / walks_->num_frames() == y && cloud->WindowInside(g, kK)) any_window = true;
    if (any_window) {
      EXPECT_LT(im.values[y * 100 + y], 1e-3);  // the diagonal (a window against itself)
    } else {
      EXPECT_TRUE(std::isinf(im.values[y * 100 + y]));
    }
    for (int x = 0; x < 100; ++x) {
      EXPECT_EQ(im.values[y * 100 + x], im.values[x * 100 + y]);
      EXPECT_GE(im.values[y * 100 + x], 0.0f);
    }
  }
  for (const Transition& t : r->candidates) {
    const auto [a, b] = Canonical(*walks_, t, kK);
    const int py = static_cast<int>(static_cast<long long>(a) * 100 / walks_->num_frames());
    const int px = static_cast<int>(static_cast<long long>(b) * 100 / walks_->num_frames());
    EXPECT_LE(im.values[py * 100 + px], t.cost + 1e-3);
  }
  p.image_size = 0;
  auto none = FindTransitions(*walks_, p);
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->image.width, 0);
  EXPECT_TRUE(none->image.values.empty());
}

TEST_F(TransitionFinderTest, RejectsBadParameters) {
  ASSERT_TRUE(walks_);
  auto expect_error = [&](TransitionFinderParams p, const std::string& what) {
    auto r = FindTransitions(*walks_, p);
    ASSERT_FALSE(r.ok()) << what;
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(r.error().message.find(what), std::string::npos) << r.error().message;
  };
  TransitionFinderParams p;
  p.window_frames = 0;
  expect_error(p, "window_frames");
  p = {};
  p.threshold = -0.1;
  expect_error(p, "threshold");
  p = {};
  p.contact_mask.assign(5, 0);
  expect_error(p, "contact_mask: expected one entry per frame");
  p = {};
  p.knn = 0;
  expect_error(p, "knn");
  p = {};
  p.descent_memo_pairs = -1;
  expect_error(p, "descent_memo_pairs");
  p = {};
  p.num_threads = 0;
  expect_error(p, "num_threads");
  p = {};
  p.takes_per_family = -2;
  expect_error(p, "takes_per_family");
  MotionDatabase empty;
  auto r = FindTransitions(empty, {});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kFailedPrecondition);
}

TEST_F(TransitionFinderTest, CancelAndProgress) {
  ASSERT_TRUE(walks_);
  std::atomic<bool> cancel{true};
  auto r = FindTransitions(*walks_, {}, nullptr, &cancel);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kCancelled);
  std::vector<double> seen;
  cancel = false;
  auto ok = FindTransitions(*walks_, {}, [&](double f) { seen.push_back(f); }, &cancel);
  ASSERT_TRUE(ok.ok());
  ASSERT_FALSE(seen.empty());
  for (size_t i = 1; i < seen.size(); ++i) EXPECT_GE(seen[i], seen[i - 1]);
  EXPECT_DOUBLE_EQ(seen.back(), 1.0);
}

TEST(TransitionFinderCandidates, FlannCandidatesRecallTheDenseTransitions) {
  // A moderate mixed set: walks, runs, dribbling with turns, uneven terrain.
  std::vector<std::string> names = {"02_01", "02_02", "02_03", "03_01", "03_02", "05_01", "06_01", "06_02",
                                    "06_03", "06_06", "06_08", "06_10", "06_11", "09_12"};
  for (int i = 1; i <= 12; ++i) names.push_back((i < 10 ? "07_0" : "07_") + std::to_string(i));
  for (int i = 1; i <= 11; ++i) names.push_back((i < 10 ? "09_0" : "09_") + std::to_string(i));
  for (int i = 1; i <= 11; ++i) names.push_back((i < 10 ? "08_0" : "08_") + std::to_string(i));
  if (test::BvhFiles("cmu").empty()) MOGRAPH_DATA_MISSING() << "cmu/ not found under " << test::DataDir();
  std::unique_ptr<MotionDatabase> db(LoadOrDie(CmuFiles(names)));
  ASSERT_TRUE(db);
  auto mask = ContactMaskOf(*db);
  ASSERT_TRUE(mask.ok());
  TransitionFinderParams p;
  p.window_frames = kK;
  p.contact_mask = mask.value();
  p.mode = Mode::kDense;
  auto dense = FindTransitions(*db, p);
  ASSERT_TRUE(dense.ok());
  p.mode = Mode::kCandidates;
  p.threshold = dense->threshold_used;
  auto cand = FindTransitions(*db, p);
  ASSERT_TRUE(cand.ok()) << cand.error().message;
  EXPECT_EQ(cand->mode_used, "candidates");
  using Key = std::tuple<int, int, int, int>;
  std::set<Key> found;
  for (const Transition& t : cand->candidates) found.insert({t.from_clip, t.from_frame, t.to_clip, t.to_frame});
  int hit = 0;
  for (const Transition& t : dense->candidates) hit += found.count({t.from_clip, t.from_frame, t.to_clip, t.to_frame});
  const double recall = static_cast<double>(hit) / std::max<size_t>(1, dense->candidates.size());
  const double precision = static_cast<double>(hit) / std::max<size_t>(1, cand->candidates.size());
  std::printf("[ info ] %d frames: dense %zu transitions (%.2f s, %lld pairs), candidates %zu (%.2f s, %lld pairs): "
              "recall %.4f, precision %.4f\n",
              db->num_frames(), dense->candidates.size(), dense->seconds, dense->pairs_evaluated,
              cand->candidates.size(), cand->seconds, cand->pairs_evaluated, recall, precision);
  EXPECT_GT(db->num_frames(), 4000);
  EXPECT_GT(dense->candidates.size(), 200u);
  EXPECT_GE(recall, 0.95);
  // Candidate mode reports true local minima of the same matrix (float kernels of
  // both paths may break near-ties differently; 0.984 at the frame-based body length).
  EXPECT_GE(precision, 0.98);
  EXPECT_LT(cand->pairs_evaluated, dense->pairs_evaluated / 5);
  // The k-NN search's bound (knn_search_steps) is in force: 2 steps a query (one leaf,
  // one branch; the family samples 8x that) find less than the automatic bound (the
  // descents and the propagation still reach most), which finds nearly what the
  // unbounded search finds.
  auto recall_at = [&](long long steps) {
    TransitionFinderParams q = p;
    q.knn_search_steps = steps;
    auto r = FindTransitions(*db, q);
    EXPECT_TRUE(r.ok()) << r.error().message;
    if (!r.ok()) return 0.0;
    std::set<Key> got;
    for (const Transition& t : r->candidates) got.insert({t.from_clip, t.from_frame, t.to_clip, t.to_frame});
    int h = 0;
    for (const Transition& t : dense->candidates) h += got.count({t.from_clip, t.from_frame, t.to_clip, t.to_frame});
    return static_cast<double>(h) / std::max<size_t>(1, dense->candidates.size());
  };
  const double exact_recall = recall_at(-1), tiny_recall = recall_at(2);
  std::printf("[ info ] recall with the k-NN search unbounded %.4f, bounded (automatic) %.4f, at 2 steps %.4f\n",
              exact_recall, recall, tiny_recall);
  EXPECT_GE(recall, exact_recall - 0.02);
  EXPECT_LT(tiny_recall, recall - 0.02);  // measured: 0.9328 against 0.9776
  // Features: one row per valid window, normalisation stored.
  auto cloud = BuildPoseCloud(*db);
  ASSERT_TRUE(cloud.ok());
  auto features = BuildWindowFeatures(*db, *cloud, kK);
  ASSERT_TRUE(features.ok());
  EXPECT_EQ(features->data.cols(), 6 * cloud->num_points());
  EXPECT_EQ(static_cast<size_t>(features->data.rows()), features->windows.size());
  const FeatureNormalisation& norm = cand->feature_normalisation;
  EXPECT_EQ(norm.scale.size(), static_cast<size_t>(features->data.cols()));
  EXPECT_EQ(norm.offset.size(), static_cast<size_t>(features->data.cols()));
  EXPECT_GT(norm.projected_dims, 0);
  EXPECT_LE(norm.projected_dims, 40);
  EXPECT_EQ(norm.projection.size(), static_cast<size_t>(features->data.cols()) * norm.projected_dims);
  EXPECT_TRUE(norm.projected_energy >= 0.99 || norm.projected_dims == 40) << norm.projected_energy;
  // Deterministic: the same candidates again.
  auto again = FindTransitions(*db, p);
  ASSERT_TRUE(again.ok());
  ASSERT_EQ(again->candidates.size(), cand->candidates.size());
  for (size_t i = 0; i < again->candidates.size(); ++i) {
    EXPECT_EQ(again->candidates[i].from_frame, cand->candidates[i].from_frame);
    EXPECT_EQ(again->candidates[i].to_frame, cand->candidates[i].to_frame);
  }
}

// Many near-duplicate takes (issue 16: at 10 h of resampled copies the k nearest
// neighbours of a window were all copies of itself, so candidate mode never evaluated
// a transition between different motions and the SCC share fell from 50 % to 12 %).
// Two different walks, 12 copies of each (moved and turned on the floor: the same
// features), searched with knn = 8: every window's 8 nearest are copies of itself.
// The candidates must still hold the transitions between the two walks that the dense
// search finds, those that arrive in or leave the first copy of either walk (the
// representative take of its family, see RunCandidates), and nearly all others.
// Two generated walks (straight, turning), `copies` copies of each moved and turned on
// the floor (the same features): clips 0..copies-1 the first walk's.
Result<MotionDatabase> CopiedWalks(int copies) {
  core::WalkSpec straight{"straight", 0, false, 4.0};
  core::WalkSpec turn{"turn", 60, false, 4.0};
  const core::Motion walks[2] = {core::GenerateWalk(straight), core::GenerateWalk(turn)};
  std::vector<core::Motion> clips;
  for (int w = 0; w < 2; ++w)
    for (int c = 0; c < copies; ++c) {
      core::Motion m = MoveOnFloor(walks[w], {0.4 * c, 30.0 * c, -20.0 * c});
      m.set_name(std::string(w == 0 ? "straight_" : "turn_") + std::to_string(c));
      clips.push_back(std::move(m));
    }
  return DatabaseOf(std::move(clips));
}

TEST(TransitionFinderCandidates, NearDuplicateTakesDoNotHideTransitionsBetweenMotions) {
  constexpr int kCopies = 12;
  auto db = CopiedWalks(kCopies);
  ASSERT_TRUE(db.ok()) << db.error().message;
  ASSERT_EQ(db->num_clips(), 2 * kCopies);
  TransitionFinderParams p;
  p.window_frames = kK;
  p.threshold = kDefaultRelativeThreshold;
  p.require_contact_match = false;
  p.knn = 8;
  p.takes_per_family = 0;  // every minimum (the budget: TakeBudgetBoundsTheMinimaOfCopies... below)
  auto motion_of = [&](int clip) { return clip / kCopies; };
  auto cross = [&](const Transition& t) { return motion_of(t.from_clip) != motion_of(t.to_clip); };
  p.mode = Mode::kDense;
  auto dense = FindTransitions(*db, p);
  ASSERT_TRUE(dense.ok()) << dense.error().message;
  p.mode = Mode::kCandidates;
  auto cand = FindTransitions(*db, p);
  ASSERT_TRUE(cand.ok()) << cand.error().message;
  using Key = std::tuple<int, int, int, int>;
  std::set<Key> found;
  int cand_cross = 0;
  for (const Transition& t : cand->candidates) {
    found.insert({t.from_clip, t.from_frame, t.to_clip, t.to_frame});
    cand_cross += cross(t);
  }
  int dense_cross = 0, rep_cross = 0, rep_hit = 0, all_hit = 0, cross_hit = 0;
  for (const Transition& t : dense->candidates) {
    const bool hit = found.count({t.from_clip, t.from_frame, t.to_clip, t.to_frame}) > 0;
    all_hit += hit;
    if (!cross(t)) continue;
    ++dense_cross;
    cross_hit += hit;
    if (t.from_clip % kCopies != 0 && t.to_clip % kCopies != 0) continue;  // neither end in a first copy
    ++rep_cross;
    rep_hit += found.count({t.from_clip, t.from_frame, t.to_clip, t.to_frame});
  }
  std::printf("[ info ] dense %zu transitions (%d between the walks, %d of them at a first copy), candidates %zu "
              "(%d between the walks): %d of the %d found; of all, %d found, of those between the walks %d\n",
              dense->candidates.size(), dense_cross, rep_cross, cand->candidates.size(), cand_cross, rep_hit,
              rep_cross, all_hit, cross_hit);
  ASSERT_GT(rep_cross, 20);  // the set has transitions between the walks to find
  EXPECT_GE(rep_hit, 0.9 * rep_cross);
  // And all of them: the transitions between two later copies, and those between the
  // copies of one walk, are reached by propagating the matches found (RunCandidates).
  // Measured: 12,066 of the 12,792 (94.3 %), 8,490 of the 9,216 between the walks
  // (92.1 %); before the propagation 1,736 (13.6 %) and 1,472 (16.0 %).
  EXPECT_GE(all_hit, 0.9 * dense->candidates.size());
  EXPECT_GE(cross_hit, 0.9 * dense_cross);
}

// The take budget (takes_per_family) on copies of two walks: without it the minima a
// frame grow with the copies (every window has one with every copy of itself); with
// it they stay about the same from 4 to 12 copies, every take still has transitions to
// and from the other walk, and candidate mode finds what dense mode with the same
// budget finds.
TEST(TransitionFinderCandidates, TakeBudgetBoundsTheMinimaOfCopiesAndKeepsTheWaysBetweenMotions) {
  TransitionFinderParams p;
  p.window_frames = kK;
  p.threshold = kDefaultRelativeThreshold;
  p.require_contact_match = false;
  p.knn = 8;
  p.image_size = 0;
  struct Run {
    int copies;
    double budget_per_frame = 0, all_per_frame = 0;
  };
  std::vector<Run> runs = {{4}, {12}};
  for (Run& run : runs) {
    auto db = CopiedWalks(run.copies);
    ASSERT_TRUE(db.ok()) << db.error().message;
    const int copies = run.copies;
    auto motion_of = [&](int clip) { return clip / copies; };
    p.mode = Mode::kCandidates;
    p.takes_per_family = 0;
    auto all = FindTransitions(*db, p);
    ASSERT_TRUE(all.ok()) << all.error().message;
    p.takes_per_family = -1;  // candidate mode's default budget
    auto cand = FindTransitions(*db, p);
    ASSERT_TRUE(cand.ok()) << cand.error().message;
    run.all_per_frame = static_cast<double>(all->local_minima) / db->num_frames();
    run.budget_per_frame = static_cast<double>(cand->local_minima) / db->num_frames();
    // Every take keeps ways to and from the other walk.
    std::vector<int> out_cross(db->num_clips(), 0), in_cross(db->num_clips(), 0);
    for (const Transition& t : cand->candidates)
      if (motion_of(t.from_clip) != motion_of(t.to_clip)) {
        ++out_cross[t.from_clip];
        ++in_cross[t.to_clip];
      }
    for (int c = 0; c < db->num_clips(); ++c) {
      EXPECT_GT(out_cross[c], 0) << copies << " copies, clip " << c;
      EXPECT_GT(in_cross[c], 0) << copies << " copies, clip " << c;
    }
    // Like with like: dense mode with the same budget.
    p.mode = Mode::kDense;
    p.takes_per_family = kDefaultTakesPerFamily;
    auto dense = FindTransitions(*db, p);
    ASSERT_TRUE(dense.ok()) << dense.error().message;
    using Key = std::tuple<int, int, int, int>;
    std::set<Key> found;
    for (const Transition& t : cand->candidates) found.insert({t.from_clip, t.from_frame, t.to_clip, t.to_frame});
    int hit = 0;
    for (const Transition& t : dense->candidates) hit += found.count({t.from_clip, t.from_frame, t.to_clip, t.to_frame});
    // A window keeps a way into every family it had one into: the windows leaving for the
    // other walk are (nearly: a kept minimum may lack room for its blend) the same with
    // the budget as without (dense mode: every minimum).
    p.takes_per_family = 0;
    auto dense_all = FindTransitions(*db, p);
    ASSERT_TRUE(dense_all.ok()) << dense_all.error().message;
    auto leaving = [&](const TransitionFinderResult& r) {
      std::set<std::pair<int, int>> windows;
      for (const Transition& t : r.candidates)
        if (motion_of(t.from_clip) != motion_of(t.to_clip)) windows.insert({t.from_clip, t.from_frame});
      return windows.size();
    };
    std::printf("[ info ] %d copies: minima %d without the budget, %d with it (dense with it %d); transitions %zu, "
                "%d of the %zu dense ones with the budget found; windows leaving for the other walk (dense) %zu "
                "without the budget, %zu with it\n",
                copies, all->local_minima, cand->local_minima, dense->local_minima, cand->candidates.size(), hit,
                dense->candidates.size(), leaving(*dense_all), leaving(*dense));
    EXPECT_GE(hit, 0.9 * dense->candidates.size()) << copies << " copies";
    EXPECT_GE(leaving(*dense), 0.98 * leaving(*dense_all)) << copies << " copies";
  }
  // 3x the copies: without the budget the minima a frame grow with them, with it not.
  EXPECT_GT(runs[1].all_per_frame, 2 * runs[0].all_per_frame);
  EXPECT_LT(runs[1].budget_per_frame, 1.25 * runs[0].budget_per_frame);
}

// The finder settings of the tests on the near-duplicate walks: window kK, the default
// threshold, no contact match, knn 8, in `mode`.
TransitionFinderParams CopiedWalksParams(Mode mode) {
  TransitionFinderParams p;
  p.window_frames = kK;
  p.threshold = kDefaultRelativeThreshold;
  p.require_contact_match = false;
  p.knn = 8;
  p.mode = mode;
  return p;
}

// The k-NN search bounded in steps (knn_search_steps; session 18: the k-d tree's exact
// search took more steps a query, and more time a step, as the database grew). On the
// near-duplicate walks (knn 8, no budget: what the search reaches) the automatic bound
// finds nearly what the unbounded search finds (that the bound is in force:
// FlannCandidatesRecallTheDenseTransitions).
TEST(TransitionFinderCandidates, BoundedNeighbourSearchKeepsTheTransitions) {
  auto db = CopiedWalks(12);
  ASSERT_TRUE(db.ok()) << db.error().message;
  TransitionFinderParams p = CopiedWalksParams(Mode::kDense);
  p.takes_per_family = 0;
  p.image_size = 0;
  auto dense = FindTransitions(*db, p);
  ASSERT_TRUE(dense.ok()) << dense.error().message;
  using Key = std::tuple<int, int, int, int>;
  std::set<Key> want;
  for (const Transition& t : dense->candidates) want.insert({t.from_clip, t.from_frame, t.to_clip, t.to_frame});
  p.mode = Mode::kCandidates;
  struct Run {
    long long steps;
    double recall = 0;
    long long pairs = 0;
  };
  std::vector<Run> runs = {{-1}, {0}};
  for (Run& run : runs) {
    p.knn_search_steps = run.steps;
    auto cand = FindTransitions(*db, p);
    ASSERT_TRUE(cand.ok()) << cand.error().message;
    int hit = 0;
    for (const Transition& t : cand->candidates) hit += want.count({t.from_clip, t.from_frame, t.to_clip, t.to_frame});
    run.recall = static_cast<double>(hit) / std::max<size_t>(1, want.size());
    run.pairs = cand->pairs_evaluated;
    std::printf("[ info ] knn_search_steps %lld: %lld pairs evaluated, %zu transitions, recall %.4f of %zu\n",
                run.steps, run.pairs, cand->candidates.size(), run.recall, want.size());
  }
  EXPECT_GE(runs[1].recall, 0.9);
  EXPECT_GE(runs[1].recall, runs[0].recall - 0.02);
  p.knn_search_steps = -2;
  EXPECT_FALSE(FindTransitions(*db, p).ok());
}

// Candidate mode's memory and look-up savings against its reference settings, on the
// near-duplicate walks (many descents, three propagation rounds): the descents' memos
// merged into the known pairs every 2,048 pairs (descent_memo_pairs; the default merges
// once per batch here), and the propagation rounds pairing only minima new since the
// previous round, give exactly what one merge per batch and every pair in every round
// give, on 1 and 2 threads.
TEST(TransitionFinderCandidates, MemoMergesAndRestrictedPropagationDoNotChangeTheResult) {
  auto db = CopiedWalks(12);
  ASSERT_TRUE(db.ok()) << db.error().message;
  TransitionFinderParams p = CopiedWalksParams(Mode::kCandidates);
  p.image_size = 64;
  p.descent_memo_pairs = 1ll << 40;  // never full
  p.propagate_every_pair = true;
  auto reference = FindTransitions(*db, p);
  ASSERT_TRUE(reference.ok()) << reference.error().message;
  std::printf("[ info ] %lld pairs evaluated, %d minima, %zu transitions\n", reference->pairs_evaluated,
              reference->local_minima, reference->candidates.size());
  ASSERT_GT(reference->pairs_evaluated, 20 * 2048);  // many merges below
  ASSERT_GT(reference->candidates.size(), 1000u);
  for (const auto& [threads, memo] : {std::pair{2, 0ll}, std::pair{1, 2048ll}, std::pair{2, 2048ll}}) {
    p.num_threads = threads;
    p.descent_memo_pairs = memo;
    p.propagate_every_pair = false;
    auto r = FindTransitions(*db, p);
    ASSERT_TRUE(r.ok()) << r.error().message;
    ExpectSameTransitionResult(*reference, *r, std::to_string(threads) + " threads, memo " + std::to_string(memo));
  }
}

TEST(TransitionFinderCandidates, FeaturesIgnoreWhereAndWhichWayTheCharacterIs) {
  const auto dir = test::DataDir() / "cmu";
  if (!std::filesystem::exists(dir / "07_01.bvh")) MOGRAPH_DATA_MISSING() << dir / "07_01.bvh" << " not found";
  std::unique_ptr<MotionDatabase> base(LoadOrDie({dir / "07_01.bvh"}));
  ASSERT_TRUE(base);
  std::vector<core::Motion> clips = {base->clips[0], MoveOnFloor(base->clips[0], {-1.3, 55.0, 210.0})};
  auto db = DatabaseOf(std::move(clips));
  ASSERT_TRUE(db.ok());
  auto cloud = BuildPoseCloud(*db);
  ASSERT_TRUE(cloud.ok());
  auto f = BuildWindowFeatures(*db, *cloud, kK);
  ASSERT_TRUE(f.ok());
  const int per_clip = db->clips[0].num_frames() - kK + 1;
  ASSERT_EQ(static_cast<int>(f->windows.size()), 2 * per_clip);
  double worst = 0, typical = 0;
  for (int r = 0; r < per_clip; ++r) {
    worst = std::max(worst, static_cast<double>((f->data.row(r) - f->data.row(r + per_clip)).norm()));
    if (r + 5 < per_clip) typical += (f->data.row(r) - f->data.row(r + 5)).norm() / per_clip;
  }
  EXPECT_LT(worst, 1e-4);
  EXPECT_GT(typical, 100 * worst);
}

}  // namespace
}  // namespace mg::graph
