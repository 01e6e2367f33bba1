// The build pipeline: parameter validation, clip loading, end-to-end builds on real
// CMU walks and on the generated locomotion set, skeleton handling, cancellation.
#include "graph/graph_builder.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>
#include <set>

#include "core/bvh_reader.h"
#include "core/file_io.h"
#include "core/locomotion_generator.h"
#include "graph/graph_file.h"
#include "test_data.h"

namespace mg::graph {
namespace {

void ExpectInvalid(const BuildParams& p, const std::string& message) {
  const Status s = ValidateBuildParams(p);
  ASSERT_FALSE(s.ok()) << message;
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(s.error().message, message);
}

TEST(BuildParamsTest, DefaultsAreValid) {
  const BuildParams p;
  EXPECT_TRUE(ValidateBuildParams(p).ok());
  EXPECT_EQ(p.window_frames(), 10);
  EXPECT_EQ(p.min_clip_frames_used(), 21);
  EXPECT_FALSE(p.threshold.has_value());
  EXPECT_TRUE(p.contacts);
}

TEST(BuildParamsTest, EachRuleHasItsMessage) {
  BuildParams p;
  p.fps = 0;
  ExpectInvalid(p, "params.fps: expected 1..240, got 0");
  p = {};
  p.fps = 1000;
  ExpectInvalid(p, "params.fps: expected 1..240, got 1000");
  p = {};
  p.window_s = -1;
  ExpectInvalid(p, "params.window_s: expected a duration in (0, 5] seconds, got -1");
  p = {};
  p.fps = 10;
  p.window_s = 0.01;
  ExpectInvalid(p, "params.window_s: expected at least one frame at 10 fps (>= 0.05 s), got 0.01");
  p = {};
  p.threshold = 0;
  ExpectInvalid(p, "params.threshold: expected a relative distance in (0, 10] or auto, got 0");
  p = {};
  p.knn = 0;
  ExpectInvalid(p, "params.knn: expected 1..1024, got 0");
  p = {};
  p.dense_limit_frames = 1;
  ExpectInvalid(p, "params.dense_limit_frames: expected 2..10000000, got 1");
  p = {};
  p.min_clip_frames = -3;
  ExpectInvalid(p, "params.min_clip_frames: expected 0 (auto) or up to 1000000, got -3");
  p = {};
  p.image_size = 2;
  ExpectInvalid(p, "params.image_size: expected 16..16384, got 2");
}

TEST(BuildParamsTest, ModeNames) {
  for (BuildMode m : {BuildMode::kAuto, BuildMode::kDense, BuildMode::kCandidates})
    EXPECT_EQ(ParseBuildMode(BuildModeName(m)), m);
  EXPECT_FALSE(ParseBuildMode("fast").has_value());
}

std::vector<std::filesystem::path> CmuWalks() {
  std::vector<std::filesystem::path> out;
  for (const char* n : {"07_01", "07_02", "07_03", "07_04", "07_05", "07_06", "08_01", "08_02", "08_03", "08_04"}) {
    const auto p = test::DataDir() / "cmu" / (std::string(n) + ".bvh");
    if (std::filesystem::exists(p)) out.push_back(p);
  }
  return out;
}

// Real walks, built once for the suite.
class CmuWalkBuild : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    files_ = new std::vector<std::filesystem::path>(CmuWalks());
    if (files_->size() < 10) return;
    // The documented fixed default threshold; auto mode is covered on the generated set.
    BuildParams p;
    p.threshold = kDefaultRelativeThreshold;
    auto out = BuildGraphFromFiles(*files_, p,
                                   [](std::string_view stage, double f) { stages_->push_back({std::string(stage), f}); });
    result_ = new Result<BuildOutput>(std::move(out));
  }
  static void TearDownTestSuite() {
    delete result_;
    delete files_;
    result_ = nullptr;
    files_ = nullptr;
  }
  void SetUp() override {
    if (!result_) MOGRAPH_DATA_MISSING() << "cmu walks not found under " << test::DataDir();
    ASSERT_TRUE(result_->ok()) << result_->error().message;
  }
  static const BuildOutput& out() { return result_->value(); }
  static std::vector<std::filesystem::path>* files_;
  static Result<BuildOutput>* result_;
  static std::vector<std::pair<std::string, double>>* stages_;
};
std::vector<std::filesystem::path>* CmuWalkBuild::files_ = nullptr;
Result<BuildOutput>* CmuWalkBuild::result_ = nullptr;
std::vector<std::pair<std::string, double>>* CmuWalkBuild::stages_ = new std::vector<std::pair<std::string, double>>();

