// The synthesis stages (graph/synthesis_stages.h) called one at a time on the
// generated default set: run in order they give Synthesize's result byte for byte;
// each stage's own contract is checked alone (Validate's request form and errors,
// Resolve's problem and limits, Search's walk, Render at the graph's rate, Fit's
// corrections, Cleanup's time warp, Measure's figures).
#include "graph/synthesis_stages.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "core/bvh_writer.h"
#include "core/travel.h"
#include "generated_graph.h"
#include "graph/motion_quality.h"
#include "graph/walk.h"

namespace mg::graph {
namespace {

using Eigen::Vector2d;

const MotionGraph& Graph() { return *test::GeneratedGraph(); }
double BodyLength() { return Graph().database().skeleton->CharacteristicLength(); }

SynthesisRequest TurnRequest() {
  const double bl = BodyLength();
  SynthesisRequest r;
  r.path = {{0, 0}, {0, 3.5 * bl}, {3.5 * bl, 3.5 * bl}};
  r.deadline_ms = 60000;
  return r;
}

// All stages in Synthesize's order.
Result<SynthesisResult> RunStages(const SynthesisRequest& request, const SynthesisOptions& so) {
  const MotionGraph& g = Graph();
  auto valid = ValidateStage(g, request);
  if (!valid.ok()) return valid.error();
  auto resolved = ResolveStage(*test::GeneratedServing(), valid->request, so);
  if (!resolved.ok()) return resolved.error();
  auto searched = SearchStage(*test::GeneratedServing(), valid->request, *resolved, so, valid->start);
  if (!searched.ok()) return searched.error();
  auto rendered = RenderStage(g, valid->request, *searched);
  if (!rendered.ok()) return rendered.error();
  const double cap = test::GeneratedServing()->source_acceleration();  // the guards' cap, as Synthesize passes it
  auto fit = FitStage(g, valid->request, *resolved, *searched, so, &*rendered, cap);
  if (!fit.ok()) return fit.error();
  MG_RETURN_IF_ERROR(CleanupStage(g, valid->request, &*rendered, nullptr, cap));
  return MeasureStage(g, *valid, *resolved, std::move(searched).value(), *fit, &*rendered);
}

TEST(SynthesisStagesTest, InOrderTheyAreSynthesize) {
  ASSERT_NE(test::GeneratedGraph(), nullptr);
  SynthesisRequest r = TurnRequest();
  r.fps = 60;  // Cleanup's time warp too
  r.locations.push_back(LocationConstraint{});
  r.locations.back().position = {0, 2 * BodyLength()};
  r.locations.back().time_s = 2;
  r.locations.back().tolerance = 3 * BodyLength();  // met: the retries are not what this test is about
  const SynthesisOptions so;
  auto whole = Synthesize(Graph(), r, so);
  ASSERT_TRUE(whole.ok()) << whole.error().message;
  auto staged = RunStages(r, so);
  ASSERT_TRUE(staged.ok()) << staged.error().message;
  EXPECT_EQ(staged->walk.edges, whole->walk.edges);
  EXPECT_EQ(core::FormatBvh(staged->motion), core::FormatBvh(whole->motion));
  EXPECT_EQ(staged->report.frames, whole->report.frames);
  EXPECT_EQ(staged->report.path_error_mean, whole->report.path_error_mean);
  EXPECT_EQ(staged->report.constraints.size(), whole->report.constraints.size());
  EXPECT_EQ(staged->report.segments.size(), whole->report.segments.size());
  EXPECT_TRUE(staged->report.fitting.applied);
  EXPECT_EQ(staged->report.fitting.mean_error_after_bl, whole->report.fitting.mean_error_after_bl);
}

TEST(SynthesisStagesTest, ValidateGivesTheClipFrameFormOrTheFieldsError) {
  ASSERT_NE(test::GeneratedGraph(), nullptr);
  const MotionDatabase& db = Graph().database();
  SynthesisRequest r = TurnRequest();
  PoseConstraint pc;
  pc.pose = std::make_shared<const core::Motion>(db.clips[0]);
  pc.pose_frame = db.clips[0].num_frames() / 2;
  pc.time_s = 1;
  pc.tolerance_s = 1;
  r.poses.push_back(pc);
  auto valid = ValidateStage(Graph(), r);
  ASSERT_TRUE(valid.ok()) << valid.error().message;
  ASSERT_EQ(valid->matched.size(), 1u);
  ASSERT_TRUE(valid->matched[0].has_value());
  EXPECT_TRUE(valid->request.poses[0].pose == nullptr);
  EXPECT_EQ(valid->request.poses[0].clip, db.sources[valid->matched[0]->clip].name);
  EXPECT_EQ(valid->request.poses[0].frame, valid->matched[0]->frame);
  EXPECT_GE(valid->matched[0]->cost, 0);

  SynthesisRequest bad = TurnRequest();
  bad.fps = 1000;
  auto refused = ValidateStage(Graph(), bad);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(refused.error().message.rfind("fps: expected 0 (the graph's) or 1..", 0), 0u) << refused.error().message;
}

TEST(SynthesisStagesTest, ResolveSetsTheStartTheEndAndTheLimit) {
  ASSERT_NE(test::GeneratedGraph(), nullptr);
  const double dt = Graph().database().frame_time;
  SynthesisRequest r;
  r.duration_s = 3;
  SynthesisOptions so;
  auto resolved = ResolveStage(*test::GeneratedServing(), r, so);
  ASSERT_TRUE(resolved.ok()) << resolved.error().message;
  auto start = ResolveStart(*test::GeneratedServing(), r);
  ASSERT_TRUE(start.ok());
  EXPECT_EQ(resolved->problem.start_node, start->node);
  EXPECT_FALSE(resolved->problem.path.valid());
  EXPECT_EQ(resolved->problem.end_frame, static_cast<int>(std::lround(3 / dt)) + 1);
  EXPECT_EQ(resolved->problem.max_frames, resolved->problem.end_frame);
  EXPECT_TRUE(resolved->schedule == nullptr);

  auto with_path = ResolveStage(*test::GeneratedServing(), TurnRequest(), so);
  ASSERT_TRUE(with_path.ok()) << with_path.error().message;
  EXPECT_TRUE(with_path->problem.path.valid());
  EXPECT_GT(with_path->problem.max_frames, 1);

  so.max_seconds = 2;
  auto refused = ResolveStage(*test::GeneratedServing(), r, so);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().message, "constraints.duration_s: 3 s is longer than the limit of 2.0 s of motion (the server's limit)");
}

// The graph's turning radius is computed once, when a bundle is made (both kinds),
// as EstimateTurnRadius gives it, and Resolve rounds the path's corners with the
// bundle's: TurnRequest's 90-degree corner (legs of 3.5 bl) becomes an arc of that
// radius, 2 r of the legs replaced by pi r / 2 of arc (sampled every 5 degrees:
// chords 1e-4 shorter than the arc).
// The acceleration guards' cap: the sources' largest joint acceleration, over every
// database clip, in both bundles.
TEST(SynthesisStagesTest, TheBundleHoldsTheSourcesLargestAcceleration) {
  ASSERT_NE(test::GeneratedGraph(), nullptr);
  std::vector<const core::Motion*> clips;
  for (const core::Motion& m : Graph().database().clips) clips.push_back(&m);
  const double a = MeasureJointAcceleration(clips).max;
  EXPECT_GT(a, 0);
  EXPECT_NEAR(test::GeneratedServing()->source_acceleration(), a, 1e-9 * a);
  EXPECT_NEAR(ServingGraph::ForSearch(test::GeneratedGraph())->source_acceleration(), a, 1e-9 * a);
}

TEST(SynthesisStagesTest, ResolveRoundsCornersToTheBundlesTurnRadius) {
  ASSERT_NE(test::GeneratedGraph(), nullptr);
  const double bl = BodyLength(), r = EstimateTurnRadius(Graph());
  ASSERT_GT(r, 0.01 * bl);
  ASSERT_LT(r, 1.75 * bl);  // the arc fits within half of each leg
  EXPECT_EQ(test::GeneratedServing()->turn_radius(), r);
  EXPECT_EQ(ServingGraph::ForSearch(test::GeneratedGraph())->turn_radius(), r);
  auto resolved = ResolveStage(*test::GeneratedServing(), TurnRequest(), SynthesisOptions{});
  ASSERT_TRUE(resolved.ok()) << resolved.error().message;
  EXPECT_NEAR(resolved->problem.path.length(), 7 * bl - (2 - M_PI / 2) * r, 1e-3 * r) << "radius " << r / bl << " bl";
}

TEST(SynthesisStagesTest, SearchRenderFitCleanupMeasureAlone) {
  ASSERT_NE(test::GeneratedGraph(), nullptr);
  const MotionGraph& g = Graph();
  const MotionDatabase& db = g.database();
  const double bl = BodyLength();
  SynthesisRequest r = TurnRequest();
  const SynthesisOptions so;
  auto valid = ValidateStage(g, r);
  ASSERT_TRUE(valid.ok());
  auto resolved = ResolveStage(*test::GeneratedServing(), valid->request, so);
  ASSERT_TRUE(resolved.ok());

  // Search: a walk that covers the path, its statistics.
  auto searched = SearchStage(*test::GeneratedServing(), valid->request, *resolved, so, valid->start);
  ASSERT_TRUE(searched.ok()) << searched.error().message;
  const SearchOutcome& oc = searched->outcome;
  EXPECT_TRUE(oc.covered);
  EXPECT_GT(oc.frames, 1);
  EXPECT_GT(searched->stats.expanded, 0);

  // Render: graph-rate frames, cut at the walk's end, on the walk's floor samples.
  auto rendered = RenderStage(g, valid->request, *searched);
  ASSERT_TRUE(rendered.ok()) << rendered.error().message;
  ASSERT_EQ(rendered->motion.num_frames(), oc.frames);
  EXPECT_EQ(rendered->motion.frame_time(), db.frame_time);
  EXPECT_EQ(static_cast<int>(rendered->origins.size()), oc.frames);
  const std::vector<FloorSample> samples = WalkFloorSamples(g, oc.walk);
  const core::FloorTrajectory before = core::ComputeFloorTrajectory(rendered->motion, db.travel);
  for (int f = 0; f < oc.frames; ++f) ASSERT_LT((before.position[f] - samples[f].position).norm(), 1e-6 * bl) << f;

  // Fit: corrections per frame, applied to the rendered motion; the fitted walk is
  // at least as close to the path. Off: nothing.
  auto fit = FitStage(g, valid->request, *resolved, *searched, so, &*rendered);
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  ASSERT_TRUE(fit->has_value());
  const std::vector<core::FloorTransform>& corr = (*fit)->corrections;
  ASSERT_GE(static_cast<int>(corr.size()), oc.frames);
  const core::FloorTrajectory after = core::ComputeFloorTrajectory(rendered->motion, db.travel);
  for (int f = 0; f < oc.frames; ++f)
    ASSERT_LT((after.position[f] - core::Apply(corr[f], samples[f].position)).norm(), 1e-6 * bl) << f;
  EXPECT_LE(MeasurePathDeviation(after.position, r.path, bl).mean,
            MeasurePathDeviation(before.position, r.path, bl).mean + 1e-9);
  SynthesisRequest no_fit = valid->request;
  no_fit.path_fitting = false;
  auto none = FitStage(g, no_fit, *resolved, *searched, so);
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value());

