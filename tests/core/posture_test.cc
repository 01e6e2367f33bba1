#include "core/posture.h"

#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "core/rotation.h"
#include "core/test_fixtures.h"

namespace mg::core {
namespace {

using test::FiveJointSkeleton;
using test::RandomPose;
using test::TestJoint;

void ExpectPoseNear(const Pose& a, const Pose& b, double tol) {
  ASSERT_EQ(a.rotations.size(), b.rotations.size());
  ASSERT_EQ(a.translations.size(), b.translations.size());
  for (size_t j = 0; j < a.rotations.size(); ++j) EXPECT_LT(AngleBetween(a.rotations[j], b.rotations[j]), tol) << j;
  for (size_t s = 0; s < a.translations.size(); ++s) EXPECT_LT((a.translations[s] - b.translations[s]).norm(), tol) << s;
}

void ExpectDeltaNear(const PoseDelta& a, const PoseDelta& b, double tol) {
  ExpectPoseNear(Pose{a.rotations, a.translations}, Pose{b.rotations, b.translations}, tol);
}

TEST(PostureTest, AddOfDifferenceRecoversTarget) {
  SkeletonPtr sk = FiveJointSkeleton(true);
  std::mt19937 rng(1);
  for (int i = 0; i < 200; ++i) {
    const Pose o1 = RandomPose(*sk, rng), o2 = RandomPose(*sk, rng);
    const PoseDelta d = Subtract(o2, o1);
    ExpectPoseNear(Add(o1, d), o2, 1e-12);
    // The difference is R1^T R2 (local frame), p2 - p1.
    EXPECT_LT(AngleBetween(d.rotations[2], o1.rotations[2].conjugate() * o2.rotations[2]), 1e-12);
    EXPECT_LT((d.translations[1] - (o2.translations[1] - o1.translations[1])).norm(), 1e-15);
    // o - o = identity.
    ExpectDeltaNear(Subtract(o1, o1), IdentityDelta(*sk), 1e-12);
  }
}

TEST(PostureTest, AddMayAliasItsInput) {
  SkeletonPtr sk = FiveJointSkeleton(true);
  std::mt19937 rng(2);
  const Pose o1 = RandomPose(*sk, rng), o2 = RandomPose(*sk, rng);
  Pose o = o1;
  Add(o, Subtract(o2, o1), &o);
  ExpectPoseNear(o, o2, 1e-12);
}

TEST(PostureTest, ScaleLaws) {
  SkeletonPtr sk = FiveJointSkeleton(true);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int i = 0; i < 200; ++i) {
    const PoseDelta d = Subtract(RandomPose(*sk, rng), RandomPose(*sk, rng));
    const double a = u(rng), b = u(rng);
    // Per joint all multiples of one difference share its axis: c*d composition adds.
    ExpectDeltaNear(Compose(Scale(a, d), Scale(b, d)), Scale(a + b, d), 1e-9);
    ExpectDeltaNear(Scale(1.0, d), d, 1e-12);
    ExpectDeltaNear(Scale(0.0, d), IdentityDelta(*sk), 1e-15);
    ExpectDeltaNear(Compose(Scale(0.5, d), Scale(0.5, d)), d, 1e-12);
    ExpectDeltaNear(Compose(d, Scale(-1.0, d)), IdentityDelta(*sk), 1e-12);
    // Scaling scales the rotation angle.
    EXPECT_NEAR(AngleBetween(Scale(0.25, d).rotations[1], Eigen::Quaterniond::Identity()),
                0.25 * AngleBetween(d.rotations[1], Eigen::Quaterniond::Identity()), 1e-9);
    EXPECT_LT((Scale(a, d).translations[0] - a * d.translations[0]).norm(), 1e-15);
  }
}

TEST(PostureTest, ComposeAppliesFirstThenSecond) {
  SkeletonPtr sk = FiveJointSkeleton(true);
  std::mt19937 rng(4);
  for (int i = 0; i < 100; ++i) {
    const Pose o = RandomPose(*sk, rng);
    const PoseDelta d1 = Subtract(RandomPose(*sk, rng), RandomPose(*sk, rng));
    const PoseDelta d2 = Subtract(RandomPose(*sk, rng), RandomPose(*sk, rng));
    ExpectPoseNear(Add(o, Compose(d1, d2)), Add(Add(o, d1), d2), 1e-12);
  }
  // Not commutative in general: (d1 + d2) != (d2 + d1) for rotations about different axes.
  PoseDelta d1 = IdentityDelta(1, 0), d2 = IdentityDelta(1, 0);
  d1.rotations[0] = Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitX());
  d2.rotations[0] = Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitY());
  EXPECT_GT(AngleBetween(Compose(d1, d2).rotations[0], Compose(d2, d1).rotations[0]), 0.1);
}

