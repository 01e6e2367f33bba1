// The build's stages called one by one: each does its own job on a typed input, and
// composed by hand they give exactly what BuildGraph gives.
#include "graph/build_stages.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <tuple>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "core/body_analysis.h"
#include "core/locomotion_generator.h"
#include "core/source_layout.h"
#include "graph/canonical_clips.h"
#include "graph/blend_window.h"
#include "graph/graph_builder.h"
#include "graph/motion_graph.h"
#include "graph/walk_renderer.h"
#include "test_data.h"

namespace mg::graph {
namespace {

// Everything but the wall times.
void ExpectSameReport(const BuildReport& a, const BuildReport& b) {
  EXPECT_EQ(a.clips_in, b.clips_in);
  EXPECT_EQ(a.source_frames_in, b.source_frames_in);
  EXPECT_EQ(a.hygiene_findings, b.hygiene_findings);
  EXPECT_EQ(a.rejected_clips, b.rejected_clips);
  EXPECT_EQ(a.notes, b.notes);
  EXPECT_EQ(a.pieces, b.pieces);
  EXPECT_EQ(a.frames_in, b.frames_in);
  EXPECT_EQ(a.window_frames, b.window_frames);
  EXPECT_EQ(a.body_length, b.body_length);
  EXPECT_EQ(a.pairs_evaluated, b.pairs_evaluated);
  EXPECT_EQ(a.threshold, b.threshold);
  EXPECT_EQ(a.threshold_mode, b.threshold_mode);
  EXPECT_EQ(a.local_minima, b.local_minima);
  EXPECT_EQ(a.dropped_by_contacts, b.dropped_by_contacts);
  EXPECT_EQ(a.candidate_transitions, b.candidate_transitions);
  EXPECT_EQ(a.transitions, b.transitions);
  EXPECT_EQ(a.nodes, b.nodes);
  EXPECT_EQ(a.edges, b.edges);
  EXPECT_EQ(a.frames_kept, b.frames_kept);
  EXPECT_EQ(a.scc_share, b.scc_share);
}

TEST(BuildStagesTest, StagesComposedByHandEqualBuildGraph) {
  const BuildParams params;
  BuildReport rep;
  auto pieces = CleanStage(ClipSet{core::GenerateLocomotionSet(), {}}, params, &rep);
  ASSERT_TRUE(pieces.ok()) << pieces.error().message;
  auto resampled = ResampleStage(std::move(pieces).value(), params, &rep);
  ASSERT_TRUE(resampled.ok()) << resampled.error().message;
  auto db = DatabaseStage(std::move(resampled).value(), params, &rep);
  ASSERT_TRUE(db.ok()) << db.error().message;
  const std::shared_ptr<const MotionDatabase> database = db.value();
  auto contacts = ContactsStage(*database, params, &rep);
  ASSERT_TRUE(contacts.ok()) << contacts.error().message;
  EXPECT_EQ(static_cast<int>(contacts->size()), database->num_frames());
  auto found = TransitionsStage(database, contacts.value(), params, &rep);
  ASSERT_TRUE(found.ok()) << found.error().message;
  auto graph = GraphStage(database, found->candidates, params, &rep);
  ASSERT_TRUE(graph.ok()) << graph.error().message;

  auto built = BuildGraph(core::GenerateLocomotionSet(), {}, params);
  ASSERT_TRUE(built.ok()) << built.error().message;
  ExpectSameReport(rep, built->report);
  const auto& a = graph.value()->transitions();
  const auto& b = built->graph->transitions();
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].from_clip, b[i].from_clip);
    EXPECT_EQ(a[i].from_frame, b[i].from_frame);
    EXPECT_EQ(a[i].to_frame, b[i].to_frame);
    EXPECT_EQ(a[i].cost, b[i].cost);
  }
  // A stage called without a report sink does the same work.
  auto quiet = TransitionsStage(database, contacts.value(), params);
  ASSERT_TRUE(quiet.ok());
  EXPECT_EQ(quiet->candidates.size(), found->candidates.size());
}