TEST_F(CmuWalkBuild, GraphConnectsDifferentClipsAndKeepsMostFrames) {
  const MotionGraph& g = *out().graph;
  const BuildReport& r = out().report;
  int between_clips = 0;
  for (const Transition& t : g.transitions()) {
    between_clips += t.from_clip != t.to_clip;
    EXPECT_LE(t.cost, r.threshold + 1e-6);
  }
  EXPECT_GT(between_clips, 10);
  EXPECT_GT(r.scc_share, 0.5);
  EXPECT_GE(r.clips_kept, 8);
  // The report agrees with the graph.
  EXPECT_EQ(r.nodes, g.num_nodes());
  EXPECT_EQ(r.edges, g.num_edges());
  EXPECT_EQ(r.transitions, static_cast<int>(g.transitions().size()));
  EXPECT_EQ(r.frames_in, g.database().num_frames());
  EXPECT_EQ(r.pieces, g.database().num_clips());
  EXPECT_EQ(r.frames_kept + r.frames_discarded, r.frames_in);
  EXPECT_GE(r.candidate_transitions, r.transitions);
  EXPECT_EQ(r.clips_in, 10);
  EXPECT_EQ(r.window_frames, 10);
  EXPECT_GT(r.threshold, 0);
  EXPECT_NEAR(r.threshold_units, r.threshold * r.body_length, 1e-6 * r.body_length);
  EXPECT_FALSE(r.threshold_mode.empty());
  EXPECT_GT(r.total_seconds, 0);
  // Subject 08 is another actor with the same joints: retargeted, not rejected.
  EXPECT_TRUE(r.rejected_clips.empty());
  // One "layout: ..." note (the facts read from the frames), one on the retargeting.
  ASSERT_EQ(r.notes.size(), 2u);
  EXPECT_EQ(r.notes[0].rfind("layout: ", 0), 0u) << r.notes[0];
  EXPECT_NE(r.notes[1].find("retargeted 4 clips"), std::string::npos) << r.notes[1];
  std::set<std::string> subjects_linked;
  for (const Transition& t : g.transitions())
    if (g.database().sources[t.from_clip].name.substr(0, 2) != g.database().sources[t.to_clip].name.substr(0, 2))
      subjects_linked.insert(g.database().sources[t.from_clip].name.substr(0, 2));
  EXPECT_EQ(subjects_linked.size(), 2u);  // transitions 07 -> 08 and 08 -> 07
}

TEST_F(CmuWalkBuild, DatabaseIsCleanedAndResampled) {
  const MotionDatabase& db = out().graph->database();
  const BuildReport& r = out().report;
  EXPECT_NEAR(db.frame_time, 1.0 / 30, 1e-12);
  long long source_frames = 0;
  for (const auto& f : *files_) source_frames += core::ReadBvhFile(f).value().num_frames();
  EXPECT_EQ(r.source_frames_in, source_frames);
  // 120 fps -> 30 fps: about a quarter of the frames, minus the T-pose frames.
  EXPECT_NEAR(r.frames_in, source_frames / 4.0, 0.03 * source_frames / 4.0);
  // Every CMU file starts with the synthetic T-pose (README): flagged and dropped.
  EXPECT_GE(r.hygiene_clips_flagged, 10);
  EXPECT_GE(r.hygiene_frames_dropped, 10);
  for (int c = 0; c < db.num_clips(); ++c) {
    EXPECT_EQ(db.clips[c].skeleton_ptr(), db.skeleton);
    EXPECT_EQ(db.clips[c].name(), db.sources[c].name);
    EXPECT_GE(db.sources[c].source_first_frame, 1) << db.sources[c].name;  // frame 0 (T-pose) cut
    EXPECT_NEAR(db.sources[c].source_fps, 120, 0.01) << db.sources[c].name;
  }
  // Source checksums are FNV-1a 64 of the file bytes.
  const auto bytes = core::ReadFileToString(files_->front());
  ASSERT_TRUE(bytes.ok());
  EXPECT_EQ(db.sources[0].source_checksum, Fnv1a64(bytes.value()));
  EXPECT_EQ(db.sources[0].name, "07_01");
}

