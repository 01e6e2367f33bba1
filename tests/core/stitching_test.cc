#include "core/stitching.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>

#include "core/bvh_reader.h"
#include "core/kinematics.h"
#include "core/posture.h"
#include "core/rotation.h"
#include "core/test_fixtures.h"
#include "test_data.h"

namespace mg::core {
namespace {

using test::FourJointSkeleton;
using test::TestJoint;

// Smooth motion: joint j turns about its own axis at rate w_j starting at phase0.
Motion SmoothMotion(const SkeletonPtr& sk, int frames, double phase0, double rate, Eigen::Vector3d root0) {
  Motion m(sk, 1.0 / 120, frames);
  for (int f = 0; f < frames; ++f) {
    const double t = f / 120.0;
    for (int j = 0; j < sk->num_joints(); ++j) {
      const Eigen::Vector3d axis = Eigen::Vector3d(0.3 + j, 1.0, -0.2 * j).normalized();
      m.rotation(f, j) = Eigen::Quaterniond(Eigen::AngleAxisd(phase0 + j * 0.3 + rate * t, axis));
    }
    m.translation(f, 0) = root0 + Eigen::Vector3d(0, 0, 1.2 * t);
  }
  return m;
}

// Largest per-joint rotation change (rad) or root translation change between frames.
double Step(const Motion& m, int f0, int f1) {
  double d = (m.translation(f0, 0) - m.translation(f1, 0)).norm();
  for (int j = 0; j < m.num_joints(); ++j) d = std::max(d, AngleBetween(m.rotation(f0, j), m.rotation(f1, j)));
  return d;
}

TEST(TransitionFunctionTest, ShapesAndKovarAlpha) {
  EXPECT_EQ(TransitionLinear(0), 1.0);
  EXPECT_EQ(TransitionLinear(1), 0.0);
  EXPECT_DOUBLE_EQ(TransitionLinear(0.25), 0.75);
  EXPECT_EQ(TransitionSmoothstep(0), 1.0);
  EXPECT_EQ(TransitionSmoothstep(1), 0.0);
  EXPECT_DOUBLE_EQ(TransitionSmoothstep(0.5), 0.5);
  EXPECT_EQ(TransitionSmoothstep(-3), 1.0);  // clamped
  EXPECT_EQ(TransitionSmoothstep(7), 0.0);
  // Zero slope at both ends (C1 joins), monotone in between.
  EXPECT_NEAR((TransitionSmoothstep(1e-4) - 1.0) / 1e-4, 0.0, 1e-3);
  EXPECT_NEAR(TransitionSmoothstep(1 - 1e-4) / 1e-4, 0.0, 1e-3);
  for (double u = 0; u < 1; u += 0.01) EXPECT_GE(TransitionSmoothstep(u), TransitionSmoothstep(u + 0.01));
  // Kovar 2002: alpha(p) = 2((p+1)/k)^3 - 3((p+1)/k)^2 + 1.
  const int k = 10;
  for (int p = 0; p < k; ++p) {
    const double x = (p + 1.0) / k;
    EXPECT_NEAR(KovarAlpha(p, k), 2 * x * x * x - 3 * x * x + 1, 1e-15);
  }
  EXPECT_EQ(KovarAlpha(k - 1, k), 0.0);
  EXPECT_NEAR(KovarAlpha(-1, k), 1.0, 1e-15);
  EXPECT_GT(KovarAlpha(0, k), 0.95);
}

TEST(StitchTest, RemovesTheSeamJumpAndReturnsToTheSecondClip) {
  SkeletonPtr sk = FourJointSkeleton();
  const Motion m1 = SmoothMotion(sk, 60, 0.0, 2.0, {0, 3, 0});
  const Motion m2 = SmoothMotion(sk, 80, 1.5, 2.0, {2, 3, 5});  // different posture and place
  const double tr = 0.25;                                        // 30 frames
  auto r = Stitch(m1, m2, tr);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->num_frames(), 60 + 80 - 1);
  // m1 unchanged.
  for (int f = 0; f < 60; ++f) {
    ASSERT_EQ(r->GetPose(f).rotations, m1.GetPose(f).rotations);
    ASSERT_EQ(r->GetPose(f).translations, m1.GetPose(f).translations);
  }
  // Each step through the transition is the clip's own step plus the change of the
  // weighted difference: |s(u_f) - s(u_f+1)| * |d| <= 1.5 / 30 * |d| for smoothstep over
  // 30 frames (|d|: largest root displacement or joint angle of the difference).
  const double own = std::max(Step(m1, 58, 59), Step(m2, 0, 1));
  const PoseDelta d = Subtract(m1.GetPose(59), m2.GetPose(0));
  double dmax = d.translations[0].norm();
  for (const auto& q : d.rotations) dmax = std::max(dmax, AngleBetween(q, Eigen::Quaterniond::Identity()));
  ASSERT_GT(dmax, 1.0);  // a real jump to remove
  for (int f = 59; f < r->num_frames() - 1; ++f) {
    const double t0 = (f - 59) / 120.0, t1 = (f - 58) / 120.0;
    const double dw = TransitionSmoothstep(t0 / tr) - TransitionSmoothstep(t1 / tr);
    EXPECT_LE(Step(*r, f, f + 1), own + dw * dmax + 1e-9) << f;
    EXPECT_LE(Step(*r, f, f + 1), own + 1.5 / 30 * dmax + 1e-9) << f;
  }
  // At the seam the weight barely moves (zero slope at u = 0): the seam is as smooth as the clips.
  EXPECT_LT(Step(*r, 59, 60), own + 0.01 * dmax);
  // After the transition the result is m2 exactly (shifted by n1 - 1 frames).
  for (int f2 = 30; f2 < 80; ++f2) {
    ASSERT_EQ(r->GetPose(59 + f2).rotations, m2.GetPose(f2).rotations) << f2;
    ASSERT_EQ(r->GetPose(59 + f2).translations, m2.GetPose(f2).translations) << f2;
  }
  // Without a transition the jump stays.
  auto hard = Stitch(m1, m2, 0.0);
  ASSERT_TRUE(hard.ok());
  EXPECT_GT(Step(*hard, 59, 60), 10 * own);
}

TEST(StitchTest, SeamPoseIsTheFirstClipsLastPose) {
  // m2'(0) = m2(0) + 1 * (m1(T1) - m2(0)) = m1(T1): check through the posture algebra and
  // that the first appended frame is m2(1) + s(ft / Tr) d.
  SkeletonPtr sk = FourJointSkeleton();
  const Motion m1 = SmoothMotion(sk, 10, 0.0, 1.0, {0, 3, 0});
  const Motion m2 = SmoothMotion(sk, 10, 2.0, -1.0, {4, 3, 1});
  const PoseDelta d = Subtract(m1.GetPose(9), m2.GetPose(0));
  const Pose seam = Add(m2.GetPose(0), d);
  for (int j = 0; j < sk->num_joints(); ++j) EXPECT_LT(AngleBetween(seam.rotations[j], m1.rotation(9, j)), 1e-12);
  const double tr = 0.05;
  auto r = Stitch(m1, m2, tr, TransitionLinear);
  ASSERT_TRUE(r.ok());
  const Pose expected = Add(m2.GetPose(1), Scale(TransitionLinear((1.0 / 120) / tr), d));
  for (int j = 0; j < sk->num_joints(); ++j)
    EXPECT_LT(AngleBetween(r->rotation(10, j), expected.rotations[j]), 1e-12);
  EXPECT_LT((r->translation(10, 0) - expected.translations[0]).norm(), 1e-12);
}

TEST(StitchTest, AppendStitchedChainsAndStartsFromEmpty) {
  SkeletonPtr sk = FourJointSkeleton();
  const Motion a = SmoothMotion(sk, 20, 0.0, 1.0, {0, 3, 0});
  const Motion b = SmoothMotion(sk, 20, 1.0, 1.0, {1, 3, 0});
  Motion out;
  ASSERT_TRUE(AppendStitched(&out, a, 0.1).ok());
  EXPECT_EQ(out.num_frames(), 20);
  ASSERT_TRUE(AppendStitched(&out, b, 0.1).ok());
  ASSERT_TRUE(AppendStitched(&out, a, 0.1).ok());
  EXPECT_EQ(out.num_frames(), 20 + 19 + 19);
  auto s = Stitch(a, b, 0.1);
  ASSERT_TRUE(s.ok());
  for (int f = 0; f < 39; ++f) ASSERT_EQ(out.GetPose(f).rotations, s->GetPose(f).rotations);
}

TEST(StitchTest, RejectsInvalidInput) {
  SkeletonPtr sk = FourJointSkeleton();
  const Motion a = SmoothMotion(sk, 20, 0.0, 1.0, {0, 3, 0});
  Motion slow = a;
  slow.set_frame_time(1.0 / 30);
  auto r = Stitch(a, slow, 0.1);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("expected equal frame times"), std::string::npos) << r.error().message;
  auto neg = Stitch(a, a, -1);
  ASSERT_FALSE(neg.ok());
  EXPECT_NE(neg.error().message.find("expected a finite transition duration >= 0 s"), std::string::npos);
  auto empty = Stitch(a, Motion(sk, 1.0 / 120, 0), 0.1);
  ASSERT_FALSE(empty.ok());
  EXPECT_NE(empty.error().message.find("has no frames"), std::string::npos);
  std::vector<Joint> js = {TestJoint("root", -1, {0, 0, 0}, true)};
  auto other = std::make_shared<const Skeleton>(Skeleton::Create(std::move(js)).value());
  Motion out = a;
  Status st = AppendStitched(&out, Motion(other, 1.0 / 120, 5), 0.1);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().message.find("different skeleton layouts"), std::string::npos);
  EXPECT_EQ(out.num_frames(), 20);  // unchanged on error
  auto no_fn = Stitch(a, a, 0.1, TransitionFunction());
  ASSERT_FALSE(no_fn.ok());
}