TEST(BuildStagesTest, TransitionsInBlocksEqualTheWholeStage) {
  BuildParams params;
  params.mode = BuildMode::kDense;
  auto db = DatabaseFromClips(ClipSet{core::GenerateLocomotionSet(), {}}, params);
  ASSERT_TRUE(db.ok()) << db.error().message;
  const std::shared_ptr<const MotionDatabase> database = db.value();
  auto contacts = ContactsStage(*database, params);
  ASSERT_TRUE(contacts.ok());
  BuildReport whole_report;
  auto whole = TransitionsStage(database, contacts.value(), params, &whole_report);
  ASSERT_TRUE(whole.ok()) << whole.error().message;
  for (int shards : {1, 3, 7}) {
    std::vector<TransitionMinima> blocks;
    for (int s = shards - 1; s >= 0; --s) {  // any order
      auto b = TransitionBlockStage(database, contacts.value(), params, MinimaShard{s, shards});
      ASSERT_TRUE(b.ok()) << b.error().message;
      blocks.push_back(std::move(b).value());
    }
    // Each block holds its own minima only; together they hold all of them.
    size_t minima = 0;
    for (const TransitionMinima& b : blocks) minima += b.minima.size();
    EXPECT_EQ(static_cast<int>(minima), whole->local_minima);
    BuildReport rep;
    auto merged = MergeTransitionsStage(database, contacts.value(), params, blocks, &rep);
    ASSERT_TRUE(merged.ok()) << merged.error().message;
    ExpectSameReport(rep, whole_report);
    ASSERT_EQ(merged->candidates.size(), whole->candidates.size()) << shards << " shards";
    for (size_t i = 0; i < merged->candidates.size(); ++i) {
      EXPECT_EQ(merged->candidates[i].from_frame, whole->candidates[i].from_frame);
      EXPECT_EQ(merged->candidates[i].to_frame, whole->candidates[i].to_frame);
      EXPECT_EQ(merged->candidates[i].cost, whole->candidates[i].cost);
    }
    EXPECT_EQ(merged->image.values, whole->image.values);
    if (shards > 1) {
      blocks.pop_back();  // shard 0
      auto missing = MergeTransitionsStage(database, contacts.value(), params, blocks);
      ASSERT_FALSE(missing.ok());
      // The stage's prefix once: "build: transitions: shard 0/N missing ...".
      EXPECT_EQ(missing.error().message.rfind("build: transitions: shard 0/" + std::to_string(shards) + " missing", 0), 0u)
          << missing.error().message;
    }
  }
  auto outside = TransitionBlockStage(database, contacts.value(), params, MinimaShard{3, 3});
  ASSERT_FALSE(outside.ok());
  EXPECT_EQ(outside.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(outside.error().message, "build: transitions: shard: expected 0 <= index < count, got 3/3");
  // The merge stage too names the stage once.
  auto none = MergeTransitionsStage(database, contacts.value(), params, {});
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.error().message, "build: transitions: no minima shards");
  BuildParams knn = params;
  knn.mode = BuildMode::kCandidates;
  EXPECT_FALSE(TransitionBlockStage(database, contacts.value(), knn, MinimaShard{0, 2}).ok());
}

