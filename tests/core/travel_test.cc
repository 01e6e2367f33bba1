#include "core/travel.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>

#include "core/bvh_reader.h"
#include "core/locomotion_generator.h"
#include "core/rotation.h"
#include "core/test_fixtures.h"
#include "test_data.h"

namespace mg::core {
namespace {

using test::MakeSkeleton;
using test::TestJoint;

constexpr double kPi = std::numbers::pi;

// Daz-like rotation order.
Joint TravelJoint(const char* name, int parent, Eigen::Vector3d offset, bool translated) {
  return TestJoint(name, parent, offset, translated, "ZXY");
}

// A small biped: root "hips" (translated) with two legs ending in toes that point
// +Z at rest, a spine with two arms. 12 joints; the arms' subtrees are small.
SkeletonPtr Biped(bool static_root = false) {
  std::vector<Joint> j;
  if (static_root) j.push_back(TravelJoint("ref", -1, {0, 0, 0}, false));
  const int base = static_cast<int>(j.size());
  j.push_back(TravelJoint("hips", base - 1, {0, 90, 0}, true));
  const int hips = base;
  for (double side : {1.0, -1.0}) {
    const int up = static_cast<int>(j.size());
    j.push_back(TravelJoint(side > 0 ? "lthigh" : "rthigh", hips, {side * 9, -5, 0}, false));
    j.push_back(TravelJoint(side > 0 ? "lshin" : "rshin", up, {0, -42, 0}, false));
    j.push_back(TravelJoint(side > 0 ? "lfoot" : "rfoot", up + 1, {0, -40, 0}, false));
    j.back().end_site = Eigen::Vector3d(0, -3, 15);
  }
  const int spine = static_cast<int>(j.size());
  j.push_back(TravelJoint("spine", hips, {0, 20, 0}, false));
  for (double side : {1.0, -1.0}) {
    const int arm = static_cast<int>(j.size());
    j.push_back(TravelJoint(side > 0 ? "larm" : "rarm", spine, {side * 15, 25, 0}, false));
    j.push_back(TravelJoint(side > 0 ? "lhand" : "rhand", arm, {side * 50, 0, 0}, false));
    j.back().end_site = Eigen::Vector3d(side * 15, 0, 0);
  }
  return MakeSkeleton(std::move(j));
}

// Hips walk along world direction `travel_yaw` while facing `face_yaw`, 1 m/s, 30 fps.
Motion Walk(const SkeletonPtr& sk, double travel_yaw, double face_yaw, int frames = 60) {
  Motion m(sk, 1.0 / 30, frames);
  const int hips = sk->Find("hips");
  const int slot = sk->translation_slot(hips);
  for (int f = 0; f < frames; ++f) {
    const double d = 100.0 * f / 30.0;
    m.translation(f, slot) = Eigen::Vector3d(d * std::sin(travel_yaw), 90 + 2 * std::sin(f * 0.7), d * std::cos(travel_yaw));
    m.rotation(f, hips) = YawRotation(face_yaw + 0.05 * std::sin(f * 0.4));
  }
  return m;
}

TEST(TravelTest, RootWalkingForwardGivesRootAndItsFacingAxis) {
  SkeletonPtr sk = Biped();
  // Facing and travelling along +X: the local axis is +Z (yaw 90 maps +Z to +X).
  Motion m = Walk(sk, kPi / 2, kPi / 2);
  TravelFrame t = EstimateTravelFrame({&m});
  EXPECT_EQ(t.joint, 0);
  EXPECT_NEAR(t.forward_local.z(), 1.0, 1e-2);
  EXPECT_NEAR(t.forward_local.norm(), 1.0, 1e-12);
}

TEST(TravelTest, ForwardAxisIsTheLocalDirectionOfTravel) {
  SkeletonPtr sk = Biped();
  // Facing +Z (identity) but always travelling towards -X: that is "forward".
  Motion m = Walk(sk, -kPi / 2, 0.0);
  TravelFrame t = EstimateTravelFrame({&m});
  EXPECT_NEAR(t.forward_local.x(), -1.0, 1e-2);
  EXPECT_NEAR(t.forward_local.y(), 0.0, 1e-9);
}

TEST(TravelTest, StaticRootWithMovingHipsPicksTheHips) {
  SkeletonPtr sk = Biped(/*static_root=*/true);
  Motion m = Walk(sk, 0.3, 0.3);
  TravelFrame t = EstimateTravelFrame({&m});
  EXPECT_EQ(sk->joint(t.joint).name, "hips");
  EXPECT_GT(t.forward_local.z(), 0.99);
}

TEST(TravelTest, WavingHandsOfAnInPlaceClipAreNotTheBody) {
  SkeletonPtr sk = Biped();
  Motion m(sk, 1.0 / 30, 90);
  const int larm = sk->Find("larm"), rarm = sk->Find("rarm");
  for (int f = 0; f < 90; ++f) {
    m.translation(f, 0) = Eigen::Vector3d(3 * std::sin(f * 0.1), 90, 3 * std::cos(f * 0.13));
    m.rotation(f, larm) = YawRotation(1.2 * std::sin(f * 0.5));
    m.rotation(f, rarm) = YawRotation(-1.2 * std::sin(f * 0.5));
  }
  TravelFrame t = EstimateTravelFrame({&m});
  EXPECT_EQ(t.joint, 0);
}

TEST(TravelTest, BarelyMovingClipsFallBackToTheRestPoseFacing) {
  // The toes point +Z at rest.
  SkeletonPtr sk = Biped();
  Motion still(sk, 1.0 / 30, 30);
  TravelFrame t = EstimateTravelFrame({&still});
  EXPECT_EQ(t.joint, 0);
  EXPECT_NEAR(t.forward_local.z(), 1.0, 1e-9);
  // No clips at all: the default.
  TravelFrame d = EstimateTravelFrame({});
  EXPECT_EQ(d.joint, 0);
  EXPECT_EQ(d.forward_local, Eigen::Vector3d(0, 0, 1));
  TravelFrame n = EstimateTravelFrame({nullptr});
  EXPECT_EQ(n.joint, 0);
}

TEST(TravelTest, TeleportsDoNotDecideTheForwardAxis) {
  SkeletonPtr sk = Biped();
  Motion m = Walk(sk, 0.0, 0.0, 90);
  // Two glitch frames at the origin far away sideways (the zero-frame pattern).
  for (int f : {30, 31}) m.translation(f, 0) = Eigen::Vector3d(-900, 0, 0);
  TravelFrame t = EstimateTravelFrame({&m});
  EXPECT_GT(t.forward_local.z(), 0.99);
}

TEST(TravelTest, TrajectoryFollowsTheJointAndUnwrapsTheHeading) {
  SkeletonPtr sk = Biped();
  Motion m(sk, 1.0 / 30, 100);
  for (int f = 0; f < 100; ++f) {
    m.translation(f, 0) = Eigen::Vector3d(f, 80, -2.0 * f);
    m.rotation(f, 0) = YawRotation(0.2 * f);  // 11.5 degrees per frame, several full turns
  }
  FloorTrajectory tr = ComputeFloorTrajectory(m, TravelFrame{0, {0, 0, 1}});
  ASSERT_EQ(tr.position.size(), 100u);
  ASSERT_EQ(tr.heading.size(), 100u);
  for (int f = 0; f < 100; ++f) {
    EXPECT_NEAR(tr.position[f].x(), f, 1e-9);
    EXPECT_NEAR(tr.position[f].y(), -2.0 * f, 1e-9);
    EXPECT_NEAR(tr.heading[f], 0.2 * f, 1e-9) << f;
  }
  // Another forward axis shifts every heading by the same angle: +X faces yaw +90.
  FloorTrajectory side = ComputeFloorTrajectory(m, TravelFrame{0, {1, 0, 0}});
  EXPECT_NEAR(side.heading[0], kPi / 2, 1e-9);
  EXPECT_NEAR(side.heading[99] - side.heading[0], 0.2 * 99, 1e-9);
  TravelStats s = SummarizeTrajectory(tr);
  EXPECT_NEAR(s.path_length, 99 * std::sqrt(5.0), 1e-9);
  EXPECT_NEAR(s.net_distance, 99 * std::sqrt(5.0), 1e-9);
  EXPECT_NEAR(s.heading_change, 0.2 * 99, 1e-9);
}

TEST(TravelTest, TrajectoryOfAChildJointUsesItsWorldTransform) {
  SkeletonPtr sk = Biped(/*static_root=*/true);
  Motion m(sk, 1.0 / 30, 3);
  // The reference root turns 90 degrees; the hips (child) sit at local (10, 90, 0).
  for (int f = 0; f < 3; ++f) {
    m.rotation(f, 0) = YawRotation(kPi / 2);
    m.translation(f, 0) = Eigen::Vector3d(10, 90, 0);
  }
  FloorTrajectory tr = ComputeFloorTrajectory(m, TravelFrame{1, {0, 0, 1}});
  // Ry(90) maps +X to -Z.
  EXPECT_NEAR(tr.position[0].x(), 0.0, 1e-9);
  EXPECT_NEAR(tr.position[0].y(), -10.0, 1e-9);
  EXPECT_NEAR(tr.heading[0], kPi / 2, 1e-9);
}

TEST(TravelTest, GeneratedLocomotionTravelsOnTheHipsFacingPlusZ) {
  std::vector<Motion> set = GenerateLocomotionSet();
  std::vector<const Motion*> ptrs;
  for (const Motion& m : set) ptrs.push_back(&m);
  TravelFrame t = EstimateTravelFrame(ptrs);
  EXPECT_EQ(set[0].skeleton().joint(t.joint).name, "Hips");
  EXPECT_GT(t.forward_local.z(), 0.99);
}

TEST(TravelTest, CmuWalksTravelOnTheHipsFacingForward) {
  const auto dir = mg::test::DataDir() / "cmu";
  std::vector<Motion> clips;
  for (const char* name : {"07_01.bvh", "08_01.bvh", "09_01.bvh"}) {
    if (!std::filesystem::exists(dir / name)) MOGRAPH_DATA_MISSING() << "data missing: " << (dir / name);
    auto m = ReadBvhFile(dir / name);
    ASSERT_TRUE(m.ok()) << m.error().message;
    clips.push_back(std::move(m).value());
  }
  std::vector<const Motion*> ptrs;
  for (const Motion& m : clips) ptrs.push_back(&m);
  TravelFrame t = EstimateTravelFrame(ptrs);
  EXPECT_EQ(clips[0].skeleton().joint(t.joint).name, "Hips");
  EXPECT_GT(t.forward_local.z(), 0.95);
  // The walks go straight: path length close to the start->end distance.
  TravelStats s = SummarizeTrajectory(ComputeFloorTrajectory(clips[0], t));
  EXPECT_GT(s.net_distance, 0.95 * s.path_length);
  EXPECT_GT(s.net_distance, 40.0);  // 07_01 walks ~63 CMU units (~3.6 m)
}

}  // namespace
}  // namespace mg::core
