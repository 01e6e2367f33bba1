// Motion matching on the generated graph: path following, determinism,
// continuity at the switches, request checks; inertialized graph transitions.
#include "graph/motion_matching.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/kinematics.h"
#include "generated_graph.h"
#include "graph/motion_quality.h"
#include "graph/synthesis.h"

namespace mg::graph {
namespace {

SynthesisRequest PathRequest(std::vector<Eigen::Vector2d> path) {
  SynthesisRequest r;
  r.method = SynthesisMethod::kMotionMatching;
  r.path = std::move(path);
  return r;
}

TEST(MotionMatching, FollowsPathDeterministically) {
  const MotionGraphPtr& g = test::GeneratedGraph();
  ASSERT_TRUE(g);
  const SynthesisRequest r = PathRequest({{0, 0}, {0, 500}, {400, 900}});
  auto a = Synthesize(*g, r);
  ASSERT_TRUE(a.ok()) << a.error().message;
  auto b = Synthesize(*g, r);
  ASSERT_TRUE(b.ok());
  ASSERT_EQ(a->motion.num_frames(), b->motion.num_frames());
  for (int f = 0; f < a->motion.num_frames(); ++f) {
    for (int j = 0; j < a->motion.num_joints(); ++j)
      ASSERT_EQ(a->motion.rotation(f, j).coeffs(), b->motion.rotation(f, j).coeffs()) << f << " " << j;
    ASSERT_EQ(a->motion.translation(f, 0), b->motion.translation(f, 0));
  }
  const SynthesisReport& rep = a->report;
  EXPECT_GT(rep.progress, 0.95);
  EXPECT_LT(rep.path_error_mean_bl, 0.25);
  EXPECT_GT(rep.transitions_used, 0);
  EXPECT_EQ(rep.transitions_used + 1, static_cast<int>(rep.segments.size()));
  EXPECT_GT(rep.search.rounds, 0);
  // The graph search on the same request is a different walk.
  SynthesisRequest gs = r;
  gs.method = SynthesisMethod::kGraphSearch;
  auto c = Synthesize(*g, gs);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_GT(c->report.progress, 0.95);
}

TEST(MotionMatching, RefusesConstraintsAndBadOptions) {
  const MotionGraphPtr& g = test::GeneratedGraph();
  ASSERT_TRUE(g);
  SynthesisRequest r = PathRequest({{0, 0}, {0, 500}});
  r.duration_s = 3;
  auto a = Synthesize(*g, r);
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.error().message.find("duration_s"), std::string::npos) << a.error().message;
  r.duration_s.reset();
  r.matching.weights = FeatureWeights{};
  r.matching.weights->w[kFootVelocity] = -1;
  auto b = Synthesize(*g, r);
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.error().message.find("weights.foot_velocity"), std::string::npos) << b.error().message;
  r.matching.weights.reset();
  r.matching.search_interval_s = 0;
  auto c = Synthesize(*g, r);
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.error().message.rfind("matching.search_interval_s: ", 0), 0u) << c.error().message;
}

// Steps a matcher along a zig-zag (switches are needed) and measures the world
// joint positions' second differences at the switch frames.
struct SwitchRun {
  core::Motion motion;
  std::vector<int> switch_frames;
};

SwitchRun RunZigZag(const ServingGraph& serving, double halflife) {
  const MotionGraph& g = serving.graph();
  MotionMatchingOptions o;
  o.halflife_s = halflife;
  auto m = MotionMatcher::Create(serving, 0, 5, {}, o);
  EXPECT_TRUE(m.ok()) << m.error().message;
  SwitchRun run;
  run.motion = core::Motion(g.database().skeleton, g.database().frame_time, 0);
  run.motion.AppendPose(m->Current());
  const double dt = g.database().frame_time;
  for (int f = 0; f < 300; ++f) {
    // Turn left for 2.5 s, then right: the desired path is 120 cm/s ahead along the desired heading.
    const double turn = (f / 75) % 2 == 0 ? 1.0 : -1.0;
    DesiredTrajectory d;
    for (int k = 0; k < 3; ++k) {
      const double t = (k + 1) / 3.0, h = m->heading() + turn * 0.8 * t;
      d.heading[k] = h;
      d.position[k] = m->position() + 120 * t * Eigen::Vector2d(std::sin(m->heading() + turn * 0.4 * t), std::cos(m->heading() + turn * 0.4 * t));
    }
    run.motion.AppendPose(m->Step(d));
    if (m->switched()) run.switch_frames.push_back(run.motion.num_frames() - 1);
  }
  (void)dt;
  return run;
}