// The automatic threshold's two stages, one after the other: the finder gives the
// first stage's result and every transition below the cap; ConnectivityStage chooses
// again among those. TransitionsStage is exactly the two.
TEST(BuildStagesTest, ConnectivityStageFollowsTheFinder) {
  const BuildParams params;  // automatic threshold
  auto db = DatabaseFromClips(ClipSet{core::GenerateLocomotionSet(), {}}, params);
  ASSERT_TRUE(db.ok()) << db.error().message;
  const std::shared_ptr<const MotionDatabase> database = db.value();
  auto contacts = ContactsStage(*database, params);
  ASSERT_TRUE(contacts.ok());
  const TransitionFinderParams tp = TransitionParamsFor(contacts.value(), params);
  auto first = FindTransitions(*database, tp);
  ASSERT_TRUE(first.ok()) << first.error().message;
  ASSERT_TRUE(first->below_cap.has_value());
  const BelowCapTransitions& pool = *first->below_cap;
  ASSERT_EQ(pool.transitions.size(), pool.minimum_cost.size());
  EXPECT_GE(pool.transitions.size(), first->candidates.size());
  size_t below_first = 0;
  EXPECT_EQ(pool.cap, AutoThresholdCap(params.window_frames(), params.max_blend_scale));
  EXPECT_EQ(pool.cap, 2 * kAutoThresholdMax);  // the longest blend, 2 windows, takes twice the cost
  for (size_t i = 0; i < pool.transitions.size(); ++i) {
    EXPECT_LT(pool.minimum_cost[i], pool.cap);
    below_first += pool.minimum_cost[i] < first->threshold_used;
  }
  EXPECT_EQ(below_first, first->candidates.size());
  EXPECT_EQ(first->threshold_mode.find("; "), std::string::npos) << first->threshold_mode;

  const AutoThreshold second = ConnectivityThreshold(database, pool.transitions, pool.minimum_cost,
                                                     first->threshold_used, params.window_frames(), params.connectivity,
                                                     pool.cap);
  TransitionFinderResult refined = first.value();
  ASSERT_TRUE(ConnectivityStage(database, params, &refined).ok());
  EXPECT_FALSE(refined.below_cap.has_value());
  EXPECT_EQ(refined.threshold_mode, first->threshold_mode + "; " + second.description);
  EXPECT_EQ(refined.threshold_used,
            std::clamp(second.threshold, first->threshold_used, std::max(first->threshold_used, pool.cap)));
  auto whole = TransitionsStage(database, contacts.value(), params);
  ASSERT_TRUE(whole.ok());
  EXPECT_EQ(whole->threshold_used, refined.threshold_used);
  EXPECT_EQ(whole->threshold_mode, refined.threshold_mode);
  EXPECT_EQ(whole->minima_below_threshold, refined.minima_below_threshold);
  EXPECT_EQ(whole->dropped_by_contacts, refined.dropped_by_contacts);
  ASSERT_EQ(whole->candidates.size(), refined.candidates.size());
  for (size_t i = 0; i < refined.candidates.size(); ++i) EXPECT_EQ(whole->candidates[i].cost, refined.candidates[i].cost);
  // The finder gave the reference cost and alignment only to the first stage's
  // transitions; a second stage computes them for those it adds: they are the ones a
  // search at its threshold, fixed, computes for all. The threshold: in the middle of
  // the widest gap between the pool's minimum costs above the first stage's (so no
  // cost is near it), here above the connectivity stage's, which adds none.
  std::vector<float> levels;
  for (float c : pool.minimum_cost)
    if (c > first->threshold_used) levels.push_back(c);
  std::sort(levels.begin(), levels.end());
  ASSERT_GT(levels.size(), 10u);
  double raised_to = 0, widest = 0;
  for (size_t i = levels.size() / 4; i + 1 < levels.size(); ++i)
    if (levels[i + 1] - levels[i] > widest) {
      widest = levels[i + 1] - levels[i];
      raised_to = 0.5 * (static_cast<double>(levels[i]) + levels[i + 1]);
    }
  TransitionFinderResult raised = first.value();
  ASSERT_TRUE(ApplySecondThreshold(&raised, AutoThreshold{raised_to, "raised"}).ok());
  EXPECT_EQ(raised.threshold_used, raised_to);
  EXPECT_GT(raised.candidates.size(), first->candidates.size() + 10);  // it added some
  TransitionFinderParams fixed_tp = tp;
  fixed_tp.threshold = raised_to;
  fixed_tp.keep_below_cap = false;
  auto eager = FindTransitions(*database, fixed_tp);
  ASSERT_TRUE(eager.ok()) << eager.error().message;
  ASSERT_EQ(eager->candidates.size(), raised.candidates.size());
  for (size_t i = 0; i < raised.candidates.size(); ++i) {
    const Transition &x = eager->candidates[i], &y = raised.candidates[i];
    ASSERT_EQ(std::tie(x.from_clip, x.from_frame, x.to_clip, x.to_frame, x.window),
              std::tie(y.from_clip, y.from_frame, y.to_clip, y.to_frame, y.window))
        << i;
    EXPECT_EQ(x.cost, y.cost) << i;
    EXPECT_GT(y.cost, 0.0f) << i;
    EXPECT_EQ(std::tie(x.align.theta, x.align.tx, x.align.tz), std::tie(y.align.theta, y.align.tx, y.align.tz)) << i;
  }

  // A second threshold below the first stage's is clamped to it: the first stage's choice.
  TransitionFinderResult lower = first.value();
  ASSERT_TRUE(ApplySecondThreshold(&lower, AutoThreshold{0.0, "lower"}).ok());
  EXPECT_EQ(lower.threshold_used, first->threshold_used);
  EXPECT_EQ(lower.candidates.size(), first->candidates.size());
  EXPECT_EQ(lower.threshold_mode, first->threshold_mode + "; lower");
  // A fixed threshold has no second stage.
  BuildParams fixed = params;
  fixed.threshold = 0.05;
  auto f = FindTransitions(*database, TransitionParamsFor(contacts.value(), fixed));
  ASSERT_TRUE(f.ok());
  EXPECT_FALSE(f->below_cap.has_value());
}

