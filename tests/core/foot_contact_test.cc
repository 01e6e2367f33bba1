#include "core/foot_contact.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <map>
#include <memory>
#include <string>

#include "core/bvh_reader.h"
#include "core/test_fixtures.h"
#include "core/time_warp.h"
#include "test_data.h"

namespace mg::core {
namespace {

using test::MakeSkeleton;
using test::TestJoint;

// Names are deliberately meaningless: detection must not use them.
enum { kRoot, kQ1, kQ2, kQ3, kQ4, kQ5, kW1, kW2, kW3, kW4, kW5, kS1, kS2, kS3, kA1, kA2, kB1, kB2 };
SkeletonPtr Biped(double scale = 1.0) {
  auto S = [scale](double x, double y, double z) -> Eigen::Vector3d { return Eigen::Vector3d(x, y, z) * scale; };
  std::vector<Joint> js = {
      TestJoint("r", -1, S(0, 0, 0), true),    TestJoint("q1", 0, S(0, 0, 0)),        TestJoint("q2", 1, S(1, -0.5, 0)),
      TestJoint("q3", 2, S(0, -4, 0)),         TestJoint("q4", 3, S(0, -4, 0)),       TestJoint("q5", 4, S(0, -0.45, 1.5)),
      TestJoint("w1", 0, S(0, 0, 0)),          TestJoint("w2", 6, S(-1, -0.5, 0)),    TestJoint("w3", 7, S(0, -4, 0)),
      TestJoint("w4", 8, S(0, -4, 0)),         TestJoint("w5", 9, S(0, -0.45, 1.5)),  TestJoint("s1", 0, S(0, 2, 0)),
      TestJoint("s2", 11, S(0, 2, 0)),         TestJoint("s3", 12, S(0, 1.5, 0)),     TestJoint("a1", 12, S(2, 0, 0)),
      TestJoint("a2", 14, S(4, 0, 0)),         TestJoint("b1", 12, S(-2, 0, 0)),      TestJoint("b2", 16, S(-4, 0, 0))};
  js[kQ5].end_site = S(0, 0, 1);
  js[kW5].end_site = S(0, 0, 1);
  js[kS3].end_site = S(0, 1, 0);
  return MakeSkeleton(std::move(js));
}

TEST(DetectFootJointsTest, FindsAnklesAndToesByTopology) {
  SkeletonPtr sk = Biped();
  auto feet = DetectFootJoints(*sk);
  ASSERT_TRUE(feet.ok()) << feet.error().message;
  EXPECT_EQ(feet->feet[0].leg_root, kQ1);
  EXPECT_EQ(feet->feet[1].leg_root, kW1);
  EXPECT_EQ(feet->feet[0].joints, (std::vector<int>{kQ4, kQ5}));
  EXPECT_EQ(feet->feet[1].joints, (std::vector<int>{kW4, kW5}));
  EXPECT_TRUE(feet->feet[0].toe_end_site);
  EXPECT_EQ(feet->feet[0].ankle(), kQ4);
  EXPECT_EQ(feet->feet[1].toe(), kW5);
}

TEST(DetectFootJointsTest, LegsBelowAPelvisJointAndArmsHangingLow) {
  // root -> pelvis -> two legs; spine with arms hanging down to hip height: the arms must
  // not be taken for legs, the branch is the pelvis, and a foot without toe joint uses
  // its End Site.
  std::vector<Joint> js = {
      TestJoint("r", -1, {0, 0, 0}, true), TestJoint("p", 0, {0, -0.5, 0}), TestJoint("l1", 1, {1, -0.2, 0}),
      TestJoint("l2", 2, {0, -4, 0}),      TestJoint("l3", 3, {0, -4, 0}),  TestJoint("m1", 1, {-1, -0.2, 0}),
      TestJoint("m2", 5, {0, -4, 0}),      TestJoint("m3", 6, {0, -4, 0}),  TestJoint("s", 0, {0, 3, 0}),
      TestJoint("a1", 8, {2, 0, 0}),       TestJoint("a2", 9, {0, -3, 0}),  TestJoint("b1", 8, {-2, 0, 0}),
      TestJoint("b2", 11, {0, -3, 0})};
  js[4].end_site = Eigen::Vector3d(0, -0.4, 1.2);
  js[7].end_site = Eigen::Vector3d(0, -0.4, 1.2);
  js[10].end_site = Eigen::Vector3d(0, -0.5, 0);
  js[12].end_site = Eigen::Vector3d(0, -0.5, 0);
  auto sk = Skeleton::Create(std::move(js));
  ASSERT_TRUE(sk.ok());
  auto feet = DetectFootJoints(*sk);
  ASSERT_TRUE(feet.ok()) << feet.error().message;
  EXPECT_EQ(feet->feet[0].leg_root, 2);
  EXPECT_EQ(feet->feet[1].leg_root, 5);
  EXPECT_EQ(feet->feet[0].joints, std::vector<int>{4});
  EXPECT_TRUE(feet->feet[0].toe_end_site);
}

TEST(DetectFootJointsTest, RejectsSkeletonsWithoutTwoLegs) {
  std::vector<Joint> js = {TestJoint("r", -1, {0, 0, 0}, true), TestJoint("a", 0, {0, -4, 0}),
                           TestJoint("b", 1, {0, -4, 0})};
  auto sk = Skeleton::Create(std::move(js));
  auto feet = DetectFootJoints(*sk);
  ASSERT_FALSE(feet.ok());
  EXPECT_EQ(feet.error().code, ErrorCode::kNotFound);
  EXPECT_NE(feet.error().message.find("expected legs"), std::string::npos);
}

TEST(DetectContactsTest, SyntheticStanceAndSwing) {
  SkeletonPtr sk = Biped();
  auto feet = DetectFootJoints(*sk).value();
  const double fps = 120;
  const int n = 120;
  Motion m(sk, 1.0 / fps, n);
  // Lift foot q during [40, 80) by bending at its hip: a rotation of q2 about X raises and
  // moves the foot quickly; elsewhere the pose is the (standing) rest pose.
  for (int f = 0; f < n; ++f) {
    m.translation(f, 0) = Eigen::Vector3d(0, 8.95, 0);
    if (f >= 40 && f < 80) {
      const double phase = (f - 40) / 40.0;  // 0..1
      const double angle = 0.6 * std::sin(3.14159265358979 * phase);
      m.rotation(f, kQ2) = Eigen::Quaterniond(Eigen::AngleAxisd(-angle, Eigen::Vector3d::UnitX()));
    }
  }
  auto c = DetectContacts(m, feet);
  ASSERT_TRUE(c.ok()) << c.error().message;
  ASSERT_EQ(c->num_frames, n);
  for (int f = 0; f < n; ++f) EXPECT_EQ(c->contact[1][f], 1) << "standing foot, frame " << f;
  // Stance before and after, swing in the middle (a few frames of slack at lift-off and
  // touch-down, where the foot is still low and slow).
  for (int f = 0; f < 36; ++f) EXPECT_EQ(c->contact[0][f], 1) << f;
  for (int f = 46; f < 74; ++f) EXPECT_EQ(c->contact[0][f], 0) << f;
  for (int f = 84; f < n; ++f) EXPECT_EQ(c->contact[0][f], 1) << f;
  EXPECT_NEAR(c->floor_height[1], 0.0, 1e-9);  // rest pose: the toe End Site is the lowest point, at y = 0
  EXPECT_GT(c->ContactShare(0), 0.6);
  EXPECT_LT(c->ContactShare(0), 0.8);
  EXPECT_EQ(c->ContactShare(1), 1.0);

  // Same motion in other units (x100) gives the same contacts: thresholds are relative.
  SkeletonPtr big = Biped(100.0);
  Motion mb(big, 1.0 / fps, n);
  for (int f = 0; f < n; ++f) {
    mb.translation(f, 0) = m.translation(f, 0) * 100.0;
    for (int j = 0; j < big->num_joints(); ++j) mb.rotation(f, j) = m.rotation(f, j);
  }
  auto cb = DetectContacts(mb, DetectFootJoints(*big).value());
  ASSERT_TRUE(cb.ok());
  EXPECT_EQ(cb->contact[0], c->contact[0]);
  EXPECT_EQ(cb->contact[1], c->contact[1]);
}

TEST(DetectContactsTest, MinPhaseRemovesFlicker) {
  SkeletonPtr sk = Biped();
  auto feet = DetectFootJoints(*sk).value();
  Motion m(sk, 1.0 / 120, 60);
  // Foot q planted, except a 2-frame lift (a glitch) at frames 20-21.
  for (int f = 0; f < 60; ++f) {
    m.translation(f, 0) = Eigen::Vector3d(0, 8.95, 0);
    if (f == 20 || f == 21) m.rotation(f, kQ2) = Eigen::Quaterniond(Eigen::AngleAxisd(-0.5, Eigen::Vector3d::UnitX()));
  }
  ContactOptions raw;
  raw.min_phase_s = 0;
  auto c_raw = DetectContacts(m, feet, raw);
  ASSERT_TRUE(c_raw.ok());
  EXPECT_EQ(c_raw->contact[0][20], 0);
  auto c = DetectContacts(m, feet);  // default 0.05 s = 6 frames
  ASSERT_TRUE(c.ok());
  for (int f = 0; f < 60; ++f) EXPECT_EQ(c->contact[0][f], 1) << f;
}

TEST(DetectContactsTest, RejectsInvalidInput) {
  SkeletonPtr sk = Biped();
  auto feet = DetectFootJoints(*sk).value();
  Motion m(sk, 1.0 / 120, 10);
  ContactOptions bad;
  bad.hysteresis = 0.5;
  auto r = DetectContacts(m, feet, bad);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("hysteresis >= 1"), std::string::npos);
  ContactOptions q;
  q.floor_quantile = 1.5;
  ASSERT_FALSE(DetectContacts(m, feet, q).ok());
  FootJoints wrong = feet;
  wrong.feet[1].joints = {99};
  auto w = DetectContacts(m, wrong);
  ASSERT_FALSE(w.ok());
  EXPECT_NE(w.error().message.find("foot joint 99 out of range (0..17)"), std::string::npos) << w.error().message;
  auto e = DetectContacts(Motion(sk, 1.0 / 120, 0), feet);
  ASSERT_FALSE(e.ok());
}

// Runs of 1s in a flag sequence.
int ContactRuns(const std::vector<uint8_t>& c) {
  int runs = 0;
  for (size_t i = 0; i < c.size(); ++i)
    if (c[i] && (i == 0 || !c[i - 1])) ++runs;
  return runs;
}

struct Clip {
  Result<Motion> motion = MakeError(ErrorCode::kNotFound, "not loaded");
};

// Walks from two conversions (different skeletons, names, units, rotation orders).
const Result<Motion>& LoadWalk(const std::string& folder, const std::string& file, bool drop_first) {
  static std::map<std::string, Clip> cache;
  Clip& c = cache[folder + "/" + file];
  if (!c.motion.ok() && c.motion.error().message == "not loaded") {
    const auto files = mg::test::BvhFiles(folder);
    auto it = std::find_if(files.begin(), files.end(), [&](const auto& p) { return p.filename() == file; });
    if (it == files.end()) {
      c.motion = MakeError(ErrorCode::kNotFound, folder + "/" + file + " not in the data set");
    } else {
      auto m = ReadBvhFile(*it);
      c.motion = m.ok() && drop_first ? Result<Motion>(m->Slice(1, m->num_frames())) : m;
    }
  }
  return c.motion;
}

void CheckWalkContacts(const Motion& walk, const std::string& label) {
  auto feet = DetectFootJoints(walk.skeleton());
  ASSERT_TRUE(feet.ok()) << feet.error().message;
  for (const Foot& f : feet->feet) {
    std::string names;
    for (int j : f.joints) names += walk.skeleton().joint(j).name + " ";
    std::cout << "[ measured ] " << label << " foot: " << names << (f.toe_end_site ? "+ End Site" : "") << "\n";
  }
  auto c = DetectContacts(walk, *feet);
  ASSERT_TRUE(c.ok()) << c.error().message;
  int both_air = 0;
  for (int f = 0; f < c->num_frames; ++f) both_air += !c->contact[0][f] && !c->contact[1][f];
  for (int k = 0; k < 2; ++k) {
    std::cout << "[ measured ] " << label << " foot " << k << ": contact share " << c->ContactShare(k) << ", "
              << ContactRuns(c->contact[k]) << " contact phases\n";
    EXPECT_GE(c->ContactShare(k), 0.3) << label;
    EXPECT_LE(c->ContactShare(k), 0.8) << label;
    EXPECT_GE(ContactRuns(c->contact[k]), 2) << label << ": expected alternating stance phases";
  }
  std::cout << "[ measured ] " << label << ": frames with both feet in the air " << both_air << " of "
            << c->num_frames << "\n";
  // Walking always has a foot on the ground (allow a few frames at threshold edges).
  EXPECT_LT(both_air, 0.05 * c->num_frames) << label;
  // The feet alternate: each foot's swing overlaps the other foot's stance.
  int swing_left_stance_right = 0, swing_right_stance_left = 0;
  for (int f = 0; f < c->num_frames; ++f) {
    swing_left_stance_right += !c->contact[0][f] && c->contact[1][f];
    swing_right_stance_left += c->contact[0][f] && !c->contact[1][f];
  }
  EXPECT_GT(swing_left_stance_right, 0.1 * c->num_frames) << label;
  EXPECT_GT(swing_right_stance_left, 0.1 * c->num_frames) << label;
}

TEST(DetectContactsRealTest, CmuWalk) {
  const Result<Motion>& walk = LoadWalk("cmu", "07_01.bvh", true);  // frame 0 is the T-pose
  if (!walk.ok() && walk.error().code == ErrorCode::kNotFound) MOGRAPH_DATA_MISSING() << walk.error().message;
  ASSERT_TRUE(walk.ok()) << walk.error().message;
  CheckWalkContacts(*walk, "cmu/07_01");
  // Frame-rate independence: the same walk at 30 fps gives nearly the same contact share.
  auto slow = Resample(*walk, 30);
  ASSERT_TRUE(slow.ok());
  auto feet = DetectFootJoints(walk->skeleton()).value();
  auto c120 = DetectContacts(*walk, feet).value();
  auto c30 = DetectContacts(*slow, feet).value();
  for (int k = 0; k < 2; ++k) EXPECT_NEAR(c30.ContactShare(k), c120.ContactShare(k), 0.08) << k;
}

TEST(DetectContactsRealTest, DazWalkOtherSkeletonAndUnits) {
  const Result<Motion>& walk = LoadWalk("cmu_daz", "07_01.bvh", false);
  if (!walk.ok() && walk.error().code == ErrorCode::kNotFound) MOGRAPH_DATA_MISSING() << walk.error().message;
  ASSERT_TRUE(walk.ok()) << walk.error().message;
  CheckWalkContacts(*walk, "cmu_daz/07_01");
}

}  // namespace
}  // namespace mg::core
