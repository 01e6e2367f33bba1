#include "core/motion_warping.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>

#include "core/bvh_reader.h"
#include "core/kinematics.h"
#include "core/limb_ik.h"
#include "core/rotation.h"
#include "core/stitching.h"
#include "core/test_fixtures.h"
#include "test_data.h"

namespace mg::core {
namespace {

using test::FourJointSkeleton;

Motion SmoothMotion(const SkeletonPtr& sk, int frames) {
  Motion m(sk, 1.0 / 120, frames);
  for (int f = 0; f < frames; ++f) {
    for (int j = 0; j < sk->num_joints(); ++j)
      m.rotation(f, j) = Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * j + 0.02 * f, Eigen::Vector3d(1, j, 0.5).normalized()));
    m.translation(f, 0) = Eigen::Vector3d(0, 3, 0.01 * f);
  }
  return m;
}

Pose KeyPose(const Skeleton& sk) {
  Pose p;
  for (int j = 0; j < sk.num_joints(); ++j)
    p.rotations.push_back(Eigen::Quaterniond(Eigen::AngleAxisd(1.0 + 0.1 * j, Eigen::Vector3d(0, 1, j).normalized())));
  p.translations.push_back(Eigen::Vector3d(1, 2.5, 0.2));
  return p;
}

TEST(MotionWarpTest, HitsTheKeyPoseExactlyAndLeavesFarFramesAlone) {
  SkeletonPtr sk = FourJointSkeleton();
  const Motion m = SmoothMotion(sk, 100);
  const Pose key = KeyPose(*sk);
  const int kf = 40, in = 20, out = 30;
  auto w = WarpToKeyframe(m, kf, key, in, out);
  ASSERT_TRUE(w.ok()) << w.error().message;
  EXPECT_EQ(w->GetPose(kf).rotations, key.rotations);
  EXPECT_EQ(w->GetPose(kf).translations, key.translations);
  for (int f = 0; f < 100; ++f) {
    if (f <= kf - in || f >= kf + out) {
      ASSERT_EQ(w->GetPose(f).rotations, m.GetPose(f).rotations) << f;
      ASSERT_EQ(w->GetPose(f).translations, m.GetPose(f).translations) << f;
    }
  }
  // Inside the ramps the root displacement is exactly s(f) * d (translations are linear).
  const Eigen::Vector3d d = key.translations[0] - m.translation(kf, 0);
  for (int f = kf - in + 1; f < kf + out; ++f) {
    const double s = f < kf ? TransitionSmoothstep((kf - f) / double(in)) : TransitionSmoothstep((f - kf) / double(out));
    EXPECT_LT((w->translation(f, 0) - m.translation(f, 0) - s * d).norm(), 1e-12) << f;
  }
  // Smooth: the warped clip's steps next to the key stay small.
  for (int f = kf - in; f < kf + out; ++f)
    for (int j = 0; j < sk->num_joints(); ++j) EXPECT_LT(AngleBetween(w->rotation(f, j), w->rotation(f + 1, j)), 0.12);
}

TEST(MotionWarpTest, ZeroRampsChangeOnlyTheKeyAndRampsMayPassTheEnds) {
  SkeletonPtr sk = FourJointSkeleton();
  const Motion m = SmoothMotion(sk, 20);
  const Pose key = KeyPose(*sk);
  auto w = WarpToKeyframe(m, 5, key, 0, 0);
  ASSERT_TRUE(w.ok());
  for (int f = 0; f < 20; ++f)
    if (f != 5) {
      ASSERT_EQ(w->GetPose(f).rotations, m.GetPose(f).rotations);
    }
  auto edge = WarpToKeyframe(m, 0, key, 50, 50, TransitionLinear);
  ASSERT_TRUE(edge.ok());
  EXPECT_EQ(edge->GetPose(0).rotations, key.rotations);
  const Eigen::Vector3d d = key.translations[0] - m.translation(0, 0);
  EXPECT_LT((edge->translation(19, 0) - m.translation(19, 0) - (1 - 19 / 50.0) * d).norm(), 1e-12);
  // In place gives the same result.
  Motion inplace = m;
  ASSERT_TRUE(WarpToKeyframeInPlace(&inplace, 0, key, 50, 50, TransitionLinear).ok());
  for (int f = 0; f < 20; ++f) ASSERT_EQ(inplace.GetPose(f).rotations, edge->GetPose(f).rotations);
}