// The connectivity stage's trial graphs take only the share of the frames in the
// largest SCC (MotionGraph::SccShareOf): at every level the bisection may try, that is
// the share of the full graph Build gives, so it chooses the threshold full graphs
// would (0 where Build fails, as for the trial graphs before).
TEST(BuildStagesTest, TrialGraphSharesEqualFullGraphs) {
  const BuildParams params;
  auto db = DatabaseFromClips(ClipSet{core::GenerateLocomotionSet(), {}}, params);
  ASSERT_TRUE(db.ok()) << db.error().message;
  const std::shared_ptr<const MotionDatabase> database = db.value();
  auto contacts = ContactsStage(*database, params);
  ASSERT_TRUE(contacts.ok());
  auto first = FindTransitions(*database, TransitionParamsFor(contacts.value(), params));
  ASSERT_TRUE(first.ok()) << first.error().message;
  ASSERT_TRUE(first->below_cap.has_value());
  const BelowCapTransitions& pool = *first->below_cap;
  std::vector<float> levels = pool.minimum_cost;
  std::sort(levels.begin(), levels.end());
  levels.erase(std::unique(levels.begin(), levels.end()), levels.end());
  ASSERT_GE(levels.size(), 20u);
  GraphAssemblyOptions go;
  go.window_frames = params.window_frames();
  int failed = 0, partial = 0;
  const size_t step = std::max<size_t>(1, levels.size() / 12);  // ~13 levels, from the lowest up to the cap
  for (size_t l = 0; l <= levels.size(); l = l < levels.size() ? std::min(l + step, levels.size()) : l + 1) {
    const double t = l < levels.size() ? levels[l] : pool.cap;  // everything below levels[l]
    std::vector<Transition> subset;
    for (size_t i = 0; i < pool.transitions.size(); ++i)
      if (pool.minimum_cost[i] < t) subset.push_back(pool.transitions[i]);
    auto full = MotionGraph::Build(database, subset, go);
    const double share = MotionGraph::SccShareOf(*database, subset, go);
    if (!full.ok()) {
      ++failed;
      EXPECT_EQ(share, 0.0) << "level " << l;
      continue;
    }
    partial += full.value()->stats().scc_share < 1;
    EXPECT_EQ(share, full.value()->stats().scc_share) << "level " << l << " of " << levels.size();
  }
  EXPECT_GT(failed, 0);   // the lowest levels have no cycle
  EXPECT_GT(partial, 5);  // and many levels prune
  // A database Build refuses (not finalized) gives 0 too.
  MotionDatabase unfinished = *database;
  unfinished.floor.clear();
  EXPECT_EQ(MotionGraph::SccShareOf(unfinished, pool.transitions, go), 0.0);
}

