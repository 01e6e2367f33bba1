#include "core/floor_transform.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <random>

#include "core/kinematics.h"
#include "core/locomotion_generator.h"
#include "core/rotation.h"
#include "core/test_fixtures.h"
#include "core/travel.h"

namespace mg::core {
namespace {

using test::TestJoint;

constexpr double kPi = std::numbers::pi;

TEST(FloorTransformTest, ApplyIsYawThenTranslation) {
  const FloorTransform t{0.7, 3.0, -2.0};
  const Eigen::Vector3d p(1.5, 4.0, -0.25);
  const Eigen::Vector3d expected = YawRotation(0.7) * p + Eigen::Vector3d(3.0, 0.0, -2.0);
  EXPECT_LT((Apply(t, p) - expected).norm(), 1e-12);
  const Eigen::Vector2d xz = Apply(t, Eigen::Vector2d(1.5, -0.25));
  EXPECT_NEAR(xz.x(), expected.x(), 1e-12);
  EXPECT_NEAR(xz.y(), expected.z(), 1e-12);
  EXPECT_EQ(ApplyXZ(t, Eigen::Vector2d(1.5, -0.25)), xz);
  // Positive theta maps +Z towards +X, and headings just add theta.
  const Eigen::Vector3d z = Apply(FloorTransform{kPi / 2, 0, 0}, Eigen::Vector3d(0, 0, 1));
  EXPECT_LT((z - Eigen::Vector3d(1, 0, 0)).norm(), 1e-12);
  EXPECT_DOUBLE_EQ(ApplyToHeading(t, 0.25), 0.95);
  const Eigen::Quaterniond q = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  const Eigen::Quaterniond r = Apply(t, q);
  EXPECT_NEAR(*YawOf(r, Eigen::Vector3d::UnitZ()), WrapAngle(*YawOf(q, Eigen::Vector3d::UnitZ()) + 0.7), 1e-12);
}

// ComposeWith (the path search's, with the cos and sin it carries) gives Compose's
// values bit for bit, and both are b's translation moved by a, then a's.
TEST(FloorTransformTest, ComposeWithCarriedTrigonometryEqualsComposeBitForBit) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-40, 40);
  for (int i = 0; i < 1000; ++i) {
    const FloorTransform a{u(rng) / 7, u(rng), u(rng)}, b{u(rng) / 7, u(rng), u(rng)};
    const FloorTransform c = Compose(a, b), w = ComposeWith(a, std::cos(a.theta), std::sin(a.theta), b);
    const Eigen::Vector2d t = Apply(a, Eigen::Vector2d(b.tx, b.tz));
    ASSERT_EQ(c.theta, a.theta + b.theta);
    ASSERT_EQ(c.tx, t.x());
    ASSERT_EQ(c.tz, t.y());
    ASSERT_EQ(w.theta, c.theta);
    ASSERT_EQ(w.tx, c.tx);
    ASSERT_EQ(w.tz, c.tz);
  }
}

TEST(FloorTransformTest, ComposeAppliesTheRightOperandFirst) {
  const FloorTransform a{0.4, 1.0, 2.0}, b{-1.3, -5.0, 0.5};
  const Eigen::Vector3d p(2.0, 1.0, 3.0);
  EXPECT_LT((Apply(Compose(a, b), p) - Apply(a, Apply(b, p))).norm(), 1e-12);
  EXPECT_GT((Apply(Compose(b, a), p) - Apply(a, Apply(b, p))).norm(), 1e-3);  // not commutative
  EXPECT_DOUBLE_EQ(ApplyToHeading(Compose(a, b), 0.1), ApplyToHeading(a, ApplyToHeading(b, 0.1)));
}

TEST(FloorTransformTest, InverseUndoes) {
  const FloorTransform t{2.5, -7.0, 11.0};
  const Eigen::Vector3d p(0.3, -1.0, 8.0);
  EXPECT_LT((Apply(Inverse(t), Apply(t, p)) - p).norm(), 1e-12);
  EXPECT_LT((Apply(t, Apply(Inverse(t), p)) - p).norm(), 1e-12);
  const FloorTransform id = Compose(t, Inverse(t));
  EXPECT_NEAR(id.theta, 0.0, 1e-12);
  EXPECT_NEAR(id.tx, 0.0, 1e-12);
  EXPECT_NEAR(id.tz, 0.0, 1e-12);
}

TEST(FloorTransformTest, AlignFloorMapsOneFloorFrameOntoAnother) {
  const Eigen::Vector2d from(3, 4), to(-10, 2);
  const FloorTransform t = AlignFloor(from, 0.3, to, -2.0);
  EXPECT_LT((Apply(t, from) - to).norm(), 1e-12);
  EXPECT_NEAR(ApplyToHeading(t, 0.3), -2.0, 1e-12);
}