// Real clip: stitch the first half of a walk to a later part of the same walk, aligned
// only through the stitch itself (same room, so the root offset is a few steps).
TEST(StitchRealTest, WalkSeamIsSmooth) {
  const auto files = mg::test::BvhFiles("cmu");
  auto it = std::find_if(files.begin(), files.end(), [](const auto& p) { return p.filename() == "07_01.bvh"; });
  if (it == files.end()) MOGRAPH_DATA_MISSING() << "07_01.bvh not in the data set";
  auto walk = ReadBvhFile(*it);
  ASSERT_TRUE(walk.ok()) << walk.error().message;
  const Motion m1 = walk->Slice(1, 150), m2 = walk->Slice(200, walk->num_frames());
  auto r = Stitch(m1, m2, 0.3);
  ASSERT_TRUE(r.ok()) << r.error().message;
  const auto pos = GlobalPositions(*r);
  const int nj = r->num_joints();
  auto max_step = [&](int f) {
    double d = 0;
    for (int j = 0; j < nj; ++j) d = std::max(d, (pos[(f + 1) * nj + j] - pos[f * nj + j]).norm());
    return d;
  };
  double typical = 0;
  for (int f = 0; f + 1 < m1.num_frames() - 1; ++f) typical = std::max(typical, max_step(f));
  const int seam = m1.num_frames() - 1;
  EXPECT_LT(max_step(seam), 1.5 * typical) << "seam step " << max_step(seam) << " vs largest in m1 " << typical;
  for (int f = seam; f < seam + 36; ++f) EXPECT_LT(max_step(f), 2.0 * typical) << f;
}

}  // namespace
}  // namespace mg::core
