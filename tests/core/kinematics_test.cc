#include "core/kinematics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

#include "core/rotation.h"
#include "core/test_fixtures.h"

namespace mg::core {
namespace {

using test::MakeSkeleton;
using test::TestJoint;

constexpr double kPi = 3.14159265358979323846;

// root (translated) -> a -> b, with an End Site on b; plus a side branch c off root.
SkeletonPtr ChainSkeleton() {
  std::vector<Joint> joints;
  joints.push_back(TestJoint("root", -1, {0, 0, 0}, true));
  joints.push_back(TestJoint("a", 0, {1, 0, 0}));
  joints.push_back(TestJoint("b", 1, {0, 2, 0}));
  joints.back().end_site = Eigen::Vector3d(0, 0, 3);
  joints.push_back(TestJoint("c", 0, {0, -1, 0.5}));
  return MakeSkeleton(std::move(joints));
}

TEST(KinematicsTest, ZeroPoseGivesRestPositions) {
  SkeletonPtr sk = ChainSkeleton();
  Motion m(sk, 1.0 / 30, 1);
  const GlobalPose g = ForwardKinematics(m, 0);
  const auto rest = sk->RestPositions();
  ASSERT_EQ(g.positions.size(), rest.size());
  for (size_t j = 0; j < rest.size(); ++j) {
    EXPECT_LT((g.positions[j] - rest[j]).norm(), 1e-15) << j;
    EXPECT_LT(AngleBetween(g.orientations[j], Eigen::Quaterniond::Identity()), 1e-12);
  }
  EXPECT_LT((rest[2] - Eigen::Vector3d(1, 2, 0)).norm(), 1e-15);
}

TEST(KinematicsTest, MatchesHandComputedChain) {
  SkeletonPtr sk = ChainSkeleton();
  Pose p;
  p.translations = {Eigen::Vector3d(10, 0, -5)};
  // root: 90 deg about Y; a: 90 deg about Z; b: 90 deg about X; c: identity.
  p.rotations = {Eigen::Quaterniond(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitY())),
                 Eigen::Quaterniond(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ())),
                 Eigen::Quaterniond(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitX())),
                 Eigen::Quaterniond::Identity()};
  const GlobalPose g = ForwardKinematics(*sk, p);
  // Ry(90): x -> -z, z -> x. root at (10,0,-5).
  // a = root + Ry*(1,0,0) = (10,0,-6).
  EXPECT_LT((g.positions[1] - Eigen::Vector3d(10, 0, -6)).norm(), 1e-12);
  // b = a + Ry*Rz*(0,2,0): Rz(90)(0,2,0) = (-2,0,0); Ry(90)(-2,0,0) = (0,0,2) -> (10,0,-4).
  EXPECT_LT((g.positions[2] - Eigen::Vector3d(10, 0, -4)).norm(), 1e-12);
  // c = root + Ry*(0,-1,0.5) = (10.5,-1,-5).
  EXPECT_LT((g.positions[3] - Eigen::Vector3d(10.5, -1, -5)).norm(), 1e-12);
  // End site of b: b + Ry Rz Rx (0,0,3): Rx(90)(0,0,3) = (0,-3,0); Rz(90) -> (3,0,0); Ry(90) -> (0,0,-3).
  EXPECT_LT((EndSitePosition(*sk, 2, g) - Eigen::Vector3d(10, 0, -7)).norm(), 1e-12);
  // Orientation composes parent * local.
  const Eigen::Quaterniond expected_b = p.rotations[0] * p.rotations[1] * p.rotations[2];
  EXPECT_LT(AngleBetween(g.orientations[2], expected_b), 1e-12);
  // End site of a joint without one is the joint itself.
  EXPECT_LT((EndSitePosition(*sk, 1, g) - g.positions[1]).norm(), 0.0 + 1e-15);
}

TEST(KinematicsTest, TranslationSlotReplacesOffset) {
  std::vector<Joint> joints;
  joints.push_back(TestJoint("root", -1, {100, 100, 100}, true));
  joints.push_back(TestJoint("child", 0, {0, 1, 0}, true));  // translated non-root joint
  auto s = Skeleton::Create(std::move(joints));
  ASSERT_TRUE(s.ok());
  auto sk = std::make_shared<const Skeleton>(std::move(s).value());
  Motion m(sk, 1.0 / 30, 1);
  m.translation(0, 0) = Eigen::Vector3d(1, 2, 3);
  m.translation(0, 1) = Eigen::Vector3d(0, 0, 4);
  const GlobalPose g = ForwardKinematics(m, 0);
  EXPECT_LT((g.positions[0] - Eigen::Vector3d(1, 2, 3)).norm(), 1e-15);
  EXPECT_LT((g.positions[1] - Eigen::Vector3d(1, 2, 7)).norm(), 1e-15);
}

TEST(KinematicsTest, BatchedEqualsPerFrame) {
  SkeletonPtr sk = ChainSkeleton();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-kPi, kPi);
  const auto order = *EulerOrder::Parse("ZYX");
  Motion m(sk, 1.0 / 60, 20);
  for (int f = 0; f < m.num_frames(); ++f) {
    m.translation(f, 0) = Eigen::Vector3d(u(rng), u(rng), u(rng));
    for (int j = 0; j < m.num_joints(); ++j) m.rotation(f, j) = EulerToQuaternion({u(rng), u(rng), u(rng)}, order);
  }
  std::vector<Eigen::Quaterniond> ori;
  const auto pos = GlobalPositions(m, &ori);
  const auto pos_only = GlobalPositions(m);
  ASSERT_EQ(pos.size(), static_cast<size_t>(m.num_frames() * m.num_joints()));
  for (int f = 0; f < m.num_frames(); ++f) {
    const GlobalPose g = ForwardKinematics(m, f);
    const GlobalPose gp = ForwardKinematics(*sk, m.GetPose(f));
    for (int j = 0; j < m.num_joints(); ++j) {
      const size_t k = static_cast<size_t>(f) * m.num_joints() + j;
      EXPECT_LT((pos[k] - g.positions[j]).norm(), 1e-12);
      EXPECT_LT((pos_only[k] - g.positions[j]).norm(), 1e-12);
      EXPECT_LT((gp.positions[j] - g.positions[j]).norm(), 1e-12);
      EXPECT_LT(AngleBetween(ori[k], g.orientations[j]), 1e-7);
    }
    // Bone lengths are preserved by any rotation.
    EXPECT_NEAR((g.positions[2] - g.positions[1]).norm(), 2.0, 1e-12);
  }
}

}  // namespace
}  // namespace mg::core