TEST_F(CmuWalkBuild, ProgressCoversEveryStageInOrder) {
  std::vector<std::string> order;
  for (const auto& [stage, f] : *stages_) {
    EXPECT_GE(f, 0);
    EXPECT_LE(f, 1);
    if (order.empty() || order.back() != stage) order.push_back(stage);
  }
  const std::vector<std::string> expected = {"load", "hygiene", "resample", "database", "contacts", "transitions", "graph"};
  EXPECT_EQ(order, expected);
  std::vector<std::string> timed;
  for (const auto& s : out().report.stages) timed.push_back(s.stage);
  EXPECT_EQ(timed, expected);
}

TEST_F(CmuWalkBuild, ImageCoversTheDatabase) {
  const DistanceImage& im = out().image;
  ASSERT_GT(im.width, 0);
  EXPECT_EQ(im.values.size(), static_cast<size_t>(im.width) * im.height);
  EXPECT_LE(im.width, BuildParams{}.image_size);
}

// A build without the distance picture (BuildOutputOptions, `mograph build` without
// --image) skips the image's pass but is otherwise the same build: the same graph
// file bytes once the wall times agree, in dense and in candidate mode.
TEST(GraphBuilderTest, BuildWithoutImageGivesTheSameGraph) {
  for (const BuildMode mode : {BuildMode::kDense, BuildMode::kCandidates}) {
    SCOPED_TRACE(BuildModeName(mode));
    BuildParams p;
    p.mode = mode;
    auto with = BuildGraph(core::GenerateLocomotionSet(), {}, p);
    BuildOutputOptions no_image;
    no_image.distance_image = false;
    auto without = BuildGraph(core::GenerateLocomotionSet(), {}, p, nullptr, nullptr, no_image);
    ASSERT_TRUE(with.ok()) << with.error().message;
    ASSERT_TRUE(without.ok()) << without.error().message;
    EXPECT_GT(with->image.width, 0);
    EXPECT_EQ(without->image.width, 0);
    EXPECT_TRUE(without->image.values.empty());
    without->report.stages = with->report.stages;
    without->report.total_seconds = with->report.total_seconds;
    EXPECT_GT(with->graph->transitions().size(), 0u);
    EXPECT_EQ(SerializeGraph(*with->graph, p, with->report), SerializeGraph(*without->graph, p, without->report));
  }
}

TEST_F(CmuWalkBuild, SavedGraphLoadsIdentically) {
  const auto path = test::TempDir() / "walks.graph";
  ASSERT_TRUE(SaveGraph(*out().graph, BuildParams{}, out().report, path).ok());
  auto loaded = LoadGraph(path);
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  const MotionGraph &a = *out().graph, &b = *loaded->graph;
  ASSERT_EQ(b.num_nodes(), a.num_nodes());
  ASSERT_EQ(b.num_edges(), a.num_edges());
  for (int e = 0; e < a.num_edges(); ++e) {
    EXPECT_EQ(b.edge(e).target, a.edge(e).target);
    EXPECT_EQ(b.edge(e).length, a.edge(e).length);
  }
  EXPECT_EQ(loaded->report.transitions, out().report.transitions);
  EXPECT_EQ(loaded->report.stages.size(), out().report.stages.size());
}

TEST(GraphBuilderTest, GeneratedLocomotionSetBuilds) {
  std::vector<core::Motion> clips = core::GenerateLocomotionSet();
  ASSERT_GE(clips.size(), 3u);
  auto out = BuildGraph(clips, {}, BuildParams{});
  ASSERT_TRUE(out.ok()) << out.error().message;
  const MotionGraph& g = *out->graph;
  int between = 0;
  std::set<int> clips_used;
  for (const Transition& t : g.transitions()) {
    between += t.from_clip != t.to_clip;
    clips_used.insert(t.from_clip);
  }
  EXPECT_GT(between, 5);
  EXPECT_GE(clips_used.size(), 3u);
  EXPECT_GT(out->report.scc_share, 0.5);
  EXPECT_EQ(out->report.clips_in, static_cast<int>(clips.size()));
  EXPECT_EQ(g.database().sources[0].name, clips[0].name());
}