double MaxAccelerationAt(const core::Motion& m, const std::vector<int>& frames) {
  const std::vector<Eigen::Vector3d> p = core::GlobalPositions(m);
  const int J = m.num_joints();
  const double dt = m.frame_time();
  double worst = 0;
  for (int s : frames)
    for (int f = std::max(1, s - 1); f <= std::min(m.num_frames() - 2, s + 1); ++f)
      for (int j = 0; j < J; ++j)
        worst = std::max(worst, (p[(f + 1) * J + j] - 2 * p[f * J + j] + p[(f - 1) * J + j]).norm() / (dt * dt));
  return worst;
}

TEST(MotionMatching, SwitchesAreContinuous) {
  const MotionGraphPtr& g = test::GeneratedGraph();
  ASSERT_TRUE(g);
  const SwitchRun with = RunZigZag(*test::GeneratedServing(), 0.1), without = RunZigZag(*test::GeneratedServing(), 0);
  ASSERT_GT(with.switch_frames.size(), 2u);
  // The same switches (the search does not see the offsets).
  EXPECT_EQ(with.switch_frames, without.switch_frames);
  std::vector<const core::Motion*> sources;
  for (const core::Motion& c : g->database().clips) sources.push_back(&c);
  const double source_max = MeasureJointAcceleration(sources).max;
  const double a_with = MaxAccelerationAt(with.motion, with.switch_frames);
  const double a_without = MaxAccelerationAt(without.motion, without.switch_frames);
  EXPECT_LT(a_with, 0.5 * a_without) << "with " << a_with << " without " << a_without << " sources " << source_max;
  EXPECT_LT(a_with, 3 * source_max) << "with " << a_with << " sources " << source_max;
  // Floor trajectory continuous: no step larger than the sources' largest.
  const FloorJump jump = MeasureFloorJump({&with.motion}, g->database().travel);
  EXPECT_LT(jump.max, 1.5 * MeasureFloorJump(sources, g->database().travel).max);
}

TEST(InertializedTransitions, RenderAContinuousWalk) {
  const MotionGraphPtr& g = test::GeneratedGraph();
  ASSERT_TRUE(g);
  SynthesisRequest r;
  r.path = {{0, 0}, {0, 500}, {400, 900}};
  r.foot_cleanup = false;
  auto blend = Synthesize(*g, r);
  ASSERT_TRUE(blend.ok()) << blend.error().message;
  r.transitions = TransitionStyle::kInertialize;
  auto inert = Synthesize(*g, r);
  ASSERT_TRUE(inert.ok()) << inert.error().message;
  EXPECT_EQ(inert->motion.num_frames(), blend->motion.num_frames());
  EXPECT_GT(inert->report.transitions_used, 0);
  EXPECT_GT(inert->report.progress, 0.9);
  const double a_inert = MeasureJointAcceleration(inert->motion).max;
  const double a_blend = MeasureJointAcceleration(blend->motion).max;
  EXPECT_LT(a_inert, 2 * a_blend) << a_inert << " vs " << a_blend;
  // The frames differ from the blend's inside the transition windows.
  bool differs = false;
  for (int f = 0; f < inert->motion.num_frames() && !differs; ++f)
    differs = !inert->motion.translation(f, 0).isApprox(blend->motion.translation(f, 0), 1e-9);
  EXPECT_TRUE(differs);
}

}  // namespace
}  // namespace mg::graph