  // Cleanup: feet cleaned (contacts carried), time-warped to the request's rate.
  RenderedWalk at_60 = *rendered;
  SynthesisRequest r60 = valid->request;
  r60.fps = 60;
  ASSERT_TRUE(CleanupStage(g, r60, &at_60).ok());
  EXPECT_EQ(at_60.motion.name(), "synthesized");
  EXPECT_NEAR(at_60.motion.fps(), 60, 1e-9);
  EXPECT_NEAR(at_60.motion.duration(), rendered->motion.duration(), 1.0 / 60);
  EXPECT_EQ(at_60.contacts.num_frames, oc.frames);
  ASSERT_TRUE(CleanupStage(g, valid->request, &*rendered).ok());
  EXPECT_EQ(rendered->motion.num_frames(), oc.frames);

  // Measure: the report's figures from the output.
  const core::Motion motion = rendered->motion;
  auto res = MeasureStage(g, *valid, *resolved, *searched, *fit, &*rendered);
  ASSERT_TRUE(res.ok()) << res.error().message;
  EXPECT_EQ(res->report.frames, oc.frames);
  EXPECT_EQ(res->report.search.expanded, searched->stats.expanded);
  const PathDeviation pd =
      MeasurePathDeviation(core::ComputeFloorTrajectory(motion, db.travel).position, r.path, bl);
  EXPECT_EQ(res->report.path_error_mean, pd.mean);
  EXPECT_EQ(res->report.progress, pd.progress);
  EXPECT_FALSE(res->report.segments.empty());
  EXPECT_EQ(core::FormatBvh(res->motion), core::FormatBvh(motion));
}

}  // namespace
}  // namespace mg::graph