TEST(MotionWarpTest, RejectsInvalidInput) {
  SkeletonPtr sk = FourJointSkeleton();
  Motion m = SmoothMotion(sk, 20);
  const Pose key = KeyPose(*sk);
  auto r = WarpToKeyframe(m, 20, key, 1, 1);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("key frame 20 is outside the clip (0..19)"), std::string::npos) << r.error().message;
  auto neg = WarpToKeyframe(m, 3, key, -1, 1);
  ASSERT_FALSE(neg.ok());
  EXPECT_NE(neg.error().message.find("expected ramps >= 0 frames, got -1 and 1"), std::string::npos);
  Pose small = key;
  small.rotations.pop_back();
  auto sz = WarpToKeyframe(m, 3, small, 1, 1);
  ASSERT_FALSE(sz.ok());
  EXPECT_NE(sz.error().message.find("expected 4 rotations and 1 translations, got 3 and 1"), std::string::npos)
      << sz.error().message;
  Pose nan = key;
  nan.translations[0].x() = std::nan("");
  Motion before = m;
  Status st = WarpToKeyframeInPlace(&m, 3, nan, 1, 1);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().message.find("non-finite translation"), std::string::npos);
  for (int f = 0; f < 20; ++f) ASSERT_EQ(m.GetPose(f).translations, before.GetPose(f).translations);
}

TEST(ApplyDisplacementTest, AddsWeightedDifference) {
  SkeletonPtr sk = FourJointSkeleton();
  Motion m = SmoothMotion(sk, 10);
  const Motion orig = m;
  PoseDelta d = IdentityDelta(*sk);
  d.translations[0] = Eigen::Vector3d(1, 0, 0);
  d.rotations[2] = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ());
  const std::vector<double> w = {0.5, 1.0, 0.25, 1.0, 1.0};  // last two past the end
  ASSERT_TRUE(ApplyDisplacement(&m, d, 7, w).ok());
  for (int f = 0; f < 7; ++f) ASSERT_EQ(m.GetPose(f).rotations, orig.GetPose(f).rotations);
  EXPECT_LT((m.translation(7, 0) - orig.translation(7, 0) - Eigen::Vector3d(0.5, 0, 0)).norm(), 1e-15);
  EXPECT_NEAR(AngleBetween(m.rotation(8, 2), orig.rotation(8, 2)), 0.4, 1e-12);
  EXPECT_NEAR(AngleBetween(m.rotation(9, 2), orig.rotation(9, 2)), 0.1, 1e-12);
  ASSERT_FALSE(ApplyDisplacement(&m, d, -1, w).ok());
  const std::vector<double> bad = {std::nan("")};
  ASSERT_FALSE(ApplyDisplacement(&m, d, 0, bad).ok());
}

// The lecture's "motion warping with limb IK": move a foot at one frame with IK, warp the
// clip to that key pose; the foot reaches the target at the key frame and the clip stays
// unchanged beyond the ramps.
TEST(MotionWarpRealTest, WarpWithLimbIkOnWalk) {
  const auto files = mg::test::BvhFiles("cmu");
  auto it = std::find_if(files.begin(), files.end(), [](const auto& p) { return p.filename() == "07_01.bvh"; });
  if (it == files.end()) MOGRAPH_DATA_MISSING() << "07_01.bvh not in the data set";
  auto read = ReadBvhFile(*it);
  ASSERT_TRUE(read.ok()) << read.error().message;
  const Motion walk = read->Slice(1, read->num_frames());
  const Skeleton& sk = walk.skeleton();
  const int foot = sk.Find("LeftFoot");  // test joint choice only
  const LimbChain ch = FindLimbChain(sk, foot).value();
  const int kf = 150;
  Pose key = walk.GetPose(kf);
  const Eigen::Vector3d target = ForwardKinematics(walk, kf).positions[foot] + Eigen::Vector3d(0, 2.0, 0);
  ASSERT_TRUE(LimbIk(sk, ch, target, &key).ok());
  auto warped = WarpToKeyframe(walk, kf, key, 30, 30);
  ASSERT_TRUE(warped.ok());
  const double L = sk.CharacteristicLength();
  EXPECT_LT((ForwardKinematics(*warped, kf).positions[foot] - target).norm(), 1e-9 * L);
  for (int f : {0, kf - 30, kf + 30, walk.num_frames() - 1})
    EXPECT_LT((ForwardKinematics(*warped, f).positions[foot] - ForwardKinematics(walk, f).positions[foot]).norm(),
              1e-12 * L);
  // Halfway up the ramp the foot has moved part of the way.
  const double half = (ForwardKinematics(*warped, kf - 15).positions[foot] -
                       ForwardKinematics(walk, kf - 15).positions[foot]).norm();
  EXPECT_GT(half, 0.2);
  EXPECT_LT(half, 2.0);
}

}  // namespace
}  // namespace mg::core