// CanonicalizeClips converts the clips of a layout group in parallel: every clip gets
// exactly what ToCanonical gives it alone (frame data bit for bit, name, skeleton).
TEST(BuildStagesTest, CanonicalClipsAreEachClipsOwn) {
  std::vector<core::Motion> clips = core::GenerateLocomotionSet();
  const std::vector<core::Motion> originals = clips;
  ASSERT_GT(clips.size(), 2u);
  auto canonical = CanonicalizeClips(&clips, core::UpAxis::kAuto);
  ASSERT_TRUE(canonical.ok()) << canonical.error().message;
  std::vector<const core::Motion*> group;
  for (const core::Motion& m : originals) group.push_back(&m);
  auto analysis = core::AnalyzeBody(group, core::UpAxis::kAuto);
  ASSERT_TRUE(analysis.ok()) << analysis.error().message;
  ASSERT_EQ(clips.size(), originals.size());
  for (size_t c = 0; c < clips.size(); ++c) {
    auto alone = core::ToCanonical(originals[c], analysis.value());
    ASSERT_TRUE(alone.ok()) << alone.error().message;
    const core::Motion& a = clips[c];
    const core::Motion& b = alone->motion;
    EXPECT_EQ(a.name(), b.name());
    ASSERT_EQ(a.num_frames(), b.num_frames());
    ASSERT_EQ(a.num_joints(), b.num_joints());
    ASSERT_EQ(a.num_slots(), b.num_slots());
    EXPECT_EQ(std::memcmp(a.rotations_data(), b.rotations_data(),
                          sizeof(Eigen::Quaterniond) * a.num_frames() * a.num_joints()), 0) << c;
    EXPECT_EQ(std::memcmp(a.translations_data(), b.translations_data(),
                          sizeof(Eigen::Vector3d) * a.num_frames() * a.num_slots()), 0) << c;
    EXPECT_EQ(a.skeleton().CharacteristicLength(), b.skeleton().CharacteristicLength());
  }
}

