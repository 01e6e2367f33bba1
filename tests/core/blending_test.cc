#include "core/blending.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

#include "core/interpolation.h"
#include "core/rotation.h"
#include "core/stitching.h"
#include "core/test_fixtures.h"

namespace mg::core {
namespace {

using test::FourJointSkeleton;
using test::PoseDiff;

Motion RandomMotion(const SkeletonPtr& sk, int frames, std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Motion m(sk, 1.0 / 120, frames);
  for (int f = 0; f < frames; ++f) {
    for (int j = 0; j < sk->num_joints(); ++j) m.rotation(f, j) = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized();
    m.translation(f, 0) = Eigen::Vector3d(n(rng), n(rng), n(rng));
  }
  return m;
}

TEST(BlendTest, EndpointsAndPerFrameInterpolation) {
  SkeletonPtr sk = FourJointSkeleton();
  std::mt19937 rng(1);
  const Motion m1 = RandomMotion(sk, 11, rng), m2 = RandomMotion(sk, 11, rng);
  auto zero = Blend(m1, m2, [](double) { return 0.0; });
  auto one = Blend(m1, m2, [](double) { return 1.0; });
  auto ramp = Blend(m1, m2, [](double u) { return u; });
  ASSERT_TRUE(zero.ok() && one.ok() && ramp.ok());
  for (int f = 0; f < 11; ++f) {
    EXPECT_EQ(PoseDiff(zero->GetPose(f), m1.GetPose(f)), 0.0);
    EXPECT_EQ(PoseDiff(one->GetPose(f), m2.GetPose(f)), 0.0);
    const double u = f / 10.0;
    EXPECT_LT(PoseDiff(ramp->GetPose(f), InterpolatePose(m1.GetPose(f), m2.GetPose(f), u)), 1e-15);
  }
  // Ramp endpoints are the clips themselves.
  EXPECT_EQ(PoseDiff(ramp->GetPose(0), m1.GetPose(0)), 0.0);
  EXPECT_EQ(PoseDiff(ramp->GetPose(10), m2.GetPose(10)), 0.0);
  const std::vector<double> w = {0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0};
  auto explicit_w = BlendWithWeights(m1, m2, w);
  ASSERT_TRUE(explicit_w.ok());
  for (int f = 0; f < 11; ++f) EXPECT_LT(PoseDiff(explicit_w->GetPose(f), ramp->GetPose(f)), 1e-12);
}

TEST(BlendTest, RejectsMismatchedInput) {
  SkeletonPtr sk = FourJointSkeleton();
  std::mt19937 rng(2);
  const Motion m1 = RandomMotion(sk, 10, rng), m2 = RandomMotion(sk, 9, rng);
  auto r = Blend(m1, m2, [](double u) { return u; });
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("expected equal frame counts, got 10 and 9"), std::string::npos)
      << r.error().message;
  const std::vector<double> w(3, 0.5);
  auto bw = BlendWithWeights(m1, m1, w);
  ASSERT_FALSE(bw.ok());
  EXPECT_NE(bw.error().message.find("expected 10 weights (one per frame), got 3"), std::string::npos);
  auto nan = Blend(m1, m1, [](double) { return std::nan(""); });
  ASSERT_FALSE(nan.ok());
  EXPECT_NE(nan.error().message.find("not finite"), std::string::npos);
  Motion slow = m1;
  slow.set_frame_time(1.0 / 60);
  auto ft = Blend(m1, slow, [](double u) { return u; });
  ASSERT_FALSE(ft.ok());
  EXPECT_NE(ft.error().message.find("expected equal frame times"), std::string::npos);
}

TEST(BlendTransitionTest, KovarWeightsEndOnTheSecondClip) {
  SkeletonPtr sk = FourJointSkeleton();
  std::mt19937 rng(3);
  const int k = 8;
  const Motion a = RandomMotion(sk, k, rng), b = RandomMotion(sk, k, rng);
  auto r = BlendTransition(a, b);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->num_frames(), k);
  const std::vector<double> alpha = KovarAlphaWeights(k);
  ASSERT_EQ(alpha.size(), static_cast<size_t>(k));
  for (int p = 0; p < k; ++p) {
    EXPECT_DOUBLE_EQ(alpha[p], KovarAlpha(p, k));
    if (p > 0) {
      EXPECT_LT(alpha[p], alpha[p - 1]);
    }
    // alpha is the weight of the first clip.
    EXPECT_LT(PoseDiff(r->GetPose(p), InterpolatePose(a.GetPose(p), b.GetPose(p), 1.0 - alpha[p])), 1e-12);
  }
  EXPECT_EQ(PoseDiff(r->GetPose(k - 1), b.GetPose(k - 1)), 0.0);
  // Custom weights: all ones keep the first clip.
  const std::vector<double> ones(k, 1.0);
  auto keep = BlendTransition(a, b, ones);
  ASSERT_TRUE(keep.ok());
  for (int p = 0; p < k; ++p) EXPECT_EQ(PoseDiff(keep->GetPose(p), a.GetPose(p)), 0.0);
  auto bad = BlendTransition(a, b, std::vector<double>(3, 0.5));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("expected 8 weights, got 3"), std::string::npos) << bad.error().message;
  EXPECT_TRUE(KovarAlphaWeights(0).empty());
}

}  // namespace
}  // namespace mg::core
