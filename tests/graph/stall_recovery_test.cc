// Path search stall recovery (path_search.h PathSearchOptions::stall_recovery) on
// real cases: the shared cmu/ set built with default parameters, a sharp turn after
// 5 m. Without recovery the walk overshoots the corner and settles in a loop of
// in-place motion whose exits lie beyond the search horizon until the frame cap;
// with it the search goes back before the stall and walks the second leg. The
// cases depend on the graph: when a change to the build makes one stop stalling, the
// test says so and a new case must be found (scan corners of 60-150 degrees).
#include <gtest/gtest.h>

#include <Eigen/Core>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "graph/graph_builder.h"
#include "graph/motion_quality.h"
#include "graph/synthesis.h"
#include "path_suite.h"
#include "test_data.h"

namespace mg::graph {
namespace {

// A graph of the shared cmu/ set, built once per test suite (each suite's
// SetUpTestSuite says with which params).
class CmuGraphTest : public ::testing::Test {
 protected:
  static void BuildCmu(const BuildParams& params) {
    const auto dir = test::DataDir() / "cmu";
    if (!std::filesystem::is_directory(dir)) return;
    auto out = BuildGraphFromFiles({dir}, params);
    if (out.ok()) graph_ = new MotionGraphPtr(out->graph);
    else error_ = new std::string(out.error().message);
  }
  static void TearDownTestSuite() {
    delete graph_;
    delete error_;
    graph_ = nullptr;
    error_ = nullptr;
  }
  void SetUp() override {
    // The data is there but its build failed: a failure, never a skip.
    if (error_) FAIL() << "building cmu/ failed: " << *error_;
    if (!graph_) MOGRAPH_DATA_MISSING() << "cmu/ not found under " << test::DataDir();
  }
  static MotionGraphPtr* graph_;
  static std::string* error_;
};
MotionGraphPtr* CmuGraphTest::graph_ = nullptr;
std::string* CmuGraphTest::error_ = nullptr;

class StallRecoveryTest : public CmuGraphTest {
 protected:
  static void SetUpTestSuite() {
    // A sparsely connected graph, where searches do stall: the automatic threshold's
    // old connectivity target (half of the frames; the default 0.8 connects cmu/ so
    // well that these corners no longer stall).
    BuildParams params;
    params.connectivity = 0.5;
    BuildCmu(params);
  }
};

TEST_F(StallRecoveryTest, ALeftTurnThatStallsWithoutRecoveryIsWalkedWithIt) {
  const MotionGraph& g = **graph_;
  const double bl = g.database().skeleton->CharacteristicLength();
  const double m = 17.73;  // CMU skeleton units per metre (data README)
  SynthesisRequest rq;
  // 5 m, then a 140-degree turn to the left (heading -140 deg), 6 m. (Session 13: the
  // forced rest of an edge in the search's estimate cured the earlier case, 120 degrees
  // and 5 m; a scan of 60..175 degrees either side with second legs of 4, 5 and 6 m found
  // 13 that still stall without recovery; this one: 999 frames, progress 0.574, and with
  // recovery 273 frames, 0.991.)
  const double turn = -140 * M_PI / 180;
  rq.path = {{0, 0}, {0, 5 * m}, {6 * m * std::sin(turn), 5 * m + 6 * m * std::cos(turn)}};
  rq.deadline_ms = 60000;  // far from binding: the expansion budget decides, the same walk on any machine
  SynthesisOptions so;
  so.render = false;

  so.search.stall_recovery = false;
  auto without = Synthesize(g, rq, so);
  ASSERT_TRUE(without.ok()) << without.error().message;
  so.search.stall_recovery = true;
  auto with = Synthesize(g, rq, so);
  ASSERT_TRUE(with.ok()) << with.error().message;
  const SynthesisReport& a = without->report;
  const SynthesisReport& b = with->report;
  std::printf("[ info ] without recovery: %d frames, progress %.3f, final distance %.2f bl; with: %d frames, "
              "progress %.3f, final distance %.2f bl\n",
              a.frames, a.progress, a.final_distance / bl, b.frames, b.progress, b.final_distance / bl);
  // The case still stalls without recovery (if not, it no longer tests anything:
  // find another one).
  EXPECT_LT(a.progress, 0.9);
  EXPECT_GT(a.frames, 30 * 30);
  // With recovery the path is covered in a walking time.
  EXPECT_GE(b.progress, 0.98);
  EXPECT_LT(b.final_distance, 0.5 * bl);
  EXPECT_LT(b.frames, 20 * 30);  // 10 m at a walk ~ 8 s; 20 s is generous
  // The report counts the recovery (SearchStats::replans, backtracks): none without it.
  EXPECT_EQ(a.search.replans + a.search.backtracks, 0);
  EXPECT_GT(b.search.replans + b.search.backtracks, 0);
}

// A walk that keeps stalling: past the corner it edges along the path in in-place
// motion, and each recovery's doubled horizon alone finds nothing better. The
// escalating time weight of repeated recoveries makes the creep dearer than the way
// out.
// The case: 5 m, then a 145-degree turn to the right (heading +145 deg), 6 m, from the
// default start: 26.1 s without the escalation, 11.0 s with it (session 13, after the
// forced rest of an edge entered the search's estimate, which cured the session-9 case
// below: 5 m + 6 m at -145 degrees; the same scan as above found four that still creep).
// Session 9's record: Without the escalation (every recovery with the same time weight)
// the walk creeps for 42.9 s; with it, 9.3 s (measured when the case was chosen, in
// session 9, on the cmu/ default graph of 15588 transitions, with recovery rounds that
// commit 2C and halve the beam past H). Earlier cases stopped stalling as the graph and
// the recovery improved: a 135-degree right turn (8.8 s both ways on the 15588-transition
// graph), then 5 m + 5 m at -150 degrees (9.2 s both ways with the halved beam). A probe
// of 60..175 degrees either side with second legs of 4, 5 and 6 m (144 cases) found two
// that still creep without the escalation: this one, and +145 degrees with 6 m.
TEST_F(StallRecoveryTest, RepeatedStallsWeighTimeMore) {
  const MotionGraph& g = **graph_;
  const double m = 17.73;  // CMU skeleton units per metre (data README)
  SynthesisRequest rq;
  const double turn = 145 * M_PI / 180;
  rq.path = {{0, 0}, {0, 5 * m}, {6 * m * std::sin(turn), 5 * m + 6 * m * std::cos(turn)}};
  rq.deadline_ms = 60000;
  SynthesisOptions so;
  so.render = false;

  so.search.stall_time_weight_step = 0;  // recoveries with the longer horizon only
  auto flat = Synthesize(g, rq, so);
  ASSERT_TRUE(flat.ok()) << flat.error().message;
  so.search.stall_time_weight_step = PathSearchOptions{}.stall_time_weight_step;
  auto escalated = Synthesize(g, rq, so);
  ASSERT_TRUE(escalated.ok()) << escalated.error().message;
  const SynthesisReport& a = flat->report;
  const SynthesisReport& b = escalated->report;
  std::printf("[ info ] flat: %.1f s, progress %.3f, mean deviation %.3f bl; escalated: %.1f s, progress %.3f, "
              "mean deviation %.3f bl\n",
              a.duration_s, a.progress, a.path_error_mean_bl, b.duration_s, b.progress, b.path_error_mean_bl);
  // Without the escalation the walk creeps, at least twice as long (if not, the case no
  // longer tests anything).
  EXPECT_GT(a.duration_s, 2 * b.duration_s);
  // With it, 10 m take a walking time and the path is covered.
  EXPECT_LT(b.duration_s, 12);
  EXPECT_GE(b.progress, 0.98);
  EXPECT_LT(b.path_error_mean_bl, 0.15);
}

// The default cmu/ graph (default params: longer blends for costlier
// transitions open cheap ways to stand still near a corner, e.g. the in-place
// "wash self" clip 02_10).
class DefaultGraphStallTest : public CmuGraphTest {
 protected:
  static void SetUpTestSuite() { BuildCmu(BuildParams{}); }
};

// A suite path searched twice (no rendering), with a stall option of the search off
// and then on: the expansions decide, the same walk on any machine.
struct OffAndOn {
  SynthesisResult off, on;
};
OffAndOn SearchWithAndWithout(const MotionGraph& g, const bench::SuitePath& p, bool PathSearchOptions::*option) {
  SynthesisRequest rq;
  rq.path = p.points;
  rq.deadline_ms = 60000;
  SynthesisOptions so;
  so.render = false;
  so.search.*option = false;
  auto off = Synthesize(g, rq, so);
  so.search.*option = true;
  auto on = Synthesize(g, rq, so);
  if (!off.ok() || !on.ok()) ADD_FAILURE() << (off.ok() ? on.error().message : off.error().message);
  if (!off.ok() || !on.ok()) return {};
  return {std::move(*off), std::move(*on)};
}

// stall_replan: a round whose plan would stand still is searched again with the
// long horizon before anything is committed, and a long round that still would
// goes back at once, instead of walking 2 H frames of standing still before the
// stall detector goes back 3 H. Cases from the random suite (tests/path_suite.h,
// the bench's paths), measured when chosen (session 11, the default graph of
// 18160 transitions): seed 11 path 25, a 48-degree corner, 43262 -> 21017
// expansions; seed 11 path 23, a 5-leg zigzag, 138283 -> 48160, mean deviation
// 0.044 -> 0.017 bl. If a case stops idling (a change to the build or the search),
// the ratio fails here: find another case (synth_quality_bench seeds 11-15,
// the paths with the most expansions per frame).
TEST_F(DefaultGraphStallTest, IdlePlansAreSearchedAgainBeforeTheyAreWalked) {
  const MotionGraph& g = **graph_;
  const auto suite = bench::Suite(17.73, 11);  // CMU units per metre (data README)
  for (const int k : {25, 23}) {
    SCOPED_TRACE("suite seed 11 path " + std::to_string(k) + ": " + suite[k].what);
    const OffAndOn r = SearchWithAndWithout(g, suite[k], &PathSearchOptions::stall_replan);
    ASSERT_FALSE(HasFailure());
    const SynthesisReport& a = r.off.report;  // found when walked
    const SynthesisReport& b = r.on.report;   // found before
    std::printf("[ info ] path %d: stall found when walked: %lld expansions, %d frames, mean deviation %.3f bl; "
                "before: %lld, %d frames, %.3f bl\n",
                k, a.search.expanded, a.frames, a.path_error_mean_bl, b.search.expanded, b.frames,
                b.path_error_mean_bl);
    EXPECT_LT(b.search.expanded, 0.7 * a.search.expanded);
    // Reported: the late detector went back and never replanned; the early one replanned.
    EXPECT_EQ(a.search.replans, 0);
    EXPECT_GT(a.search.backtracks, 0);
    EXPECT_GT(b.search.replans, 0);
    EXPECT_GE(b.progress, 0.98);
    EXPECT_LE(b.path_error_mean_bl, a.path_error_mean_bl + 0.01);
    EXPECT_FALSE(b.search.deadline_hit || b.search.budget_hit);
  }
}

// stall_early_backtrack: a replan whose plan stands still over two of its commits
// goes back at once, where the next (recovery) round would have gone after
// standing still too. Case from the random suite, measured when chosen (session
// 16, the default graph of 18160 transitions): seed 11 path 13, a 3-leg zigzag
// with a 66-degree corner, the slowest suite path by real-time factor: the same
// walk, 52557 -> 46247 expansions and 12 -> 11 rounds (the round skipped cost
// 6310). If the case stops stalling (a change to the build or the search), the
// replan or backtrack checks fail here: find another (synth_quality_bench
// seeds 11-15, the paths with "1 / 1" in the last column).
TEST_F(DefaultGraphStallTest, ReplansThatStandStillGoBackAtOnce) {
  const MotionGraph& g = **graph_;
  const auto suite = bench::Suite(17.73, 11);  // CMU units per metre (data README)
  SCOPED_TRACE("suite seed 11 path 13: " + suite[13].what);
  const OffAndOn r = SearchWithAndWithout(g, suite[13], &PathSearchOptions::stall_early_backtrack);
  ASSERT_FALSE(HasFailure());
  const SynthesisReport& a = r.off.report;  // the next round decides
  const SynthesisReport& b = r.on.report;   // back at once
  std::printf("[ info ] next round decides: %lld expansions, %d rounds; back at once: %lld, %d rounds\n",
              a.search.expanded, a.search.rounds, b.search.expanded, b.search.rounds);
  // The case: one replan, then one backtrack, either way.
  ASSERT_EQ(a.search.replans, 1);
  ASSERT_EQ(a.search.backtracks, 1);
  EXPECT_EQ(b.search.replans, 1);
  EXPECT_EQ(b.search.backtracks, 1);
  // The same walk, one round fewer.
  EXPECT_EQ(r.off.walk.edges, r.on.walk.edges);
  EXPECT_EQ(a.frames, b.frames);
  EXPECT_EQ(b.search.rounds, a.search.rounds - 1);
  EXPECT_LT(b.search.expanded, 0.95 * a.search.expanded);
  EXPECT_FALSE(b.search.deadline_hit || b.search.budget_hit);
}

// The search's limits (max_expansions here, deadline_ms alike) are shared out
// round by round (Searcher::ShareLimits). A long path's rounds were counted at
// the graph's reference pace (v_ref, 0.59 m/s on cmu/) and each got twice the
// even share: a walk at 1 m/s was counted ~3x over, the standing start's first
// rounds were cut, the walk was locked into the slow gait they left it in and
// used a fraction of its limit. Measured when written (the default graph,
// 120 m straight): unlimited 2074 frames, 97,329 expansions, max deviation
// 0.022 bl; with 250,000 expansions allowed the old sharing gave 3461 frames,
// 29,733 expansions used, max 0.793 bl. Now the pace walked so far counts the
// rounds, and a round may take more while the median round says the others
// will not need it: 1.5x the unlimited walk's expansions give the same walk.
TEST_F(DefaultGraphStallTest, LongPathsShareTheirLimitsByWhatRoundsNeed) {
  const MotionGraph& g = **graph_;
  const double u = 17.73;  // CMU units per metre (data README)
  SynthesisRequest rq;
  rq.path = {{0, 0}, {120 * u, 0}};
  rq.deadline_ms = 600000;  // the expansions decide, on any machine
  SynthesisOptions so;
  so.render = false;
  auto free = Synthesize(g, rq, so);
  ASSERT_TRUE(free.ok()) << free.error().message;
  rq.max_expansions = free->report.search.expanded * 3 / 2;
  auto limited = Synthesize(g, rq, so);
  ASSERT_TRUE(limited.ok()) << limited.error().message;
  std::printf("[ info ] unlimited: %d frames, %lld expansions, max deviation %.3f bl; %lld allowed: %d frames, "
              "%lld expansions, max %.3f bl\n",
              free->report.frames, free->report.search.expanded, free->report.path_error_max_bl, rq.max_expansions,
              limited->report.frames, limited->report.search.expanded, limited->report.path_error_max_bl);
  EXPECT_FALSE(free->report.search.budget_hit);
  EXPECT_FALSE(limited->report.search.budget_hit);
  EXPECT_EQ(limited->walk.edges, free->walk.edges);
  EXPECT_EQ(limited->report.frames, free->report.frames);
}

// NarrowRound: with far fewer expansions than a walk needs, every round searched
// at the full beam was stopped by its share a few frames deep and kept its greedy
// incumbent, and the walk, greedy from round to round, left the path. A round now
// narrows its beam to what an even split of the limit pays for and reaches its
// horizon. Measured when written with `mograph synth --no-path-fitting` (the
// default graph; 8 legs of 10 m turning 60-130 degrees either way; unlimited:
// 110,040 expansions, 2209 frames, mean deviation 0.022 bl), with 10 / 12 / 15 /
// 20 % of the expansions allowed: before, mean 19.9 / 19.9 / 2.49 / 2.49 bl, max
// 44.2 / 44.2 / 10.3 / 10.3 bl, progress 0.125 / 0.125 / 1 / 1; now mean 0.188 /
// 0.653 / 0.075 / 0.185 bl, max 1.18 / 3.02 / 0.46 / 1.92 bl, progress >= 0.93.
// Which walk a short limit gives is chaotic (a few expansions more or less change
// it), so the test asks what holds for all of them: the walk keeps to the path.
TEST_F(DefaultGraphStallTest, ShortLimitsNarrowTheBeamAndTheWalkKeepsToThePath) {
  const MotionGraph& g = **graph_;
  const double u = 17.73;  // CMU units per metre (data README)
  SynthesisRequest rq;
  rq.path = {{0, 0}};
  double heading = 0;
  for (double turn : {100, -60, 120, -90, 70, -130, 90, -100}) {
    rq.path.push_back(rq.path.back() + 10 * u * Eigen::Vector2d(std::cos(heading), std::sin(heading)));
    heading += turn * M_PI / 180;
  }
  rq.deadline_ms = 600000;  // the expansions decide, on any machine
  SynthesisOptions so;
  so.render = false;
  auto free = Synthesize(g, rq, so);
  ASSERT_TRUE(free.ok()) << free.error().message;
  EXPECT_FALSE(free->report.search.budget_hit);
  int close = 0;  // walks with mean deviation <= 0.3 bl
  for (int percent : {10, 12, 15, 20}) {
    rq.max_expansions = free->report.search.expanded * percent / 100;
    auto limited = Synthesize(g, rq, so);
    ASSERT_TRUE(limited.ok()) << limited.error().message;
    const SynthesisReport& r = limited->report;
    std::printf("[ info ] %d %% of %lld expansions: %d frames, mean deviation %.3f bl, max %.3f bl, progress %.3f\n",
                percent, free->report.search.expanded, r.frames, r.path_error_mean_bl, r.path_error_max_bl, r.progress);
    EXPECT_TRUE(r.search.budget_hit);
    EXPECT_LE(r.search.expanded, rq.max_expansions);
    EXPECT_GE(r.progress, 0.9) << percent << " %";
    EXPECT_LE(r.path_error_mean_bl, 1.0) << percent << " %";
    EXPECT_LE(r.path_error_max_bl, 4.0) << percent << " %";
    close += r.path_error_mean_bl <= 0.3;
  }
  EXPECT_GE(close, 3);
}

// PathSearchOptions::anchor_drift_bl: a walk's floor arc grows faster than its
// progress along the path (hip sway), so without re-anchoring the reference point
// runs ahead of the character by ~0.15 % of the distance and a zigzag at the end
// of a long straight is cut. Measured when written (the default graph, 18160
// transitions): 400 m then 4 legs of 3 m at +-90 degrees, max deviation 0.811 bl
// without, 0.072 bl with (300 m: 0.397 / 0.092; 500 m: 0.633 / 0.121).
TEST_F(DefaultGraphStallTest, LongPathsAreReanchoredAndKeepTheirCorners) {
  const MotionGraph& g = **graph_;
  const double u = 17.73;  // CMU units per metre (data README)
  SynthesisRequest rq;
  rq.path = {{0, 0}, {400 * u, 0}};
  Eigen::Vector2d dir(1, 0);
  for (int leg = 0; leg < 4; ++leg) {
    dir = leg % 2 == 0 ? Eigen::Vector2d(-dir.y(), dir.x()) : Eigen::Vector2d(dir.y(), -dir.x());
    rq.path.push_back(rq.path.back() + 3 * u * dir);
  }
  rq.deadline_ms = 60000;  // the expansions decide, the same walk on any machine
  SynthesisOptions so;
  so.render = false;
  so.search.anchor_drift_bl = 0;
  auto drifting = Synthesize(g, rq, so);
  ASSERT_TRUE(drifting.ok()) << drifting.error().message;
  so.search.anchor_drift_bl = PathSearchOptions{}.anchor_drift_bl;
  auto anchored = Synthesize(g, rq, so);
  ASSERT_TRUE(anchored.ok()) << anchored.error().message;
  const SynthesisReport& a = drifting->report;
  const SynthesisReport& b = anchored->report;
  std::printf("[ info ] 400 m + zigzag: without re-anchoring %d frames, max deviation %.3f bl, mean %.3f bl; "
              "with: %d frames, %.3f bl, %.3f bl\n",
              a.frames, a.path_error_max_bl, a.path_error_mean_bl, b.frames, b.path_error_max_bl, b.path_error_mean_bl);
  EXPECT_GE(b.progress, 0.98);
  EXPECT_LE(b.path_error_max_bl, 0.15);
  EXPECT_LT(b.path_error_max_bl, 0.5 * a.path_error_max_bl);
  EXPECT_FALSE(b.search.deadline_hit || b.search.budget_hit);
}

}  // namespace
}  // namespace mg::graph