TEST(GraphBuilderTest, OtherSkeletonIsRejectedByName) {
  const auto walks = CmuWalks();
  if (walks.size() < 10) MOGRAPH_DATA_MISSING() << "cmu walks not found";
  std::vector<ClipSource> sources;
  auto clips = LoadClips({walks[0], walks[1], walks[2], walks[6]}, &sources);
  ASSERT_TRUE(clips.ok()) << clips.error().message;
  core::LocomotionOptions lo;
  lo.turn_rates_deg_s = {};
  lo.include_start_stop = false;
  core::Motion generated = core::GenerateLocomotionSet(lo).at(0);
  generated.set_name("generated_walk");
  clips->push_back(generated);
  sources.push_back({"generated_walk", "", 0, 0, 30});
  BuildParams p;
  p.threshold = 0.08;
  auto out = BuildGraph(std::move(clips).value(), sources, p);
  ASSERT_TRUE(out.ok()) << out.error().message;
  ASSERT_EQ(out->report.rejected_clips.size(), 1u);
  EXPECT_EQ(out->report.rejected_clips[0].rfind("generated_walk: a different skeleton than '07_01'", 0), 0u)
      << out->report.rejected_clips[0];
  EXPECT_EQ(out->graph->database().FindClip("generated_walk"), -1);
  EXPECT_EQ(out->report.pieces, 4);
  EXPECT_GE(out->graph->database().FindClip("08_01"), 0);  // another actor, same joints: merged

  // Without merging, the other actor is rejected too, with its own reason.
  std::vector<ClipSource> sources2;
  auto clips2 = LoadClips({walks[0], walks[1], walks[2], walks[6]}, &sources2);
  ASSERT_TRUE(clips2.ok());
  p.merge_subjects = false;
  auto strict = BuildGraph(std::move(clips2).value(), sources2, p);
  ASSERT_TRUE(strict.ok()) << strict.error().message;
  ASSERT_EQ(strict->report.rejected_clips.size(), 1u);
  EXPECT_EQ(strict->report.rejected_clips[0].rfind("08_01: same joints as '07_01' but other offsets", 0), 0u)
      << strict->report.rejected_clips[0];
  EXPECT_EQ(strict->report.pieces, 3);
}

TEST(GraphBuilderTest, SameTopologyWithOtherChannelLayoutIsMerged) {
  const auto walks = CmuWalks();
  if (walks.size() < 10) MOGRAPH_DATA_MISSING() << "cmu walks not found";
  std::vector<ClipSource> sources;
  auto loaded = LoadClips({walks[0], walks[1], walks[2]}, &sources);
  ASSERT_TRUE(loaded.ok());
  std::vector<core::Motion> clips = std::move(loaded).value();
  // Clip 2 on a layout where the joint after the root also has position channels
  // (same values as its offset), and another rotation channel order.
  const core::Skeleton& sk = clips[2].skeleton();
  std::vector<core::Joint> joints = sk.joints();
  joints[1].channels = {core::Channel::kXposition, core::Channel::kYposition, core::Channel::kZposition,
                        core::Channel::kXrotation, core::Channel::kYrotation, core::Channel::kZrotation};
  auto other = core::Skeleton::Create(joints);
  ASSERT_TRUE(other.ok());
  auto other_ptr = std::make_shared<const core::Skeleton>(std::move(other).value());
  core::Motion m(other_ptr, clips[2].frame_time(), clips[2].num_frames());
  m.set_name(clips[2].name());
  for (int f = 0; f < m.num_frames(); ++f) {
    for (int j = 0; j < m.num_joints(); ++j) m.rotation(f, j) = clips[2].rotation(f, j);
    for (int s = 0; s < m.num_slots(); ++s) m.translation(f, s) = clips[2].LocalTranslation(f, other_ptr->translated_joints()[s]);
  }
  clips[2] = std::move(m);
  BuildParams p;
  p.threshold = 0.08;
  auto out = BuildGraph(std::move(clips), sources, p);
  ASSERT_TRUE(out.ok()) << out.error().message;
  EXPECT_TRUE(out->report.rejected_clips.empty());
  const MotionDatabase& db = out->graph->database();
  EXPECT_EQ(db.num_clips(), 3);
  // Position channels that never change are bones (issue 10): joint 1 stays a bone
  // in the database skeleton, which all clips use.
  EXPECT_LT(db.skeleton->translation_slot(1), 0);
  for (const auto& c : db.clips) EXPECT_EQ(c.skeleton_ptr(), db.skeleton);
}