// Blend length from cost (blend_window.h), on real walks with a fixed threshold of
// 0.1 bl: at max_blend_scale 2 the finder keeps the transitions it keeps at 1 (Kovar's
// fixed blend), each with the same match (clips, cost, alignment, frame
// correspondence); a transition costlier than kAutoThresholdMax gets the window
// BlendFrames gives, grown around the matched one, and renders that many blended
// frames with Kovar's weights over the whole window.
TEST(BuildStagesTest, CostlierTransitionsAreBlendedLongerAroundTheSameMatch) {
  std::vector<std::filesystem::path> files;
  for (const char* n : {"02_01", "02_02", "06_04", "07_01", "07_02", "08_01", "08_02", "09_01"})
    if (auto f = test::DataDir() / "cmu" / (std::string(n) + ".bvh"); std::filesystem::exists(f)) files.push_back(f);
  if (files.size() < 4) MOGRAPH_DATA_MISSING() << "cmu walks not found under " << test::DataDir();
  BuildParams fixed_blend;
  fixed_blend.threshold = 0.1;
  fixed_blend.max_blend_scale = 1;
  fixed_blend.contacts = false;  // the contact rule reads the window's ends, which the longer blend moves
  BuildParams by_cost = fixed_blend;
  by_cost.max_blend_scale = 2;
  auto db = DatabaseFromFiles(files, fixed_blend);
  ASSERT_TRUE(db.ok()) << db.error().message;
  const std::shared_ptr<const MotionDatabase> database = db.value();
  auto contacts = ContactsStage(*database, fixed_blend);
  ASSERT_TRUE(contacts.ok());
  auto fixed = TransitionsStage(database, contacts.value(), fixed_blend);
  auto scaled = TransitionsStage(database, contacts.value(), by_cost);
  ASSERT_TRUE(fixed.ok() && scaled.ok());
  const int k = fixed_blend.window_frames();
  using Key = std::tuple<int, int, float, double>;  // clips, cost, alignment angle: the match
  std::map<Key, Transition> by_match;
  for (const Transition& t : fixed->candidates) {
    EXPECT_EQ(t.window, k);
    by_match[{t.from_clip, t.to_clip, t.cost, t.align.theta}] = t;
  }
  int longer = 0;
  for (const Transition& t : scaled->candidates) {
    auto it = by_match.find({t.from_clip, t.to_clip, t.cost, t.align.theta});
    ASSERT_NE(it, by_match.end()) << "a match the fixed blend does not have";
    const Transition& m = it->second;
    EXPECT_EQ(t.align.tx, m.align.tx);
    EXPECT_EQ(t.align.tz, m.align.tz);
    const int before = m.from_frame - t.from_frame, after = t.to_frame - m.to_frame;
    EXPECT_GE(before, 0);
    EXPECT_GE(after, 0);
    EXPECT_EQ(before + after, t.window - k);  // the same correspondence, grown at both ends
    // The window from the cost (the finder uses its float minimum, within 1e-3 of this).
    EXPECT_GE(t.window, BlendFrames(t.cost * (1 - 1e-3), k, kAutoThresholdMax, 2));
    EXPECT_LE(t.window, BlendFrames(t.cost * (1 + 1e-3), k, kAutoThresholdMax, 2));
    EXPECT_LE(t.window, 2 * k);
    longer += t.window > k;
    by_match.erase(it);
  }
  EXPECT_GT(longer, 50);
  // What the longer blends lose: matches too near a clip's end for their window, all of
  // them costlier than the base cost.
  EXPECT_LT(by_match.size(), fixed->candidates.size() / 5);
  // ... and counted: each such match gave the fixed blend one transition each way.
  EXPECT_EQ(fixed->dropped_no_blend_room, 0);
  EXPECT_GT(scaled->dropped_no_blend_room, 0);
  EXPECT_GE(by_match.size(), static_cast<size_t>(scaled->dropped_no_blend_room));
  EXPECT_LE(by_match.size(), 2 * static_cast<size_t>(scaled->dropped_no_blend_room));
  EXPECT_GT(scaled->candidates.size(), 500u);
  for (const auto& [key, t] : by_match) EXPECT_GT(t.cost, kAutoThresholdMax * (1 - 1e-3));

  // Rendered: a longer transition edge plays its window with Kovar's weights over it.
  auto graph = GraphStage(database, scaled->candidates, by_cost);
  ASSERT_TRUE(graph.ok()) << graph.error().message;
  const MotionGraph& g = *graph.value();
  int edge = -1;
  for (int e = 0; e < g.num_edges() && edge < 0; ++e)
    if (g.edge(e).kind == EdgeKind::kTransition && g.transitions()[g.edge(e).transition].window >= k + 4) edge = e;
  ASSERT_GE(edge, 0);
  const Transition& t = g.transitions()[g.edge(edge).transition];
  EXPECT_EQ(g.edge(edge).num_frames, t.window);
  Walk walk;
  walk.start_node = g.edge(edge).source;
  walk.edges = {edge};
  RenderOptions ro;
  ro.foot_cleanup = false;
  auto rendered = RenderWalkDetailed(g, walk, ro);
  ASSERT_TRUE(rendered.ok()) << rendered.error().message;
  ASSERT_EQ(rendered->origins.size(), static_cast<size_t>(t.window));
  for (int p = 0; p < t.window; ++p) {
    const FrameOrigin& o = rendered->origins[p];
    EXPECT_EQ(o.frame_a, t.from_frame + p);
    EXPECT_EQ(o.frame_b, t.to_frame - t.window + 1 + p);
    EXPECT_DOUBLE_EQ(o.weight_b, 1 - KovarAlpha(p, t.window));
  }
}

