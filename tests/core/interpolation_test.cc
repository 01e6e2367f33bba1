#include "core/interpolation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <utility>

#include "core/kinematics.h"
#include "core/rotation.h"
#include "core/test_fixtures.h"

namespace mg::core {
namespace {

using test::FiveJointSkeleton;
using test::PoseDiff;
using test::RandomPose;

TEST(InterpolatePoseTest, EndpointsAndMidpoint) {
  SkeletonPtr sk = FiveJointSkeleton();
  std::mt19937 rng(1);
  for (int i = 0; i < 100; ++i) {
    const Pose a = RandomPose(*sk, rng), b = RandomPose(*sk, rng);
    EXPECT_LT(PoseDiff(InterpolatePose(a, b, 0.0), a), 1e-12);
    EXPECT_LT(PoseDiff(InterpolatePose(a, b, 1.0), b), 1e-12);
    const Pose m = InterpolatePose(a, b, 0.5);
    for (size_t j = 0; j < a.rotations.size(); ++j) {
      const double full = AngleBetween(a.rotations[j], b.rotations[j]);
      EXPECT_NEAR(AngleBetween(a.rotations[j], m.rotations[j]), full / 2, 1e-9);
    }
    EXPECT_LT((m.translations[0] - 0.5 * (a.translations[0] + b.translations[0])).norm(), 1e-15);
    // Interpolated postures keep bone lengths (local rotations, not positions, are blended).
    const GlobalPose g = ForwardKinematics(*sk, InterpolatePose(a, b, 0.3));
    EXPECT_NEAR((g.positions[4] - g.positions[3]).norm(), 1.0, 1e-12);
    // Output may alias an input.
    Pose x = a;
    InterpolatePose(x, b, 0.5, &x);
    EXPECT_LT(PoseDiff(x, m), 1e-15);
  }
}

TEST(InterpolatePoseTest, InterpolateFramesMatchesPoses) {
  SkeletonPtr sk = FiveJointSkeleton();
  std::mt19937 rng(2);
  Motion a(sk, 1.0 / 30, 3), b(sk, 1.0 / 30, 2);
  for (int f = 0; f < 3; ++f) a.SetPose(f, RandomPose(*sk, rng));
  for (int f = 0; f < 2; ++f) b.SetPose(f, RandomPose(*sk, rng));
  Pose out;
  InterpolateFrames(a, 2, b, 1, 0.7, &out);
  EXPECT_LT(PoseDiff(out, InterpolatePose(a.GetPose(2), b.GetPose(1), 0.7)), 1e-15);
}

TEST(SampleMotionTest, FramesExactlyBetweenInterpolatedOutsideClamped) {
  SkeletonPtr sk = FiveJointSkeleton();
  std::mt19937 rng(3);
  const double ft = 1.0 / 120;
  Motion m(sk, ft, 6);
  for (int f = 0; f < 6; ++f) m.SetPose(f, RandomPose(*sk, rng));
  for (int f = 0; f < 6; ++f) EXPECT_EQ(PoseDiff(SampleMotion(m, f * ft), m.GetPose(f)), 0.0) << f;
  for (int f = 0; f < 5; ++f) {
    const Pose expected = InterpolatePose(m.GetPose(f), m.GetPose(f + 1), 0.25);
    EXPECT_LT(PoseDiff(SampleMotion(m, (f + 0.25) * ft), expected), 1e-9) << f;
  }
  EXPECT_EQ(PoseDiff(SampleMotion(m, -1.0), m.GetPose(0)), 0.0);
  EXPECT_EQ(PoseDiff(SampleMotion(m, 100.0), m.GetPose(5)), 0.0);
  EXPECT_EQ(PoseDiff(SampleMotion(m, std::nan("")), m.GetPose(0)), 0.0);
  // The allocation-free form writes the same values.
  Motion out(sk, ft, 2);
  SampleMotionInto(m, 2.6 * ft, &out, 1);
  EXPECT_LT(PoseDiff(out.GetPose(1), SampleMotion(m, 2.6 * ft)), 1e-15);
  // A one-frame clip is constant.
  Motion one = m.Slice(2, 3);
  EXPECT_EQ(PoseDiff(SampleMotion(one, 0.5), m.GetPose(2)), 0.0);
  // Slicing a clip no longer needed cuts it in place: the same frames as a copy,
  // clamped alike.
  for (const auto& [begin, end] : {std::pair{1, 4}, {0, 6}, {3, 99}, {-2, 2}, {4, 4}}) {
    const Motion copy = m.Slice(begin, end);
    Motion scratch = m;
    const Motion cut = std::move(scratch).Slice(begin, end);
    ASSERT_EQ(cut.num_frames(), copy.num_frames()) << begin << " " << end;
    for (int f = 0; f < copy.num_frames(); ++f) EXPECT_EQ(PoseDiff(cut.GetPose(f), copy.GetPose(f)), 0.0);
    EXPECT_EQ(cut.skeleton_ptr(), m.skeleton_ptr());
    EXPECT_EQ(cut.frame_time(), m.frame_time());
  }
}

}  // namespace
}  // namespace mg::core