TEST(GraphBuilderTest, TinyThresholdGivesNoUsableComponent) {
  const auto walks = CmuWalks();
  if (walks.size() < 10) MOGRAPH_DATA_MISSING() << "cmu walks not found";
  BuildParams p;
  p.threshold = 0.001;
  auto out = BuildGraphFromFiles({walks[0], walks[1]}, p);
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.error().code, ErrorCode::kUnsatisfiable);
  EXPECT_NE(out.error().message.find("no usable strongly connected component"), std::string::npos)
      << out.error().message;
  EXPECT_NE(out.error().message.find("larger threshold"), std::string::npos) << out.error().message;
}

// The automatic threshold's second stage on the whole shared cmu/ set (87 clips of
// 8 actors: walks, runs, dance, climbing) with a connectivity target the set reaches
// below the cap (0.5; the default 0.8 is not reached on cmu/ without mirrored clips:
// the quality test covers that build): the density rule alone leaves most frames
// outside the largest SCC, so the threshold is raised to the smallest candidate level
// that puts half of the frames on it - and no smaller level would.
TEST(GraphBuilderTest, AutoThresholdPutsHalfOfTheFramesOnTheLargestCycle) {
  const auto dir = test::DataDir() / "cmu";
  if (!std::filesystem::is_directory(dir)) MOGRAPH_DATA_MISSING() << "no " << dir;
  std::vector<ClipSource> sources;
  auto clips = LoadClips({dir}, &sources);
  ASSERT_TRUE(clips.ok()) << clips.error().message;
  BuildParams half;
  half.connectivity = 0.5;
  auto out = BuildGraph(clips.value(), sources, half);
  ASSERT_TRUE(out.ok()) << out.error().message;
  const BuildReport& r = out->report;
  std::printf("[ info ] cmu/ auto: %s; SCC share %.3f, %d transitions\n", r.threshold_mode.c_str(), r.scc_share,
              r.transitions);
  EXPECT_EQ(r.threshold_mode.rfind("auto:", 0), 0u) << r.threshold_mode;
  ASSERT_NE(r.threshold_mode.find("raised to"), std::string::npos) << r.threshold_mode;
  ASSERT_NE(r.threshold_mode.find(">= 50 %"), std::string::npos) << r.threshold_mode;
  EXPECT_GE(r.scc_share, half.connectivity);
  EXPECT_GT(r.threshold, kAutoThresholdMin);
  EXPECT_LT(r.threshold, kAutoThresholdMax);
  for (const Transition& t : out->graph->transitions()) EXPECT_LE(t.cost, r.threshold * 1.001);
  // Minimal: a fixed threshold just below the chosen one connects less than half.
  BuildParams below;
  below.threshold = r.threshold / (1 + kThresholdMaxShift) * 0.999;
  auto smaller = BuildGraph(std::move(clips).value(), sources, below);
  ASSERT_TRUE(smaller.ok()) << smaller.error().message;
  EXPECT_LT(smaller->report.scc_share, half.connectivity);
  EXPECT_LT(smaller->report.transitions, r.transitions);
}

// cmu_daz/ (13 clips, another skeleton) cannot reach half of its frames on one
// cycle below the cap: the rule takes the smallest threshold that connects as
// much as the cap does.
TEST(GraphBuilderTest, AutoThresholdTakesTheCheapestMostConnectedGraphWhenHalfIsOutOfReach) {
  const auto dir = test::DataDir() / "cmu_daz";
  if (!std::filesystem::is_directory(dir)) MOGRAPH_DATA_MISSING() << "no " << dir;
  std::vector<ClipSource> sources;
  auto clips = LoadClips({dir}, &sources);
  ASSERT_TRUE(clips.ok()) << clips.error().message;
  // With Kovar's fixed blend (max_blend_scale 1) the cap is kAutoThresholdMax; with blend
  // length from cost (the default, 2) it is twice that, and the longer blends reach further.
  double previous_share = 0;
  for (double scale : {1.0, 2.0}) {
    SCOPED_TRACE("max_blend_scale " + std::to_string(scale));
    auto build = [&](std::optional<double> t) {
      BuildParams p;
      p.threshold = t;
      p.max_blend_scale = scale;
      auto out = BuildGraph(clips.value(), sources, p);
      EXPECT_TRUE(out.ok()) << out.error().message;
      return out.ok() ? out->report : BuildReport{};
    };
    const double cap_cost = AutoThresholdCap(BuildParams{}.window_frames(), scale);
    EXPECT_DOUBLE_EQ(cap_cost, kAutoThresholdMax * scale);
    const BuildReport a = build(std::nullopt);
    std::printf("[ info ] cmu_daz/ auto, max_blend_scale %g: %s; SCC share %.3f\n", scale, a.threshold_mode.c_str(),
                a.scc_share);
    ASSERT_NE(a.threshold_mode.find("the smallest that gives it"), std::string::npos) << a.threshold_mode;
    const BuildReport cap = build(cap_cost);
    EXPECT_LT(cap.scc_share, kAutoSccShare);
    EXPECT_NEAR(a.scc_share, cap.scc_share, 1e-12);
    EXPECT_LE(a.threshold, cap_cost);
    EXPECT_LE(a.transitions, cap.transitions);
    // The threshold is at most kThresholdMaxShift above the smallest that gives it.
    const BuildReport below = build(a.threshold / (1 + kThresholdMaxShift) * 0.999);
    EXPECT_LT(below.scc_share, a.scc_share);
    EXPECT_GT(a.scc_share, previous_share + 0.2);  // cmu_daz/: 38 % -> 77 % with the longer blends
    previous_share = a.scc_share;
  }
}