TEST(BuildStagesTest, ReportedStagesFollowTheStageList) {
  std::vector<std::string> seen;
  auto built = BuildGraph(core::GenerateLocomotionSet(), {}, BuildParams{}, [&](std::string_view s, double) {
    if (seen.empty() || seen.back() != s) seen.emplace_back(s);
  });
  ASSERT_TRUE(built.ok()) << built.error().message;
  std::vector<std::string> expected, timed;
  for (const BuildStageInfo& s : kBuildStages)
    if (s.stage != BuildStage::kLoad && s.stage != BuildStage::kSave) expected.emplace_back(s.name);
  for (const StageTime& t : built->report.stages) timed.push_back(t.stage);
  EXPECT_EQ(seen, expected);
  EXPECT_EQ(timed, expected);
  double weights = 0;
  for (const BuildStageInfo& s : kBuildStages) weights += s.weight;
  EXPECT_NEAR(weights, 1.0, 1e-12);
  EXPECT_STREQ(BuildStageName(BuildStage::kClean), "hygiene");
}

TEST(BuildStagesTest, CleanSplitsAClipAtZeroFramesAndNamesThePieces) {
  core::Motion m = core::GenerateLocomotionSet()[0];
  m.set_name("walk");
  const int mid = m.num_frames() / 2;
  for (int f = mid; f < mid + 3; ++f) {
    for (int j = 0; j < m.num_joints(); ++j) m.rotation(f, j).setIdentity();
    for (int s = 0; s < m.num_slots(); ++s) m.translation(f, s).setZero();
  }
  BuildReport rep;
  auto pieces = CleanStage(ClipSet{{m}, {}}, BuildParams{}, &rep);
  ASSERT_TRUE(pieces.ok()) << pieces.error().message;
  ASSERT_EQ(pieces->clips.size(), 2u);
  EXPECT_EQ(pieces->sources[0].name, "walk");
  EXPECT_EQ(pieces->sources[1].name, "walk#2");
  EXPECT_GT(pieces->sources[1].source_first_frame, mid);
  EXPECT_EQ(rep.clips_in, 1);
  EXPECT_EQ(rep.hygiene_clips_flagged, 1);
  EXPECT_GE(rep.hygiene_frames_dropped, 3);
  // Off: the clip is used as read.
  BuildParams raw;
  raw.trim_hygiene = false;
  auto whole = CleanStage(ClipSet{{m}, {}}, raw);
  ASSERT_TRUE(whole.ok());
  ASSERT_EQ(whole->clips.size(), 1u);
  EXPECT_EQ(whole->clips[0].num_frames(), m.num_frames());
  // No clips, or a source count that does not match.
  EXPECT_EQ(CleanStage({}, BuildParams{}).error().code, ErrorCode::kInvalidArgument);
  auto mismatch = CleanStage(ClipSet{{m, m}, {ClipSource{}}}, BuildParams{});
  ASSERT_FALSE(mismatch.ok());
  EXPECT_NE(mismatch.error().message.find("expected one source per clip (2), got 1"), std::string::npos);
}

TEST(BuildStagesTest, ResampleReachesTheWorkingRateAndRejectsShortPieces) {
  core::LocomotionOptions opt;
  opt.fps = 60;
  core::Motion fast = core::GenerateLocomotionSet(opt)[0];
  core::Motion tiny = fast.Slice(0, 30);  // 0.5 s: 15 frames at 30 fps, fewer than 2 k + 1 = 21
  ClipSet in{{fast, tiny}, std::vector<ClipSource>(2)};
  in.sources[0].name = "fast";
  in.sources[1].name = "tiny";
  BuildReport rep;
  auto out = ResampleStage(std::move(in), BuildParams{}, &rep);
  ASSERT_TRUE(out.ok()) << out.error().message;
  ASSERT_EQ(out->clips.size(), 1u);
  EXPECT_NEAR(out->clips[0].fps(), 30.0, 1e-9);
  EXPECT_NEAR(out->clips[0].num_frames(), fast.num_frames() / 2, 1);
  EXPECT_EQ(out->clips[0].name(), "fast");
  ASSERT_EQ(rep.rejected_clips.size(), 1u);
  EXPECT_EQ(rep.rejected_clips[0].rfind("tiny: ", 0), 0u) << rep.rejected_clips[0];
}

