// The build's mirror option (BuildParams::mirror, graph/mirrored_clips.h): every piece
// gets a left-right mirrored copy, named "<piece>_mirror", counted in the report with
// the transitions that touch them; a database that turns to one side only then follows
// corners to the other side; an asymmetric skeleton builds without mirrored copies and
// says why; the option round-trips through the graph file.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

#include "core/locomotion_generator.h"
#include "core/travel.h"
#include "graph/graph_builder.h"
#include "graph/graph_file.h"
#include "graph/synthesis.h"

namespace mg::graph {
namespace {

using Eigen::Vector2d;

// Straight walking and walking that turns to one side only (+30 deg/s), 6 s each.
std::vector<core::Motion> OneSidedClips() {
  return {core::GenerateWalk({"walk_straight", 0.0, false, 6.0}), core::GenerateWalk({"walk_left_30", 30.0, false, 6.0}),
          core::GenerateWalk({"walk_left_20", 20.0, false, 6.0})};
}

MotionGraphPtr Build(bool mirror, BuildReport* report = nullptr) {
  BuildParams params;
  params.mirror = mirror;
  auto out = BuildGraph(OneSidedClips(), {}, params);
  EXPECT_TRUE(out.ok()) << out.error().message;
  if (!out.ok()) return nullptr;
  if (report) *report = out->report;
  return out->graph;
}

// Heading change over a clip (radians, unwrapped), from its floor trajectory.
double Turn(const MotionDatabase& db, int clip) {
  const core::FloorTrajectory tr = core::ComputeFloorTrajectory(db.clips[clip], db.travel);
  return tr.heading.back() - tr.heading.front();  // unwrapped
}

// A corner: 4 bl, a turn of turn_deg (> 0 to +X), 4 bl.
std::vector<Vector2d> Corner(double bl, double turn_deg) {
  const double h = turn_deg * std::numbers::pi / 180;
  return {{0, 0}, {0, 4 * bl}, Vector2d(0, 4 * bl) + 4 * bl * Vector2d(std::sin(h), std::cos(h))};
}

TEST(MirrorBuildTest, AddsNamedMirroredPiecesAndCountsTheirTransitions) {
  BuildReport r;
  MotionGraphPtr g = Build(true, &r);
  ASSERT_TRUE(g);
  const MotionDatabase& db = g->database();
  ASSERT_EQ(r.mirrored_clips, 3);
  ASSERT_EQ(r.pieces, 6);
  ASSERT_EQ(db.num_clips(), 6);
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(db.sources[c + 3].name, db.sources[c].name + "_mirror");
    EXPECT_EQ(db.sources[c + 3].source_first_frame, db.sources[c].source_first_frame);
    // A left turn becomes a right turn of the same size.
    EXPECT_NEAR(Turn(db, c + 3), -Turn(db, c), 1e-6) << db.sources[c].name;
  }
  EXPECT_GT(r.mirror_transitions, 0);
  EXPECT_LE(r.mirror_transitions, r.transitions);
  int touching = 0;
  for (const Transition& t : g->transitions()) touching += t.from_clip >= 3 || t.to_clip >= 3;
  EXPECT_EQ(r.mirror_transitions, touching);
  bool noted = false;
  for (const std::string& n : r.notes) noted = noted || n.find("mirror: 3 mirrored pieces added") != std::string::npos;
  EXPECT_TRUE(noted);

