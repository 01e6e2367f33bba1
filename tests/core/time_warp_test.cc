#include "core/time_warp.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>
#include <vector>

#include "core/bvh_reader.h"
#include "core/interpolation.h"
#include "core/kinematics.h"
#include "core/rotation.h"
#include "core/test_fixtures.h"
#include "test_data.h"

namespace mg::core {
namespace {

using test::FourJointSkeleton;
using test::PoseDiff;

// Analytic motion: every joint turns at a constant angular velocity about a fixed axis
// and the root moves at constant velocity, so linear interpolation / slerp between
// samples reproduces it exactly and warps can be checked against the formula.
Pose Analytic(const Skeleton& sk, double t) {
  Pose p;
  for (int j = 0; j < sk.num_joints(); ++j) {
    const Eigen::Vector3d axis = Eigen::Vector3d(1.0 + j, -0.5 * j, 0.3).normalized();
    const Eigen::Quaterniond q0(Eigen::AngleAxisd(0.2 * j, Eigen::Vector3d::UnitY()));
    p.rotations.push_back(q0 * Eigen::Quaterniond(Eigen::AngleAxisd((0.5 + j) * t, axis)));
  }
  p.translations.push_back(Eigen::Vector3d(1.5 * t, 3.0, -0.7 * t));
  return p;
}

Motion AnalyticMotion(const SkeletonPtr& sk, double fps, int frames) {
  Motion m(sk, 1.0 / fps, frames);
  for (int f = 0; f < frames; ++f) m.SetPose(f, Analytic(*sk, f / fps));
  return m;
}

// Largest and mean world joint-position difference between two clips of equal length,
// file units.
struct PositionError {
  double max = 0, mean = 0;
};
PositionError PositionErrors(const Motion& a, const Motion& b) {
  const auto pa = GlobalPositions(a), pb = GlobalPositions(b);
  PositionError e;
  for (size_t i = 0; i < pa.size(); ++i) {
    const double d = (pa[i] - pb[i]).norm();
    e.max = std::max(e.max, d);
    e.mean += d / static_cast<double>(pa.size());
  }
  return e;
}

const Result<Motion>& Walk() {
  static const Result<Motion> walk = []() -> Result<Motion> {
    const auto files = mg::test::BvhFiles("cmu");
    auto it = std::find_if(files.begin(), files.end(), [](const auto& p) { return p.filename() == "07_01.bvh"; });
    if (it == files.end()) return MakeError(ErrorCode::kNotFound, "07_01.bvh not in the data set");
    auto m = ReadBvhFile(*it);
    if (!m.ok()) return m;
    return m->Slice(1, m->num_frames());  // frame 0 is the converter's T-pose
  }();
  return walk;
}

#define REQUIRE_WALK()                                                                  \
  const Result<Motion>& walk_ = Walk();                                                 \
  if (!walk_.ok() && walk_.error().code == ErrorCode::kNotFound) MOGRAPH_DATA_MISSING() << walk_.error().message; \
  ASSERT_TRUE(walk_.ok()) << walk_.error().message;                                     \
  const Motion& walk = *walk_

TEST(ResampleTest, AnalyticMotionIsReproducedAtAnyRate) {
  SkeletonPtr sk = FourJointSkeleton();
  const Motion m = AnalyticMotion(sk, 120, 241);  // 2 s
  for (double fps : {30.0, 50.0, 60.0, 97.0, 240.0}) {
    auto r = Resample(m, fps);
    ASSERT_TRUE(r.ok()) << r.error().message;
    EXPECT_DOUBLE_EQ(r->frame_time(), 1.0 / fps);
    EXPECT_NEAR(r->duration(), m.duration(), 0.5 / fps) << fps;
    for (int f = 0; f < r->num_frames(); ++f) {
      const double t = std::min(f / fps, m.duration());
      ASSERT_LT(PoseDiff(r->GetPose(f), Analytic(*sk, t)), 1e-9) << fps << " frame " << f;
    }
  }
}

TEST(ResampleTest, ToThirtyFpsKeepsDurationWithinAFrame) {
  SkeletonPtr sk = FourJointSkeleton();
  for (int frames : {2, 100, 317, 318, 319}) {
    const Motion m = AnalyticMotion(sk, 120, frames);
    auto r = Resample(m, 30);
    ASSERT_TRUE(r.ok());
    EXPECT_LE(std::abs(r->duration() - m.duration()), 1.0 / 30 / 2 + 1e-12) << frames;
    EXPECT_EQ(r->num_frames(), static_cast<int>(std::lround(m.duration() * 30)) + 1);
    EXPECT_EQ(PoseDiff(r->GetPose(0), m.GetPose(0)), 0.0);
  }
}

TEST(ResampleTest, RejectsBadRates) {
  SkeletonPtr sk = FourJointSkeleton();
  const Motion m = AnalyticMotion(sk, 120, 10);
  for (double fps : {0.0, -30.0, std::nan(""), static_cast<double>(INFINITY)}) {
    auto r = Resample(m, fps);
    ASSERT_FALSE(r.ok()) << fps;
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(r.error().message.find("expected a finite frame rate > 0 fps"), std::string::npos) << r.error().message;
  }
  auto huge = Resample(AnalyticMotion(sk, 120, 1201), 1e9);
  ASSERT_FALSE(huge.ok());
  EXPECT_NE(huge.error().message.find("expected at most"), std::string::npos) << huge.error().message;
  auto empty = Resample(Motion(sk, 1.0 / 120, 0), 30);
  ASSERT_FALSE(empty.ok());
  EXPECT_NE(empty.error().message.find("has no frames"), std::string::npos);
}

TEST(TimeWarpTest, DoubleSpeedThenBackOnAnalyticMotion) {
  SkeletonPtr sk = FourJointSkeleton();
  const double ft = 1.0 / 120;
  const Motion m = AnalyticMotion(sk, 120, 241);
  auto fast = TimeWarp(m, [](double t) { return 2 * t; }, ft, 121);  // m2(t) = m1(2t)
  ASSERT_TRUE(fast.ok()) << fast.error().message;
  for (int f = 0; f < fast->num_frames(); ++f) ASSERT_LT(PoseDiff(fast->GetPose(f), Analytic(*sk, 2 * f * ft)), 1e-9);
  auto back = TimeWarp(*fast, [](double t) { return 0.5 * t; }, ft, 241);
  ASSERT_TRUE(back.ok());
  for (int f = 0; f < 241; ++f) ASSERT_LT(PoseDiff(back->GetPose(f), m.GetPose(f)), 1e-9) << f;
}

TEST(TimeWarpTest, SampledMapEqualsCallbackAndNonUniformWarpHoldsEnds) {
  SkeletonPtr sk = FourJointSkeleton();
  const double ft = 1.0 / 120;
  const Motion m = AnalyticMotion(sk, 120, 121);
  // Ease in/out: s(t) = T * smoothstep(t / T), monotone, with a held start and end.
  const double T = m.duration();
  auto s = [T](double t) {
    const double u = std::clamp(t / T, 0.0, 1.0);
    return T * u * u * (3 - 2 * u);
  };
  std::vector<double> samples(121);
  for (int i = 0; i < 121; ++i) samples[i] = s(i * ft);
  auto a = TimeWarp(m, s, ft, 121);
  auto b = TimeWarp(m, samples, ft);
  ASSERT_TRUE(a.ok() && b.ok());
  for (int f = 0; f < 121; ++f) {
    EXPECT_EQ(PoseDiff(a->GetPose(f), b->GetPose(f)), 0.0);
    EXPECT_LT(PoseDiff(a->GetPose(f), Analytic(*sk, s(f * ft))), 1e-9);
  }
  EXPECT_EQ(PoseDiff(a->GetPose(120), m.GetPose(120)), 0.0);
  // Mapped times past the clip are clamped to its last frame.
  auto c = TimeWarp(m, [](double t) { return t + 100; }, ft, 3);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(PoseDiff(c->GetPose(2), m.GetPose(120)), 0.0);
}

TEST(TimeWarpTest, RejectsInvalidMaps) {
  SkeletonPtr sk = FourJointSkeleton();
  const Motion m = AnalyticMotion(sk, 120, 50);
  auto back = TimeWarp(m, [](double t) { return 1.0 - t; }, 1.0 / 120, 10);
  ASSERT_FALSE(back.ok());
  EXPECT_EQ(back.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(back.error().message.find("expected a non-decreasing time map, but output frame 1"), std::string::npos)
      << back.error().message;
  const std::vector<double> dip = {0.0, 0.1, 0.05};
  auto d = TimeWarp(m, dip, 1.0 / 120);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().message.find("output frame 2"), std::string::npos) << d.error().message;
  auto nan = TimeWarp(m, [](double) { return std::nan(""); }, 1.0 / 120, 3);
  ASSERT_FALSE(nan.ok());
  EXPECT_NE(nan.error().message.find("not finite"), std::string::npos);
  auto bad_ft = TimeWarp(m, [](double t) { return t; }, 0.0, 3);
  ASSERT_FALSE(bad_ft.ok());
  EXPECT_NE(bad_ft.error().message.find("expected a finite frame time > 0 s"), std::string::npos);
  auto bad_n = TimeWarp(m, [](double t) { return t; }, 1.0 / 120, 0);
  ASSERT_FALSE(bad_n.ok());
  EXPECT_NE(bad_n.error().message.find("output frames, got 0"), std::string::npos) << bad_n.error().message;
  auto empty = TimeWarp(m, std::vector<double>{}, 1.0 / 120);
  ASSERT_FALSE(empty.ok());
  auto no_fn = TimeWarp(m, std::function<double(double)>(), 1.0 / 120, 3);
  ASSERT_FALSE(no_fn.ok());
}

// Real clip: 120 -> 60 -> 120 fps. Even frames survive exactly; odd frames become the
// slerp of their neighbours, whose error is the clip's own curvature over 1/60 s.
TEST(TimeWarpRealTest, HalfRateAndBackStaysCloseOnWalk) {
  REQUIRE_WALK();
  // An even number of 1/120 s intervals, so that 60 fps lands on the last frame too.
  Motion even_walk = walk.Slice(0, walk.num_frames() % 2 ? walk.num_frames() : walk.num_frames() - 1);
  // The file says .0083333 s; use exactly 1/120 s so that 60 fps samples land on frames.
  even_walk.set_frame_time(1.0 / 120);
  auto half = Resample(even_walk, 60);
  ASSERT_TRUE(half.ok()) << half.error().message;
  EXPECT_NEAR(half->duration(), even_walk.duration(), 0.5 / 60);
  auto back = Resample(*half, even_walk.fps());
  ASSERT_TRUE(back.ok());
  ASSERT_EQ(back->num_frames(), even_walk.num_frames());
  double even = 0;
  for (int f = 0; f < even_walk.num_frames(); f += 2)
    even = std::max(even, PoseDiff(back->GetPose(f), even_walk.GetPose(f)));
  EXPECT_LT(even, 1e-9);
  const double L = walk.skeleton().CharacteristicLength();
  const PositionError err = PositionErrors(*back, even_walk);
  std::cout << "[ measured ] 07_01 120->60->120 fps: joint position error max " << err.max / L << ", mean "
            << err.mean / L << " of body size\n";
  // Tolerances: max 2.5% of body size (a fast hand or toe at 60 Hz), mean 0.2%.
  EXPECT_LT(err.max, 0.025 * L);
  EXPECT_LT(err.mean, 0.002 * L);
}

TEST(TimeWarpRealTest, DoubleSpeedAndBackStaysCloseOnWalk) {
  REQUIRE_WALK();
  const double ft = walk.frame_time();
  const int n = walk.num_frames();
  auto fast = TimeWarp(walk, [](double t) { return 2 * t; }, ft, (n + 1) / 2);
  ASSERT_TRUE(fast.ok());
  auto back = TimeWarp(*fast, [](double t) { return 0.5 * t; }, ft, n);
  ASSERT_TRUE(back.ok());
  const double L = walk.skeleton().CharacteristicLength();
  const PositionError err = PositionErrors(*back, walk);
  std::cout << "[ measured ] 07_01 2x speed and back: joint position error max " << err.max / L << ", mean "
            << err.mean / L << " of body size\n";
  EXPECT_LT(err.max, 0.025 * L);
  EXPECT_LT(err.mean, 0.002 * L);
}

}  // namespace
}  // namespace mg::core