// Checks that every joint of `after` is T applied to the same joint of `before`.
void ExpectMovedRigidly(const Motion& before, const Motion& after, const FloorTransform& t, int first_joint = 0) {
  ASSERT_EQ(before.num_frames(), after.num_frames());
  for (int f = 0; f < before.num_frames(); ++f) {
    const GlobalPose a = ForwardKinematics(before, f), b = ForwardKinematics(after, f);
    for (int j = first_joint; j < before.num_joints(); ++j) {
      EXPECT_LT((Apply(t, a.positions[j]) - b.positions[j]).norm(), 1e-9) << "frame " << f << " joint " << j;
      EXPECT_LT(AngleBetween(Apply(t, a.orientations[j]), b.orientations[j]), 1e-9) << "frame " << f << " joint " << j;
    }
  }
}

TEST(FloorTransformTest, MovesAGeneratedWalkRigidly) {
  const Motion walk = GenerateWalk({"w", 20.0, false, 1.0});
  Motion moved = walk;
  const FloorTransform t{-2.2, 150.0, -40.0};
  ASSERT_TRUE(ApplyFloorTransform(moved, t).ok());
  ExpectMovedRigidly(walk, moved, t);
  // The floor trajectory moves with it: positions mapped, headings + theta.
  const FloorTrajectory a = ComputeFloorTrajectory(walk, {}), b = ComputeFloorTrajectory(moved, {});
  for (size_t f = 0; f < a.position.size(); ++f) {
    EXPECT_LT((Apply(t, a.position[f]) - b.position[f]).norm(), 1e-9);
    EXPECT_NEAR(WrapAngle(b.heading[f] - ApplyToHeading(t, a.heading[f])), 0.0, 1e-9);
  }
}

TEST(FloorTransformTest, CompensatesThroughARotatedStaticParent) {
  // A reference root without position channels, tilted and turned, carrying a
  // translated hips: the carrier is the hips and the world result is still exact.
  std::vector<Joint> joints = {TestJoint("ref", -1, {5, 0, 0}, false), TestJoint("hips", 0, {0, 90, 0}, true),
                               TestJoint("leg", 1, {10, -45, 0}, false), TestJoint("arm", 1, {-20, 40, 3}, false)};
  joints[3].end_site = Eigen::Vector3d(0, 0, 10);
  auto sk = Skeleton::Create(std::move(joints));
  ASSERT_TRUE(sk.ok()) << sk.error().message;
  SkeletonPtr skp = std::make_shared<const Skeleton>(std::move(sk).value());
  EXPECT_EQ(CarrierJoint(*skp), 1);
  Motion m(skp, 1.0 / 30, 5);
  for (int f = 0; f < 5; ++f) {
    m.rotation(f, 0) = Eigen::Quaterniond(Eigen::AngleAxisd(0.3 + 0.1 * f, Eigen::Vector3d(1, 1, 0).normalized()));
    m.rotation(f, 1) = Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * f, Eigen::Vector3d(0, 1, 0.2).normalized()));
    m.rotation(f, 2) = Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()));
    m.translation(f, 0) = Eigen::Vector3d(f, 90, 2 * f);
  }
  Motion moved = m;
  const FloorTransform t{1.1, -3.0, 8.0};
  ASSERT_TRUE(ApplyFloorTransform(moved, t).ok());
  ExpectMovedRigidly(m, moved, t, /*first_joint=*/1);
  // The reference root itself is untouched.
  for (int f = 0; f < 5; ++f) EXPECT_EQ(moved.rotation(f, 0).coeffs(), m.rotation(f, 0).coeffs());

  // The Pose overload agrees with the Motion one.
  Pose p = m.GetPose(3);
  ASSERT_TRUE(ApplyFloorTransform(p, *skp, t).ok());
  const Pose q = moved.GetPose(3);
  EXPECT_LT((p.translations[0] - q.translations[0]).norm(), 1e-12);
  EXPECT_LT(AngleBetween(p.rotations[1], q.rotations[1]), 1e-12);
}

TEST(FloorTransformTest, RefusesSkeletonsWithoutPositionChannels) {
  auto sk = Skeleton::Create({TestJoint("a", -1, {0, 0, 0}, false), TestJoint("b", 0, {0, 1, 0}, false)});
  ASSERT_TRUE(sk.ok());
  SkeletonPtr skp = std::make_shared<const Skeleton>(std::move(sk).value());
  EXPECT_EQ(CarrierJoint(*skp), -1);
  Motion m(skp, 1.0 / 30, 2);
  const Status s = ApplyFloorTransform(m, FloorTransform{1, 2, 3});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kFailedPrecondition);
  EXPECT_NE(s.error().message.find("position channels"), std::string::npos) << s.error().message;
  Pose p = m.GetPose(0);
  EXPECT_FALSE(ApplyFloorTransform(p, *skp, FloorTransform{1, 2, 3}).ok());
}

TEST(FloorTransformTest, RejectsAPoseOfTheWrongSize) {
  SkeletonPtr sk = LocomotionSkeleton();
  Pose p;
  p.rotations.resize(3);
  const Status s = ApplyFloorTransform(p, *sk, FloorTransform{});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(s.error().message.find("expected 21"), std::string::npos) << s.error().message;
}

}  // namespace
}  // namespace mg::core