  BuildReport plain;
  ASSERT_TRUE(Build(false, &plain));
  EXPECT_EQ(plain.mirrored_clips, 0);
  EXPECT_EQ(plain.mirror_transitions, 0);
  EXPECT_EQ(plain.pieces, 3);
}

// The data only turns one way: a corner the other way is followed only with the
// mirrored copies (measured: see the printed figures), while the side the data has
// stays as good.
TEST(MirrorBuildTest, CornersToTheSideTheDataLacksAreFollowedWithMirroredCopies) {
  MotionGraphPtr plain = Build(false), mirrored = Build(true);
  ASSERT_TRUE(plain && mirrored);
  const double bl = plain->database().skeleton->CharacteristicLength();
  double worst_plain = 0, worst_mirrored = 0;
  for (double turn : {90.0, -90.0}) {
    SynthesisRequest req;
    req.path = Corner(bl, turn);
    req.deadline_ms = 60000;
    auto a = Synthesize(*plain, req);
    auto b = Synthesize(*mirrored, req);
    ASSERT_TRUE(a.ok() && b.ok());
    std::printf("[ info ] corner %+.0f deg: mean deviation %.3f bl without mirror, %.3f bl with; progress %.3f / %.3f\n",
                turn, a->report.path_error_mean_bl, b->report.path_error_mean_bl, a->report.progress,
                b->report.progress);
    worst_plain = std::max(worst_plain, a->report.path_error_mean_bl);
    worst_mirrored = std::max(worst_mirrored, b->report.path_error_mean_bl);
    EXPECT_GE(b->report.progress, 0.95);
  }
  EXPECT_LT(worst_mirrored, 0.5 * worst_plain);
  EXPECT_LT(worst_mirrored, 0.1);
}

TEST(MirrorBuildTest, AsymmetricSkeletonBuildsWithoutMirroredCopiesAndSaysWhy) {
  std::vector<core::Motion> clips = OneSidedClips();
  // Lengthen one thigh by 30 % on every clip's (shared) skeleton.
  std::vector<core::Joint> joints = clips[0].skeleton().joints();
  const core::Skeleton& sk = clips[0].skeleton();
  int thigh = -1;
  for (int j = 1; j < sk.num_joints() && thigh < 0; ++j)
    if (sk.parent(j) >= 0 && sk.children(sk.parent(j)).size() >= 2 && !sk.children(j).empty() &&
        joints[sk.children(j)[0]].offset.norm() > 0.15 * sk.CharacteristicLength())
      thigh = sk.children(j)[0];
  ASSERT_GE(thigh, 0);
  joints[thigh].offset *= 1.3;
  auto bad = core::Skeleton::Create(joints);
  ASSERT_TRUE(bad.ok());
  auto bad_ptr = std::make_shared<const core::Skeleton>(std::move(bad).value());
  for (core::Motion& m : clips) {
    core::Motion copy(bad_ptr, m.frame_time(), m.num_frames());
    for (int f = 0; f < m.num_frames(); ++f) {
      for (int j = 0; j < m.num_joints(); ++j) copy.rotation(f, j) = m.rotation(f, j);
      for (int s = 0; s < m.num_slots(); ++s) copy.translation(f, s) = m.translation(f, s);
    }
    copy.set_name(m.name());
    m = std::move(copy);
  }
  BuildParams params;
  params.mirror = true;
  auto out = BuildGraph(std::move(clips), {}, params);
  ASSERT_TRUE(out.ok()) << out.error().message;
  EXPECT_EQ(out->report.mirrored_clips, 0);
  bool said = false;
  for (const std::string& n : out->report.notes)
    said = said || (n.find("mirror") != std::string::npos && n.find("no mirrored clips added") != std::string::npos);
  EXPECT_TRUE(said);
}

TEST(MirrorBuildTest, OptionAndCountsRoundTripThroughTheGraphFile) {
  BuildParams params;
  params.mirror = true;
  params.connectivity = 0.7;
  auto out = BuildGraph(OneSidedClips(), {}, params);
  ASSERT_TRUE(out.ok()) << out.error().message;
  const std::filesystem::path file = std::filesystem::temp_directory_path() / "mograph_mirror_build_test.graph";
  ASSERT_TRUE(SaveGraph(*out->graph, params, out->report, file).ok());
  auto back = LoadGraph(file);
  std::filesystem::remove(file);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_TRUE(back->params.mirror);
  EXPECT_EQ(back->params.connectivity, 0.7);
  EXPECT_EQ(back->report.mirrored_clips, out->report.mirrored_clips);
  EXPECT_EQ(back->report.mirror_transitions, out->report.mirror_transitions);
}

}  // namespace
}  // namespace mg::graph
