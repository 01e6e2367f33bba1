#include "core/limb_ik.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>

#include "core/bvh_reader.h"
#include "core/foot_contact.h"
#include "core/kinematics.h"
#include "core/rotation.h"
#include "core/test_fixtures.h"
#include "test_data.h"

namespace mg::core {
namespace {

using test::RandomUnit;
using test::TestJoint;

// CMU-like: zero-length hip joints under the root, a straight right leg in the rest pose,
// a bent left leg, a zero-length neck.
enum { kRoot, kLHip, kLUpLeg, kLLeg, kLFoot, kLToe, kRHip, kRUpLeg, kRLeg, kRFoot, kRToe, kSpine, kNeck, kHead };
SkeletonPtr TestSkeleton() {
  std::vector<Joint> js = {
      TestJoint("root", -1, {0, 0, 0}, true), TestJoint("lhip", 0, {0, 0, 0}),
      TestJoint("lupleg", 1, {1, -0.5, 0.3}), TestJoint("lleg", 2, {0.3, -4, 0.1}),
      TestJoint("lfoot", 3, {0.1, -4.2, -0.2}), TestJoint("ltoe", 4, {0, -0.4, 1.5}),
      TestJoint("rhip", 0, {0, 0, 0}),        TestJoint("rupleg", 6, {-1, -0.5, 0.3}),
      TestJoint("rleg", 7, {0, -4, 0}),       TestJoint("rfoot", 8, {0, -4, 0}),
      TestJoint("rtoe", 9, {0, -0.4, 1.5}),   TestJoint("spine", 0, {0, 2, 0}),
      TestJoint("neck", 11, {0, 0, 0}),       TestJoint("head", 12, {0, 1.5, 0})};
  js[kLToe].end_site = Eigen::Vector3d(0, 0, 1);
  js[kRToe].end_site = Eigen::Vector3d(0, 0, 1);
  js[kHead].end_site = Eigen::Vector3d(0, 1, 0);
  return std::make_shared<const Skeleton>(Skeleton::Create(std::move(js)).value());
}

Pose RandomPose(const Skeleton& sk, std::mt19937& rng, double max_angle = 1.5) {
  std::uniform_real_distribution<double> u(0.0, max_angle);
  Pose p;
  for (int j = 0; j < sk.num_joints(); ++j)
    p.rotations.push_back(Eigen::Quaterniond(Eigen::AngleAxisd(u(rng), RandomUnit(rng))));
  p.translations.push_back(Eigen::Vector3d(0.5, 9, -0.3) + RandomUnit(rng));
  return p;
}

bool InSubtree(const Skeleton& sk, int j, int top) {
  for (int k = j; k >= 0; k = sk.parent(k))
    if (k == top) return true;
  return false;
}

// Plain reference: the lecture's method 2 with full FK after every change.
Pose ReferenceLimbIk(const Skeleton& sk, const LimbChain& ch, const Eigen::Vector3d& t, Pose p) {
  auto set_global = [&](int j, const Eigen::Quaterniond& G) {
    const GlobalPose g = ForwardKinematics(sk, p);
    p.rotations[j] = g.orientations[sk.parent(j)].conjugate() * G;
  };
  GlobalPose g = ForwardKinematics(sk, p);
  const Eigen::Vector3d a = g.positions[ch.a], b = g.positions[ch.b], c = g.positions[ch.c];
  const double l1 = (b - a).norm(), l2 = (c - b).norm();
  const double lt = std::clamp((t - a).norm(), std::abs(l1 - l2), l1 + l2);
  const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
  const double alpha = std::acos(std::clamp((b - a).normalized().dot((c - a).normalized()), -1.0, 1.0));
  const double beta = std::acos(std::clamp((a - b).normalized().dot((c - b).normalized()), -1.0, 1.0));
  const double alpha1 = std::acos(std::clamp((l1 * l1 + lt * lt - l2 * l2) / (2 * l1 * lt), -1.0, 1.0));
  const double beta1 = std::acos(std::clamp((l1 * l1 + l2 * l2 - lt * lt) / (2 * l1 * l2), -1.0, 1.0));
  set_global(ch.a, Eigen::Quaterniond(Eigen::AngleAxisd(alpha - alpha1, n)) * g.orientations[ch.a]);
  g = ForwardKinematics(sk, p);
  set_global(ch.b, Eigen::Quaterniond(Eigen::AngleAxisd(beta - beta1, n)) * g.orientations[ch.b]);
  g = ForwardKinematics(sk, p);
  const Eigen::Quaterniond R2 = Eigen::Quaterniond::FromTwoVectors(g.positions[ch.c] - a, t - a);
  set_global(ch.a, R2 * g.orientations[ch.a]);
  return p;
}

TEST(FindLimbChainTest, WalksUpSkippingZeroLengthBones) {
  SkeletonPtr sk = TestSkeleton();
  auto leg = FindLimbChain(*sk, kLFoot);
  ASSERT_TRUE(leg.ok()) << leg.error().message;
  EXPECT_EQ(leg->a, kLUpLeg);
  EXPECT_EQ(leg->b, kLLeg);
  EXPECT_EQ(leg->c, kLFoot);
  auto toe = FindLimbChain(*sk, kLToe);
  ASSERT_TRUE(toe.ok());
  EXPECT_EQ(toe->a, kLLeg);
  EXPECT_EQ(toe->b, kLFoot);
  // head: b is the zero-length neck (lowest of the coincident neck/spine pair), a the root.
  auto head = FindLimbChain(*sk, kHead);
  ASSERT_TRUE(head.ok());
  EXPECT_EQ(head->b, kNeck);
  EXPECT_EQ(head->a, kRoot);
  // Up leg: one bone to the (coincident) hip/root, nothing above.
  auto up = FindLimbChain(*sk, kLUpLeg);
  ASSERT_FALSE(up.ok());
  EXPECT_EQ(up.error().code, ErrorCode::kNotFound);
  EXPECT_NE(up.error().message.find("'lupleg' has fewer than two"), std::string::npos) << up.error().message;
  auto bad = FindLimbChain(*sk, 99);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
}

TEST(FindLimbChainTest, PrefersCoincidentJointWithRotationChannels) {
  // knee -> knee_twist (zero length) -> foot: knee_twist is the lowest coincident joint;
  // without rotation channels the knee itself is used.
  for (bool twist_rotates : {true, false}) {
    std::vector<Joint> js = {TestJoint("root", -1, {0, 0, 0}, true), TestJoint("up", 0, {1, 0, 0}),
                             TestJoint("knee", 1, {0, -4, 0}),
                             TestJoint("twist", 2, {0, 0, 0}, false, twist_rotates ? "ZYX" : ""),
                             TestJoint("foot", 3, {0, -4, 0})};
    auto sk = Skeleton::Create(std::move(js));
    ASSERT_TRUE(sk.ok());
    auto ch = FindLimbChain(*sk, 4);
    ASSERT_TRUE(ch.ok());
    EXPECT_EQ(ch->b, twist_rotates ? 3 : 2);
    EXPECT_EQ(ch->a, 1);
  }
}

TEST(LimbIkTest, ReachesRandomReachableTargets) {
  SkeletonPtr sk = TestSkeleton();
  std::mt19937 rng(1);
  const LimbChain ch = FindLimbChain(*sk, kLFoot).value();
  double worst = 0;
  for (int i = 0; i < 2000; ++i) {
    Pose p = RandomPose(*sk, rng);
    const Pose before = p;
    const GlobalPose g0 = ForwardKinematics(*sk, p);
    const double l1 = (g0.positions[ch.b] - g0.positions[ch.a]).norm();
    const double l2 = (g0.positions[ch.c] - g0.positions[ch.b]).norm();
    std::uniform_real_distribution<double> r(std::abs(l1 - l2) + 1e-3, l1 + l2 - 1e-3);
    const Eigen::Vector3d target = g0.positions[ch.a] + r(rng) * RandomUnit(rng);
    auto res = LimbIk(*sk, ch, target, &p);
    ASSERT_TRUE(res.ok()) << res.error().message;
    EXPECT_TRUE(res->reachable);
    const GlobalPose g = ForwardKinematics(*sk, p);
    const double err = (g.positions[ch.c] - target).norm();
    worst = std::max(worst, err / l2);
    ASSERT_LT(err, 1e-9 * l2) << i;
    EXPECT_NEAR(res->residual, err, 1e-9 * l2);
    EXPECT_LT((res->end_position - g.positions[ch.c]).norm(), 1e-9 * l2);
    // Bone lengths unchanged; only a's and b's local rotations changed; everything
    // outside a's subtree has the same world transform.
    EXPECT_NEAR((g.positions[ch.b] - g.positions[ch.a]).norm(), l1, 1e-12 * l1);
    for (int j = 0; j < sk->num_joints(); ++j) {
      if (j != ch.a && j != ch.b) {
        ASSERT_EQ(p.rotations[j].coeffs(), before.rotations[j].coeffs()) << j;
      }
      if (!InSubtree(*sk, j, ch.a)) {
        ASSERT_EQ(g.positions[j], g0.positions[j]) << j;
        ASSERT_EQ(g.orientations[j].coeffs(), g0.orientations[j].coeffs()) << j;
      }
    }
  }
  std::cout << "[ measured ] limb IK, 2000 random reachable targets: worst |c - t| = " << worst
            << " x lower bone length\n";
}

TEST(LimbIkTest, MethodOneEqualsPlainMethodTwoReference) {
  SkeletonPtr sk = TestSkeleton();
  std::mt19937 rng(2);
  for (int end : {kLFoot, kRFoot, kLToe}) {
    const LimbChain ch = FindLimbChain(*sk, end).value();
    for (int i = 0; i < 200; ++i) {
      Pose p = RandomPose(*sk, rng);
      const GlobalPose g0 = ForwardKinematics(*sk, p);
      const Eigen::Vector3d target = g0.positions[ch.c] + 1.5 * RandomUnit(rng);
      const Pose ref = ReferenceLimbIk(*sk, ch, target, p);
      ASSERT_TRUE(LimbIk(*sk, ch, target, &p).ok());
      for (int j = 0; j < sk->num_joints(); ++j) EXPECT_LT(AngleBetween(p.rotations[j], ref.rotations[j]), 1e-7) << j;
    }
  }
}

TEST(LimbIkTest, UnreachableTargetsGiveTheClosestPose) {
  SkeletonPtr sk = TestSkeleton();
  std::mt19937 rng(3);
  const LimbChain ch = FindLimbChain(*sk, kLFoot).value();
  for (int i = 0; i < 200; ++i) {
    Pose p = RandomPose(*sk, rng);
    const GlobalPose g0 = ForwardKinematics(*sk, p);
    const Eigen::Vector3d a = g0.positions[ch.a];
    const double l1 = (g0.positions[ch.b] - a).norm(), l2 = (g0.positions[ch.c] - g0.positions[ch.b]).norm();
    const bool far = i % 2 == 0;
    // Too far (fully extended) or too close (folded; here |l1 - l2| ~ 0.19).
    const double dist = far ? (l1 + l2) * (1.0 + 0.5 * (i % 7 + 1)) : std::abs(l1 - l2) * 0.25 * (i % 3 + 1);
    const Eigen::Vector3d dir = RandomUnit(rng);
    const Eigen::Vector3d target = a + dist * dir;
    auto res = LimbIk(*sk, ch, target, &p);
    ASSERT_TRUE(res.ok());
    EXPECT_FALSE(res->reachable);
    const GlobalPose g = ForwardKinematics(*sk, p);
    const Eigen::Vector3d ac = g.positions[ch.c] - a;
    const double expected = far ? dist - (l1 + l2) : std::abs(l1 - l2) - dist;
    EXPECT_NEAR((g.positions[ch.c] - target).norm(), expected, 1e-9 * (l1 + l2)) << i;
    EXPECT_NEAR(res->residual, expected, 1e-9 * (l1 + l2));
    EXPECT_LT(ac.normalized().cross(dir).norm(), 1e-7) << "c not on the line towards the target";
    EXPECT_GT(ac.dot(dir), 0.0);
  }
}

TEST(LimbIkTest, StraightLimbBendsTowardsThePole) {
  SkeletonPtr sk = TestSkeleton();
  const LimbChain ch = FindLimbChain(*sk, kRFoot).value();  // straight in the rest pose
  const Motion rest(sk, 1.0 / 30, 1);
  const GlobalPose g0 = ForwardKinematics(rest, 0);
  const Eigen::Vector3d a = g0.positions[ch.a];
  const Eigen::Vector3d target = a + Eigen::Vector3d(0, -6, 0.5);
  for (const Eigen::Vector3d& pole : {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 0.3, -1)}) {
    Pose p = rest.GetPose(0);
    LimbIkOptions opt;
    opt.pole = pole;
    auto res = LimbIk(*sk, ch, target, &p, opt);
    ASSERT_TRUE(res.ok());
    const GlobalPose g = ForwardKinematics(*sk, p);
    EXPECT_LT((g.positions[ch.c] - target).norm(), 1e-9);
    // The knee sits on the pole's side of the line a-t.
    const Eigen::Vector3d u = (target - a).normalized();
    const Eigen::Vector3d knee = g.positions[ch.b] - a;
    const Eigen::Vector3d knee_perp = knee - knee.dot(u) * u;
    const Eigen::Vector3d pole_perp = pole - pole.dot(Eigen::Vector3d(0, -1, 0)) * Eigen::Vector3d(0, -1, 0);
    EXPECT_GT(knee_perp.normalized().dot(pole_perp.normalized()), 0.9) << pole.transpose();
    EXPECT_NEAR(res->bend_axis_b.norm(), 1.0, 1e-12);
    // Feeding the bend axis back (no pole) reproduces the same solve.
    Pose q = rest.GetPose(0);
    LimbIkOptions prev;
    prev.previous_bend_axis_b = res->bend_axis_b;
    ASSERT_TRUE(LimbIk(*sk, ch, target, &q, prev).ok());
    for (int j = 0; j < sk->num_joints(); ++j) EXPECT_LT(AngleBetween(p.rotations[j], q.rotations[j]), 1e-9);
  }
  // No hint at all: still reaches, with a deterministic bend.
  Pose p = rest.GetPose(0);
  ASSERT_TRUE(LimbIk(*sk, ch, target, &p).ok());
  EXPECT_LT((ForwardKinematics(*sk, p).positions[ch.c] - target).norm(), 1e-9);
  // Straight target along the limb: nothing to bend, stays straight.
  Pose s = rest.GetPose(0);
  ASSERT_TRUE(LimbIk(*sk, ch, a + Eigen::Vector3d(0, -8, 0), &s).ok());
  EXPECT_LT((ForwardKinematics(*sk, s).positions[ch.c] - (a + Eigen::Vector3d(0, -8, 0))).norm(), 1e-9);
}

TEST(LimbIkTest, ZeroLengthLowerBoneStillAims) {
  std::vector<Joint> js = {TestJoint("root", -1, {0, 0, 0}, true), TestJoint("up", 0, {1, 0, 0}),
                           TestJoint("knee", 1, {0, -4, 0}), TestJoint("tip", 2, {0, 0, 0})};
  auto sk = Skeleton::Create(std::move(js)).value();
  const LimbChain ch{1, 2, 3};
  Pose p{{4, Eigen::Quaterniond::Identity()}, {Eigen::Vector3d::Zero()}};
  const Eigen::Vector3d target(3, -2, 1);
  auto res = LimbIk(sk, ch, target, &p);
  ASSERT_TRUE(res.ok());
  const GlobalPose g = ForwardKinematics(sk, p);
  const Eigen::Vector3d a(1, 0, 0);
  EXPECT_NEAR((g.positions[3] - a).norm(), 4.0, 1e-12);
  EXPECT_LT((g.positions[3] - a).normalized().cross((target - a).normalized()).norm(), 1e-12);
  EXPECT_NEAR(res->residual, std::abs((target - a).norm() - 4.0), 1e-12);
}

TEST(LimbIkTest, KeepEndOrientationHoldsTheFootAngle) {
  SkeletonPtr sk = TestSkeleton();
  std::mt19937 rng(4);
  const LimbChain ch = FindLimbChain(*sk, kLFoot).value();
  LimbIkOptions opt;
  opt.keep_end_orientation = true;
  for (int i = 0; i < 100; ++i) {
    Pose p = RandomPose(*sk, rng);
    const GlobalPose g0 = ForwardKinematics(*sk, p);
    const Eigen::Vector3d target = g0.positions[ch.c] + RandomUnit(rng);
    ASSERT_TRUE(LimbIk(*sk, ch, target, &p, opt).ok());
    const GlobalPose g = ForwardKinematics(*sk, p);
    if ((target - g0.positions[ch.a]).norm() < 8.0) {
      EXPECT_LT((g.positions[ch.c] - target).norm(), 1e-9);
    }
    EXPECT_LT(AngleBetween(g.orientations[ch.c], g0.orientations[ch.c]), 1e-9);
    EXPECT_LT(AngleBetween(g.orientations[kLToe], g0.orientations[kLToe]), 1e-9);
  }
}

TEST(LimbIkTest, RejectsInvalidInput) {
  SkeletonPtr sk = TestSkeleton();
  Pose p{std::vector<Eigen::Quaterniond>(sk->num_joints(), Eigen::Quaterniond::Identity()),
         {Eigen::Vector3d::Zero()}};
  auto not_chain = LimbIk(*sk, LimbChain{kLUpLeg, kRLeg, kRFoot}, Eigen::Vector3d(0, -5, 0), &p);
  ASSERT_FALSE(not_chain.ok());
  EXPECT_EQ(not_chain.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(not_chain.error().message.find("expected a chain with 'lupleg' above 'rleg' above 'rfoot'"),
            std::string::npos)
      << not_chain.error().message;
  auto range = LimbIk(*sk, LimbChain{kLUpLeg, kLLeg, 40}, Eigen::Vector3d(0, -5, 0), &p);
  ASSERT_FALSE(range.ok());
  EXPECT_NE(range.error().message.find("out of range"), std::string::npos);
  const LimbChain ch = FindLimbChain(*sk, kLFoot).value();
  auto nan = LimbIk(*sk, ch, Eigen::Vector3d(std::nan(""), 0, 0), &p);
  ASSERT_FALSE(nan.ok());
  EXPECT_NE(nan.error().message.find("target is not finite"), std::string::npos);
  Pose small{{Eigen::Quaterniond::Identity()}, {}};
  auto sizes = LimbIk(*sk, ch, Eigen::Vector3d(0, -5, 0), &small);
  ASSERT_FALSE(sizes.ok());
  EXPECT_NE(sizes.error().message.find("expected a pose with 14 rotations and 1 translations, got 1 and 0"),
            std::string::npos)
      << sizes.error().message;
}

// Real clip: lift each foot 1 unit (~6 cm) and 0.5 forward on a walk, frame by frame,
// passing the bend axis on; every target is reached.
TEST(LimbIkRealTest, LiftsFeetOnWalk) {
  const auto files = mg::test::BvhFiles("cmu");
  auto it = std::find_if(files.begin(), files.end(), [](const auto& p) { return p.filename() == "07_01.bvh"; });
  if (it == files.end()) MOGRAPH_DATA_MISSING() << "07_01.bvh not in the data set";
  auto walk = ReadBvhFile(*it);
  ASSERT_TRUE(walk.ok()) << walk.error().message;
  const Skeleton& sk = walk->skeleton();
  const double L = sk.CharacteristicLength();
  for (const char* foot : {"LeftFoot", "RightFoot"}) {  // names only to pick the test joints
    const int c = sk.Find(foot);
    ASSERT_GE(c, 0);
    auto ch = FindLimbChain(sk, c);
    ASSERT_TRUE(ch.ok()) << ch.error().message;
    EXPECT_EQ(sk.joint(ch->b).name, std::string(foot) == "LeftFoot" ? "LeftLeg" : "RightLeg");
    EXPECT_EQ(sk.joint(ch->a).name, std::string(foot) == "LeftFoot" ? "LeftUpLeg" : "RightUpLeg");
    LimbIkOptions opt;
    opt.pole = Eigen::Vector3d(0, 0, 1);  // knees point forward (+Z) in this rig's rest pose
    for (int f = 1; f < walk->num_frames(); f += 7) {
      const GlobalPose g0 = ForwardKinematics(*walk, f);
      const Eigen::Vector3d target = g0.positions[c] + Eigen::Vector3d(0, 1.0, 0.5);
      Pose p = walk->GetPose(f);
      auto res = LimbIk(sk, *ch, target, &p, opt);
      ASSERT_TRUE(res.ok());
      opt.previous_bend_axis_b = res->bend_axis_b;
      const GlobalPose g = ForwardKinematics(sk, p);
      ASSERT_LT((g.positions[c] - target).norm(), 1e-9 * L) << foot << " frame " << f;
    }
  }
}

// Name-free pipeline on two conversions (different skeletons, units, rotation orders):
// feet by topology -> leg chain by topology -> IK on every 10th frame.
TEST(LimbIkRealTest, FootChainsByTopologyOnTwoSkeletons) {
  int tested = 0;
  for (const char* folder : {"cmu", "cmu_daz"}) {
    const auto files = mg::test::BvhFiles(folder);
    auto it = std::find_if(files.begin(), files.end(), [](const auto& p) { return p.filename() == "07_01.bvh"; });
    if (it == files.end()) continue;
    auto walk = ReadBvhFile(*it);
    ASSERT_TRUE(walk.ok()) << walk.error().message;
    const Skeleton& sk = walk->skeleton();
    const double L = sk.CharacteristicLength();
    auto feet = DetectFootJoints(sk);
    ASSERT_TRUE(feet.ok()) << folder << ": " << feet.error().message;
    for (const Foot& foot : feet->feet) {
      auto ch = FindLimbChain(sk, foot.ankle());
      ASSERT_TRUE(ch.ok()) << ch.error().message;
      LimbIkOptions opt;
      for (int f = 1; f < walk->num_frames(); f += 10) {
        const Eigen::Vector3d target = ForwardKinematics(*walk, f).positions[ch->c] + Eigen::Vector3d(0, 0.04 * L, 0);
        Pose p = walk->GetPose(f);
        auto res = LimbIk(sk, *ch, target, &p, opt);
        ASSERT_TRUE(res.ok());
        opt.previous_bend_axis_b = res->bend_axis_b;
        ASSERT_LT((ForwardKinematics(sk, p).positions[ch->c] - target).norm(), 1e-9 * L)
            << folder << " " << sk.joint(ch->c).name << " frame " << f;
      }
    }
    ++tested;
  }
  if (tested == 0) MOGRAPH_DATA_MISSING() << "no 07_01.bvh in cmu/ or cmu_daz/";
}

}  // namespace
}  // namespace mg::core