TEST(GraphBuilderTest, ConnectivityThresholdKeepsAConnectedFirstStage) {
  auto out = BuildGraph(core::GenerateLocomotionSet(), {}, BuildParams{});
  ASSERT_TRUE(out.ok()) << out.error().message;
  const MotionGraph& g = *out->graph;
  const auto db = g.database_ptr();
  // Nothing to connect with: raising would not help, so the first stage stays.
  AutoThreshold none = ConnectivityThreshold(db, {}, {}, 0.03, g.window_frames(), kAutoSccShare, kAutoThresholdMax);
  EXPECT_DOUBLE_EQ(none.threshold, 0.03);
  EXPECT_NE(none.description.find("no larger"), std::string::npos) << none.description;
  // The generated set's own transitions already connect it whole at their largest cost.
  std::vector<float> costs;
  float largest = 0;
  for (const Transition& t : g.transitions()) {
    costs.push_back(t.cost);
    largest = std::max(largest, t.cost);
  }
  ASSERT_GE(g.stats().scc_share, kAutoSccShare);
  AutoThreshold kept =
      ConnectivityThreshold(db, g.transitions(), costs, largest * 1.01, g.window_frames(), kAutoSccShare, kAutoThresholdMax);
  EXPECT_DOUBLE_EQ(kept.threshold, largest * 1.01);
  EXPECT_NE(kept.description.find("kept"), std::string::npos) << kept.description;
  // From a first stage that keeps nothing, the answer is the smallest level reaching the share.
  // It then moves up clear of the next costs (ThresholdClearOfCosts), taking in none more than
  // kThresholdMaxShift above the smallest level reaching the share: so without every
  // kept cost above the largest kept one / (1 + shift), the share is not reached.
  AutoThreshold raised =
      ConnectivityThreshold(db, g.transitions(), costs, 0, g.window_frames(), kAutoSccShare, kAutoThresholdMax);
  float kept_max = 0;
  for (float c : costs)
    if (c < raised.threshold) kept_max = std::max(kept_max, c);
  // Between two costs, as far above the lower one (in D) as ThresholdClearOfCosts puts it.
  float next = kAutoThresholdMax;
  for (float c : costs)
    if (c >= raised.threshold) next = std::min(next, c);
  const double lo2 = static_cast<double>(kept_max) * kept_max, hi2 = static_cast<double>(next) * next;
  EXPECT_NEAR(raised.threshold * raised.threshold - lo2, std::min(0.5 * (hi2 - lo2), static_cast<double>(kFloatTieD)),
              1e-12);
  const double cut = kept_max / (1 + kThresholdMaxShift) * (1 - 1e-6);
  std::vector<Transition> at, below;
  for (size_t i = 0; i < costs.size(); ++i) {
    if (costs[i] < raised.threshold) at.push_back(g.transitions()[i]);
    if (costs[i] < cut) below.push_back(g.transitions()[i]);
  }
  GraphAssemblyOptions go;
  go.window_frames = g.window_frames();
  auto g_at = MotionGraph::Build(db, at, go);
  ASSERT_TRUE(g_at.ok()) << g_at.error().message;
  EXPECT_GE(g_at.value()->stats().scc_share, kAutoSccShare);
  auto g_below = MotionGraph::Build(db, below, go);
  if (g_below.ok()) {
    EXPECT_LT(g_below.value()->stats().scc_share, kAutoSccShare);
  }
}