TEST(PostureTest, AddScaledMatchesScaleThenAdd) {
  SkeletonPtr sk = FiveJointSkeleton(true);
  std::mt19937 rng(5);
  Motion m(sk, 1.0 / 30, 3);
  for (int i = 0; i < 50; ++i) {
    const Pose o = RandomPose(*sk, rng);
    const PoseDelta d = Subtract(RandomPose(*sk, rng), RandomPose(*sk, rng));
    const PoseDeltaLog dl = LogDelta(d);
    for (double c : {0.0, 0.3, 1.0, -0.7}) {
      Pose raw = o;
      AddScaled(dl, c, raw.rotations.data(), raw.translations.data());
      const Pose expected = Add(o, Scale(c, d));
      ExpectPoseNear(raw, expected, 1e-12);
      m.SetPose(1, o);
      AddScaled(dl, c, &m, 1);
      ExpectPoseNear(m.GetPose(1), expected, 1e-12);
    }
  }
}

TEST(PostureTest, SubtractFramesEqualsPoseSubtract) {
  SkeletonPtr sk = FiveJointSkeleton(true);
  std::mt19937 rng(6);
  Motion a(sk, 1.0 / 30, 4), b(sk, 1.0 / 30, 4);
  for (int f = 0; f < 4; ++f) {
    a.SetPose(f, RandomPose(*sk, rng));
    b.SetPose(f, RandomPose(*sk, rng));
  }
  PoseDelta d;
  SubtractFrames(b, 3, a, 1, &d);
  ExpectDeltaNear(d, Subtract(b.GetPose(3), a.GetPose(1)), 1e-15);
}

TEST(MotionDeltaTest, DisplacementMapRoundTrip) {
  SkeletonPtr sk = FiveJointSkeleton(true);
  std::mt19937 rng(7);
  Motion m1(sk, 1.0 / 60, 10), m2(sk, 1.0 / 60, 10);
  for (int f = 0; f < 10; ++f) {
    m1.SetPose(f, RandomPose(*sk, rng));
    m2.SetPose(f, RandomPose(*sk, rng));
  }
  auto d = Subtract(m2, m1);
  ASSERT_TRUE(d.ok()) << d.error().message;
  EXPECT_EQ(d->num_frames(), 10);
  auto back = Add(m1, *d);
  ASSERT_TRUE(back.ok());
  for (int f = 0; f < 10; ++f) {
    ExpectPoseNear(back->GetPose(f), m2.GetPose(f), 1e-12);
    ExpectDeltaNear(d->Frame(f), Subtract(m2.GetPose(f), m1.GetPose(f)), 1e-15);
  }
  // m1 + 0.5 d + 0.5 d = m2.
  const MotionDelta half = Scale(0.5, *d);
  auto m_half = Add(m1, half);
  ASSERT_TRUE(m_half.ok());
  auto m_full = Add(*m_half, half);
  ASSERT_TRUE(m_full.ok());
  for (int f = 0; f < 10; ++f) ExpectPoseNear(m_full->GetPose(f), m2.GetPose(f), 1e-12);
}

TEST(MotionDeltaTest, RejectsMismatchedClips) {
  SkeletonPtr sk = FiveJointSkeleton(true);
  Motion m1(sk, 1.0 / 60, 10), m2(sk, 1.0 / 60, 9);
  auto d = Subtract(m2, m1);
  ASSERT_FALSE(d.ok());
  EXPECT_EQ(d.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(d.error().message.find("expected equal frame counts, got 9 and 10"), std::string::npos)
      << d.error().message;

  std::vector<Joint> other = {TestJoint("root", -1, {0, 0, 0}, true), TestJoint("x", 0, {0, 1, 0})};
  auto sk2 = std::make_shared<const Skeleton>(Skeleton::Create(std::move(other)).value());
  Motion m3(sk2, 1.0 / 60, 10);
  auto d2 = Subtract(m3, m1);
  ASSERT_FALSE(d2.ok());
  EXPECT_NE(d2.error().message.find("different skeleton layouts"), std::string::npos) << d2.error().message;

  auto added = Add(m1, MotionDelta(9, m1.num_joints(), m1.num_slots()));
  ASSERT_FALSE(added.ok());
  EXPECT_NE(added.error().message.find("frame counts"), std::string::npos);
  auto added2 = Add(m1, MotionDelta(10, 2, 1));
  ASSERT_FALSE(added2.ok());
  EXPECT_NE(added2.error().message.find("expected a difference with 5 joints"), std::string::npos)
      << added2.error().message;
}

TEST(SameLayoutTest, ComparesJointsParentsAndSlots) {
  SkeletonPtr a = FiveJointSkeleton(true), b = FiveJointSkeleton(true);
  EXPECT_TRUE(SameLayout(*a, *b));
  SkeletonPtr c = FiveJointSkeleton(false);
  ASSERT_NE(c, nullptr);
  EXPECT_FALSE(SameLayout(*a, *c));  // shin has no translation slot
}

}  // namespace
}  // namespace mg::core
