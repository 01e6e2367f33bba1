#include "graph/motion_quality.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "core/locomotion_generator.h"

namespace mg::graph {
namespace {

using Eigen::Vector2d;

TEST(PathDeviationTest, ParallelOffsetLine) {
  std::vector<Vector2d> pos;
  for (int f = 0; f <= 100; ++f) pos.emplace_back(2.0, f);
  const PathDeviation d = MeasurePathDeviation(pos, {{0, 0}, {0, 100}}, 4.0);
  EXPECT_EQ(d.frames, 101);
  EXPECT_NEAR(d.mean, 2.0, 1e-12);
  EXPECT_NEAR(d.max, 2.0, 1e-12);
  EXPECT_NEAR(d.mean_bl, 0.5, 1e-12);
  EXPECT_NEAR(d.max_bl, 0.5, 1e-12);
  EXPECT_NEAR(d.progress, 1.0, 1e-12);
  EXPECT_NEAR(d.final_distance, 2.0, 1e-12);
  EXPECT_NEAR(d.path_length, 100.0, 1e-12);
  // Travelled distance equals arc length here, so Kovar's error is the offset too.
  EXPECT_NEAR(d.arc_mean, 2.0, 1e-12);
  EXPECT_NEAR(d.arc_max, 2.0, 1e-12);
}

TEST(PathDeviationTest, ProgressStopsWhereTheClipStops) {
  std::vector<Vector2d> pos;
  for (int f = 0; f <= 30; ++f) pos.emplace_back(0.0, f);
  // An L-shaped path of length 100: 50 up, 50 right.
  const PathDeviation d = MeasurePathDeviation(pos, {{0, 0}, {0, 50}, {50, 50}}, 1.0);
  EXPECT_NEAR(d.progress, 0.3, 1e-12);
  EXPECT_NEAR(d.mean, 0.0, 1e-12);
  EXPECT_NEAR(d.final_distance, std::hypot(50.0, 20.0), 1e-9);
}

TEST(PathDeviationTest, CutCornerDeviation) {
  // Along the L path, but cutting the corner on the diagonal x + (50 - z) = 10 near it.
  std::vector<Vector2d> pos;
  for (int f = 0; f <= 40; ++f) pos.emplace_back(0.0, f);
  for (int f = 1; f <= 10; ++f) pos.emplace_back(f, 40 + f);
  for (int f = 11; f <= 50; ++f) pos.emplace_back(f, 50);
  // Body length 20: the cut (5 units deep) is a quarter body length.
  const PathDeviation d = MeasurePathDeviation(pos, {{0, 0}, {0, 50}, {50, 50}}, 20.0);
  // Deepest point of the cut: (5, 45), at distance 5 from both legs.
  EXPECT_NEAR(d.max, 5.0, 1e-9);
  EXPECT_NEAR(d.progress, 1.0, 1e-12);
}

TEST(PathDeviationTest, CutCornerOfAPathThatTurnsBack) {
  // 120-degree turn: up 100, then back down-right. The walk cuts the corner 20
  // units early on a straight chord, then goes along the second leg. A nearest
  // point tracked from frame to frame follows the first leg back down (the walk
  // moves downwards); the monotone matching puts it on the second leg.
  const Vector2d c(0, 100), dir2(std::sin(2 * std::numbers::pi / 3), std::cos(2 * std::numbers::pi / 3));
  const std::vector<Vector2d> path{{0, 0}, c, c + 100 * dir2};
  std::vector<Vector2d> pos;
  for (int f = 0; f <= 80; ++f) pos.emplace_back(0, f);
  const Vector2d a(0, 80), b = c + 20 * dir2;  // chord from 20 before to 20 after the corner
  for (int f = 1; f <= 20; ++f) pos.push_back(a + (b - a) * (f / 20.0));
  for (int f = 1; f <= 80; ++f) pos.push_back(b + f * dir2);
  const PathDeviation d = MeasurePathDeviation(pos, path, 10.0);
  EXPECT_NEAR(d.progress, 1.0, 1e-9);
  EXPECT_NEAR(d.final_distance, 0.0, 1e-9);
  // The deepest point of the chord is its middle; its distance to the corner
  // region: the chord is 20 sin(60 deg) = 17.3 from the corner along the bisector.
  const Vector2d mid = 0.5 * (a + b);
  const double expected_max = std::min(std::abs(mid.x()), std::abs((mid - c).x() * dir2.y() - (mid - c).y() * dir2.x()));
  EXPECT_NEAR(d.max, expected_max, 1e-6);
  EXPECT_LT(d.mean, 2.0);
}

TEST(PathDeviationTest, StandingStillAtTheStartMakesNoProgress) {
  std::vector<Vector2d> pos(50, Vector2d(1, 0));
  const PathDeviation d = MeasurePathDeviation(pos, {{0, 0}, {0, 100}, {0, 0}}, 10.0);
  EXPECT_NEAR(d.mean, 1.0, 1e-12);
  EXPECT_NEAR(d.progress, 0.0, 1e-12);
}

TEST(PathDeviationTest, ClosedCircleEndsAtFullProgress) {
  // A closed polyline (first point = last) must not report progress 0 at the end.
  const double r = 50;
  std::vector<Vector2d> path;
  for (int i = 0; i <= 64; ++i) {
    const double a = 2 * std::numbers::pi * i / 64;
    path.emplace_back(r * std::sin(a), r - r * std::cos(a));
  }
  std::vector<Vector2d> pos;
  for (int f = 0; f <= 500; ++f) {
    const double a = 2 * std::numbers::pi * f / 500;
    pos.emplace_back((r + 1) * std::sin(a), r - (r + 1) * std::cos(a));
  }
  const PathDeviation d = MeasurePathDeviation(pos, path, 10.0);
  EXPECT_GT(d.progress, 0.99);
  // Offset 1 outside the circle; chords of the polygon are inside by at most r (1 - cos(pi / 64)).
  EXPECT_GT(d.mean, 1.0);
  EXPECT_LT(d.max, 1.0 + r * (1 - std::cos(std::numbers::pi / 64)) + 1e-9);
}

TEST(PathDeviationTest, ArcLengthErrorSeesSpeed) {
  // Kovar's arc-length error takes the clip's own travelled distance as the arc
  // parameter, so a detour shows: walk sideways 10, then along the line; the arc
  // parameter runs 10 ahead of the projection.
  std::vector<Vector2d> pos;
  for (int f = 0; f <= 10; ++f) pos.emplace_back(f, 0);
  for (int f = 1; f <= 40; ++f) pos.emplace_back(10, f);
  const PathDeviation d = MeasurePathDeviation(pos, {{0, 0}, {0, 100}}, 1.0);
  // Last frame: at (10, 40), travelled 50 -> P(50) = (0, 50): distance hypot(10, 10).
  EXPECT_NEAR(d.arc_max, std::hypot(10.0, 10.0), 1e-9);
  EXPECT_NEAR(d.max, 10.0, 1e-9);
}

TEST(PathDeviationTest, DegenerateInput) {
  const PathDeviation d = MeasurePathDeviation({{0, 0}}, {{0, 0}}, 1.0);
  EXPECT_EQ(d.frames, 1);
  EXPECT_EQ(d.mean, 0.0);
  EXPECT_EQ(d.progress, 0.0);
}

// Root with 6 channels and one child 10 units above it.
core::SkeletonPtr TwoJointSkeleton() {
  using core::Channel;
  core::Joint root;
  root.name = "root";
  root.channels = {Channel::kXposition, Channel::kYposition, Channel::kZposition,
                   Channel::kZrotation, Channel::kXrotation, Channel::kYrotation};
  core::Joint child;
  child.name = "child";
  child.parent = 0;
  child.offset = {0, 10, 0};
  child.channels = {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation};
  child.end_site = Eigen::Vector3d(0, 5, 0);
  auto sk = core::Skeleton::Create({root, child});
  EXPECT_TRUE(sk.ok());
  return std::make_shared<const core::Skeleton>(std::move(sk).value());
}

TEST(AccelerationTest, ConstantAccelerationAndAPop) {
  const double dt = 1.0 / 30, a = 7.0;
  core::Motion m(TwoJointSkeleton(), dt, 60);
  for (int f = 0; f < 60; ++f) {
    const double t = f * dt;
    m.translation(f, 0) = Eigen::Vector3d(0.5 * a * t * t, 0, 0);
  }
  const Acceleration smooth = MeasureJointAcceleration(m);
  EXPECT_NEAR(smooth.max, a, 1e-6 * a);
  EXPECT_NEAR(smooth.p999, a, 1e-6 * a);
  EXPECT_EQ(smooth.samples, 58 * 2);
  // A one-frame pop of J units at frame 20: second difference -2J there.
  const double J = 0.5;
  m.translation(20, 0).z() += J;
  const Acceleration pop = MeasureJointAcceleration(m);
  EXPECT_EQ(pop.max_frame, 20);
  EXPECT_EQ(pop.max_clip, 0);
  EXPECT_NEAR(pop.max, std::hypot(a, 2 * J / (dt * dt)), 1e-6 * pop.max);
  // Pooled over two clips, the max comes from the second.
  core::Motion still(TwoJointSkeleton(), dt, 10);
  const Acceleration pooled = MeasureJointAcceleration(std::vector<const core::Motion*>{&still, &m});
  EXPECT_EQ(pooled.max_clip, 1);
  EXPECT_NEAR(pooled.max, pop.max, 1e-9);
}

TEST(FloorJumpTest, LargestStep) {
  core::Motion m(TwoJointSkeleton(), 1.0 / 30, 40);
  double z = 0;
  for (int f = 0; f < 40; ++f) {
    z += f == 25 ? 3.0 : 0.5;
    m.translation(f, 0) = Eigen::Vector3d(0, 1.0, z);
  }
  const FloorJump j = MeasureFloorJump({&m}, core::TravelFrame{0, {0, 0, 1}});
  EXPECT_NEAR(j.max, 3.0, 1e-12);
  EXPECT_EQ(j.max_frame, 24);
  EXPECT_EQ(j.max_clip, 0);
}

// A plain biped standing still: hips 97 above the floor, legs straight down,
// toes forward. Both feet are planted on every frame.
core::Motion StandingBiped(int frames, double fps) {
  using core::Channel;
  const std::vector<Channel> rot = {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation};
  std::vector<core::Joint> js;
  core::Joint hips;
  hips.name = "hips";
  hips.channels = {Channel::kXposition, Channel::kYposition, Channel::kZposition,
                   Channel::kZrotation, Channel::kXrotation, Channel::kYrotation};
  js.push_back(hips);
  for (int side = 0; side < 2; ++side) {
    const int base = static_cast<int>(js.size());
    const std::string n = side == 0 ? "l" : "r";
    js.push_back({n + "upleg", 0, Eigen::Vector3d(side == 0 ? 10 : -10, -5, 0), rot, std::nullopt});
    js.push_back({n + "leg", base, Eigen::Vector3d(0, -42, 0), rot, std::nullopt});
    js.push_back({n + "foot", base + 1, Eigen::Vector3d(0, -43, 0), rot, std::nullopt});
    js.push_back({n + "toe", base + 2, Eigen::Vector3d(0, -7, 12), rot, Eigen::Vector3d(0, 0, 5)});
  }
  core::Joint spine{"spine", 0, Eigen::Vector3d(0, 20, 0), rot, Eigen::Vector3d(0, 60, 0)};
  js.push_back(spine);
  auto sk = core::Skeleton::Create(js);
  EXPECT_TRUE(sk.ok()) << (sk.ok() ? "" : sk.error().message);
  core::Motion m(std::make_shared<const core::Skeleton>(std::move(sk).value()), 1.0 / fps, frames);
  for (int f = 0; f < frames; ++f) m.translation(f, 0) = Eigen::Vector3d(0, 97, 0);
  return m;
}

TEST(FootSkateTest, StandingStillAndAKnownDrift) {
  const core::Motion still = StandingBiped(90, 30);
  const double L = still.skeleton().CharacteristicLength();
  const FootSkate none = MeasureFootSkate(still);
  EXPECT_NEAR(none.contact_share, 1.0, 1e-12);
  EXPECT_EQ(none.samples, 2 * 90);
  EXPECT_NEAR(none.mean, 0.0, 1e-12);
  // Slide the whole body at v = 0.05 body lengths per second (below the detector's
  // speed threshold, so every frame stays planted): skate = v exactly.
  const double v = 0.05 * L;
  core::Motion drift = still;
  for (int f = 0; f < drift.num_frames(); ++f)
    drift.translation(f, 0) += Eigen::Vector3d(0.6 * v, 0, 0.8 * v) * (f * drift.frame_time());
  const FootSkate s = MeasureFootSkate(drift);
  EXPECT_EQ(s.samples, 2 * 90);
  EXPECT_NEAR(s.mean, v, 1e-9 * v);
  EXPECT_NEAR(s.p95, v, 1e-9 * v);
  EXPECT_NEAR(s.max, v, 1e-9 * v);
  // Pooled with the still clip: half the samples at 0, half at v.
  const FootSkate pooled = MeasureFootSkate(std::vector<const core::Motion*>{&still, &drift});
  EXPECT_EQ(pooled.samples, 4 * 90);
  EXPECT_NEAR(pooled.mean, 0.5 * v, 1e-9 * v);
}

TEST(FootSkateTest, GeneratedWalkBarelySkates) {
  core::LocomotionOptions o;
  o.fps = 60;
  const core::Motion walk = core::GenerateWalk({"walk_straight", 0.0, false, 4.0}, o);
  const double L = walk.skeleton().CharacteristicLength();
  const FootSkate s = MeasureFootSkate(walk);
  EXPECT_GT(s.contact_share, 0.4);
  // The generator's planted feet do not move; what is left is the touch-down and
  // lift-off frames the detector already counts as planted.
  EXPECT_LT(s.mean, 0.03 * L);
  EXPECT_GT(s.samples, 0);
}

TEST(MotionQualityTest, AllAtOnce) {
  core::LocomotionOptions o;
  const core::Motion walk = core::GenerateWalk({"walk_straight", 0.0, false, 4.0}, o);
  const core::TravelFrame travel = core::EstimateTravelFrame({&walk});
  const core::FloorTrajectory t = core::ComputeFloorTrajectory(walk, travel);
  // The walk's own start-to-end line as the path.
  const MotionQuality q = MeasureQuality(walk, travel, {t.position.front(), t.position.back()});
  EXPECT_EQ(q.frames, walk.num_frames());
  EXPECT_DOUBLE_EQ(q.body_length, walk.skeleton().CharacteristicLength());
  EXPECT_GT(q.path.progress, 0.99);
  EXPECT_LT(q.path.mean_bl, 0.05);  // only the hips' sway
  EXPECT_GT(q.acceleration.max, 0.0);
  EXPECT_GT(q.floor_jump.max, 0.0);
  EXPECT_GT(q.skate.samples, 0);
  const MotionQuality no_path = MeasureQuality(walk, travel);
  EXPECT_EQ(no_path.path.frames, 0);
}

}  // namespace
}  // namespace mg::graph