TEST(GraphBuilderTest, CancelStopsTheBuild) {
  std::vector<core::Motion> clips = core::GenerateLocomotionSet();
  std::atomic<bool> cancel{true};
  auto out = BuildGraph(clips, {}, BuildParams{}, nullptr, &cancel);
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.error().code, ErrorCode::kCancelled);
}

TEST(GraphBuilderTest, RejectsBadInput) {
  auto none = BuildGraph({}, {}, BuildParams{});
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.error().code, ErrorCode::kInvalidArgument);
  std::vector<core::Motion> clips = core::GenerateLocomotionSet();
  auto mismatch = BuildGraph(clips, {ClipSource{}}, BuildParams{});
  ASSERT_FALSE(mismatch.ok());
  EXPECT_NE(mismatch.error().message.find("expected one source per clip"), std::string::npos);
  BuildParams bad;
  bad.fps = 0;
  auto invalid = BuildGraph(clips, {}, bad);
  ASSERT_FALSE(invalid.ok());
  EXPECT_EQ(invalid.error().message, "params.fps: expected 1..240, got 0");
  // A single clip too short for two windows.
  auto short_clip = BuildGraph({clips[0].Slice(0, 15)}, {}, BuildParams{});
  ASSERT_FALSE(short_clip.ok());
  EXPECT_NE(short_clip.error().message.find("no usable clip"), std::string::npos) << short_clip.error().message;
}

TEST(LoadClipsTest, DirectoriesAreSortedAndMissingPathsFail) {
  const auto dir = test::TempDir() / "load_clips";
  std::filesystem::create_directories(dir);
  const auto walks = CmuWalks();
  if (walks.size() < 10) MOGRAPH_DATA_MISSING() << "cmu walks not found";
  std::filesystem::copy_file(walks[1], dir / "b.bvh", std::filesystem::copy_options::overwrite_existing);
  std::filesystem::copy_file(walks[0], dir / "a.BVH", std::filesystem::copy_options::overwrite_existing);
  std::ofstream(dir / "notes.txt") << "not a clip";
  std::vector<ClipSource> sources;
  auto clips = LoadClips({dir}, &sources);
  ASSERT_TRUE(clips.ok()) << clips.error().message;
  ASSERT_EQ(clips->size(), 2u);
  EXPECT_EQ(sources[0].name, "a");
  EXPECT_EQ(sources[1].name, "b");
  EXPECT_EQ((*clips)[0].name(), "a");
  EXPECT_NE(sources[0].source_checksum, sources[1].source_checksum);
  EXPECT_NEAR(sources[0].source_fps, 120, 0.01);

  // The same stem twice gets a distinct name.
  const auto dir2 = test::TempDir() / "load_clips_2";
  std::filesystem::create_directories(dir2);
  std::filesystem::copy_file(walks[1], dir2 / walks[1].filename(), std::filesystem::copy_options::overwrite_existing);
  auto twice = LoadClips({walks[1], dir2 / walks[1].filename()}, &sources);
  ASSERT_TRUE(twice.ok());
  EXPECT_NE(sources[0].name, sources[1].name);
  EXPECT_EQ(sources[0].source_checksum, sources[1].source_checksum);

  auto missing = LoadClips({dir / "nope.bvh"}, &sources);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
  EXPECT_NE(missing.error().message.find("nope.bvh"), std::string::npos);
  const auto empty_dir = test::TempDir() / "empty_dir";
  std::filesystem::create_directories(empty_dir);
  auto empty = LoadClips({empty_dir}, &sources);
  ASSERT_FALSE(empty.ok());
  EXPECT_NE(empty.error().message.find("no .bvh files"), std::string::npos);
  std::ofstream(dir / "broken.bvh") << "HIERARCHY\nROOT Hips\n{\n";
  auto broken = LoadClips({dir}, &sources);
  ASSERT_FALSE(broken.ok());
  EXPECT_NE(broken.error().message.find("broken.bvh"), std::string::npos) << broken.error().message;
}

}  // namespace
}  // namespace mg::graph