TEST(BuildStagesTest, DatabaseKeepsTheSkeletonWithTheMostFrames) {
  std::vector<core::Motion> walks = core::GenerateLocomotionSet();
  // Another structure: the same clip with its root joint renamed.
  std::vector<core::Joint> joints = walks[0].skeleton().joints();
  joints[0].name = "other_root";
  auto sk = core::Skeleton::Create(std::move(joints));
  ASSERT_TRUE(sk.ok());
  core::Motion other(std::make_shared<const core::Skeleton>(std::move(sk).value()), walks[0].frame_time(),
                     walks[0].num_frames());
  for (int f = 0; f < other.num_frames(); ++f) {
    for (int j = 0; j < other.num_joints(); ++j) other.rotation(f, j) = walks[0].rotation(f, j);
    for (int s = 0; s < other.num_slots(); ++s) other.translation(f, s) = walks[0].translation(f, s);
  }
  other.set_name("renamed");
  std::vector<core::Motion> clips = {other, walks[0], walks[1]};
  BuildReport rep;
  auto db = DatabaseStage(ClipSet{std::move(clips), {}}, BuildParams{}, &rep);
  ASSERT_TRUE(db.ok()) << db.error().message;
  EXPECT_EQ(db.value()->num_clips(), 2);
  EXPECT_EQ(db.value()->sources[0].name, walks[0].name());
  ASSERT_EQ(rep.rejected_clips.size(), 1u);
  EXPECT_NE(rep.rejected_clips[0].find("renamed: a different skeleton"), std::string::npos) << rep.rejected_clips[0];
  EXPECT_EQ(rep.pieces, 2);
  EXPECT_EQ(rep.frames_in, db.value()->num_frames());
  auto none = DatabaseStage({}, BuildParams{});
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.error().message.find("no usable clip"), std::string::npos);
}

TEST(BuildStagesTest, ContactsOffGivesNoMaskAndCancelledStagesSaySo) {
  auto db = DatabaseFromClips(ClipSet{core::GenerateLocomotionSet(), {}}, BuildParams{});
  ASSERT_TRUE(db.ok()) << db.error().message;
  BuildParams off;
  off.contacts = false;
  auto none = ContactsStage(*db.value(), off);
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty());
  std::atomic<bool> cancel{true};
  StageContext ctx;
  ctx.cancel = &cancel;
  auto cancelled = ContactsStage(*db.value(), BuildParams{}, nullptr, ctx);
  ASSERT_FALSE(cancelled.ok());
  EXPECT_EQ(cancelled.error().code, ErrorCode::kCancelled);
  auto clean = CleanStage(ClipSet{core::GenerateLocomotionSet(), {}}, BuildParams{}, nullptr, ctx);
  ASSERT_FALSE(clean.ok());
  EXPECT_EQ(clean.error().code, ErrorCode::kCancelled);
}

TEST(BuildStagesTest, LoadFindsTheClipsABuildReads) {
  const auto files = test::BvhFiles("cmu_max");
  if (files.empty()) MOGRAPH_DATA_MISSING() << "cmu_max/ not found under " << test::DataDir();
  auto loaded = LoadStage({test::DataDir() / "cmu_max"});
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  EXPECT_EQ(loaded->clips.size(), files.size());
  ASSERT_EQ(loaded->sources.size(), files.size());
  for (const ClipSource& s : loaded->sources) EXPECT_NE(s.source_checksum, 0u);
  auto db = DatabaseFromFiles({test::DataDir() / "cmu_max"}, BuildParams{});
  ASSERT_TRUE(db.ok()) << db.error().message;
  auto built = BuildGraphFromFiles({test::DataDir() / "cmu_max"}, BuildParams{});
  ASSERT_TRUE(built.ok()) << built.error().message;
  EXPECT_EQ(db.value()->num_frames(), built->graph->database().num_frames());
  EXPECT_EQ(db.value()->num_clips(), built->graph->database().num_clips());
}

}  // namespace
}  // namespace mg::graph
