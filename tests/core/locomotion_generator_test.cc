#include "core/locomotion_generator.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>

#include "core/bvh_reader.h"
#include "core/bvh_writer.h"
#include "core/hygiene.h"
#include "core/kinematics.h"
#include "core/rotation.h"
#include "core/travel.h"

namespace mg::core {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

const std::vector<Motion>& Set() {
  static const std::vector<Motion>* set = new std::vector<Motion>(GenerateLocomotionSet());
  return *set;
}

const Motion& Clip(const std::string& name) {
  for (const Motion& m : Set())
    if (m.name() == name) return m;
  ADD_FAILURE() << "no clip " << name;
  return Set().front();
}

// Per frame and foot (0 left, 1 right): is the foot planted? Judged from the
// kinematics alone: the toe joint within 0.5 cm of the floor and the ankle moving
// horizontally slower than 5 cm/s.
std::vector<std::array<bool, 2>> Contacts(const Motion& m) {
  const Skeleton& sk = m.skeleton();
  const int ankle[2] = {sk.Find("LeftFoot"), sk.Find("RightFoot")};
  const int toe[2] = {sk.Find("LeftToe"), sk.Find("RightToe")};
  const std::vector<Eigen::Vector3d> p = GlobalPositions(m);
  const int nj = m.num_joints();
  std::vector<std::array<bool, 2>> out(m.num_frames());
  for (int f = 0; f < m.num_frames(); ++f)
    for (int k = 0; k < 2; ++k) {
      const int g = f == 0 ? 1 : f;
      Eigen::Vector3d v = p[g * nj + ankle[k]] - p[(g - 1) * nj + ankle[k]];
      v.y() = 0;
      out[f][k] = p[f * nj + toe[k]].y() < 0.5 && v.norm() / m.frame_time() < 5.0;
    }
  return out;
}

TEST(LocomotionGeneratorTest, ListsTheExpectedClips) {
  std::vector<std::string> names;
  for (const Motion& m : Set()) names.push_back(m.name());
  EXPECT_EQ(names, (std::vector<std::string>{"walk_straight", "walk_left_15", "walk_right_15", "walk_left_30",
                                             "walk_right_30", "walk_left_60", "walk_right_60", "walk_start_stop"}));
  for (const Motion& m : Set()) {
    EXPECT_DOUBLE_EQ(m.fps(), 30.0) << m.name();
    EXPECT_GE(m.duration(), 3.0) << m.name();
    EXPECT_LE(m.duration(), 5.0) << m.name();
    EXPECT_EQ(m.skeleton_ptr(), LocomotionSkeleton()) << m.name();
  }
  const Skeleton& sk = *LocomotionSkeleton();
  EXPECT_EQ(sk.num_joints(), 21);
  EXPECT_EQ(sk.translated_joints(), std::vector<int>{0});
  EXPECT_EQ(sk.joint(0).name, "Hips");
  // Centimetres: the rest pose is a T-pose about 1.75 m tall and wide.
  EXPECT_NEAR(sk.CharacteristicLength(), 176.0, 1.0);
}

TEST(LocomotionGeneratorTest, IsDeterministic) {
  const std::vector<Motion> again = GenerateLocomotionSet();
  ASSERT_EQ(again.size(), Set().size());
  for (size_t c = 0; c < again.size(); ++c) {
    const Motion &a = Set()[c], &b = again[c];
    ASSERT_EQ(a.num_frames(), b.num_frames());
    for (int f = 0; f < a.num_frames(); ++f) {
      for (int j = 0; j < a.num_joints(); ++j) ASSERT_EQ(a.rotation(f, j).coeffs(), b.rotation(f, j).coeffs());
      ASSERT_EQ(a.translation(f, 0), b.translation(f, 0));
    }
  }
}

TEST(LocomotionGeneratorTest, WalksAtAHumanSpeed) {
  const Motion& m = Clip("walk_straight");
  const TravelStats s = SummarizeTrajectory(ComputeFloorTrajectory(m, {}));
  const double speed_m_s = s.net_distance / m.duration() / 100.0;
  EXPECT_GT(speed_m_s, 1.0);
  EXPECT_LT(speed_m_s, 1.5);
  EXPECT_NEAR(s.heading_change, 0.0, 1e-9);
  // It goes along +Z.
  const Eigen::Vector3d end = m.translation(m.num_frames() - 1, 0);
  EXPECT_GT(end.z(), 400.0);
  EXPECT_NEAR(end.x(), m.translation(0, 0).x(), 1e-6);
  for (const Motion& c : Set()) {
    if (c.name() == "walk_start_stop") continue;
    const double v = SummarizeTrajectory(ComputeFloorTrajectory(c, {})).path_length / c.duration() / 100.0;
    EXPECT_GT(v, 1.0) << c.name();
    EXPECT_LT(v, 1.5) << c.name();
  }
}

TEST(LocomotionGeneratorTest, PlantedFeetDoNotSkateAndContactsAlternate) {
  for (const Motion& m : Set()) {
    const auto contacts = Contacts(m);
    const Skeleton& sk = m.skeleton();
    const std::vector<Eigen::Vector3d> p = GlobalPositions(m);
    const int nj = m.num_joints();
    int planted[2] = {0, 0};
    for (int f = 0; f < m.num_frames(); ++f) {
      EXPECT_TRUE(contacts[f][0] || contacts[f][1]) << m.name() << " frame " << f << ": no foot on the floor";
      for (int k = 0; k < 2; ++k) planted[k] += contacts[f][k];
    }
    // Toe joints never go below the floor.
    for (int f = 0; f < m.num_frames(); ++f)
      for (const char* toe : {"LeftToe", "RightToe"}) EXPECT_GT(p[f * nj + sk.Find(toe)].y(), -1e-6) << m.name();
    if (m.name() == "walk_start_stop") continue;  // both feet stay down while standing
    // Duty factor ~0.6 per foot; single-support phases alternate left, right, left...
    for (int k = 0; k < 2; ++k) {
      EXPECT_GT(planted[k], 0.5 * m.num_frames()) << m.name();
      EXPECT_LT(planted[k], 0.7 * m.num_frames()) << m.name();
    }
    std::vector<int> single;  // sequence of feet in single support, runs collapsed
    for (const auto& c : contacts)
      if (c[0] != c[1]) {
        const int foot = c[0] ? 0 : 1;
        if (single.empty() || single.back() != foot) single.push_back(foot);
      }
    EXPECT_GE(single.size(), 7u) << m.name();  // 4 cycles = 8 steps
    for (size_t i = 1; i < single.size(); ++i) EXPECT_NE(single[i], single[i - 1]) << m.name();
  }
}

TEST(LocomotionGeneratorTest, PlantedFootStaysExactlyInPlace) {
  const Motion& m = Clip("walk_left_60");
  const Skeleton& sk = m.skeleton();
  const std::vector<Eigen::Vector3d> p = GlobalPositions(m);
  const int nj = m.num_joints(), left = sk.Find("LeftFoot"), right = sk.Find("RightFoot");
  // Left stance n is centred on t = n s (period 1 s, duty 0.6): frames 21..39 are one
  // stance; the right (outer) foot's is centred on 1.5 s: frames 36..54.
  for (int f = 22; f <= 38; ++f) EXPECT_LT((p[f * nj + left] - p[21 * nj + left]).norm(), 1e-6) << f;
  for (int f = 37; f <= 53; ++f) EXPECT_LT((p[f * nj + right] - p[36 * nj + right]).norm(), 1e-6) << f;
}

TEST(LocomotionGeneratorTest, LegsBendArmsSwingOppositeHipsBob) {
  const Motion& m = Clip("walk_straight");
  const Skeleton& sk = m.skeleton();
  const std::vector<Eigen::Vector3d> p = GlobalPositions(m);
  const int nj = m.num_joints();
  double max_knee = 0, min_y = 1e9, max_y = -1e9, corr = 0, na = 0, nb = 0;
  for (int f = 0; f < m.num_frames(); ++f) {
    max_knee = std::max(max_knee, AngleBetween(m.rotation(f, sk.Find("LeftLeg")), Eigen::Quaterniond::Identity()));
    min_y = std::min(min_y, m.translation(f, 0).y());
    max_y = std::max(max_y, m.translation(f, 0).y());
    // Forward (+Z) offsets from the hips of the left hand and the left ankle.
    const double hand = p[f * nj + sk.Find("LeftHand")].z() - p[f * nj].z();
    const double foot = p[f * nj + sk.Find("LeftFoot")].z() - p[f * nj].z();
    corr += hand * foot;
    na += hand * hand;
    nb += foot * foot;
  }
  EXPECT_GT(max_knee * kRadToDeg, 40.0);
  EXPECT_LT(max_knee * kRadToDeg, 90.0);
  EXPECT_GT(max_y - min_y, 1.0);  // cm
  EXPECT_LT(max_y - min_y, 8.0);
  EXPECT_LT(corr / std::sqrt(na * nb), -0.5);  // the left arm swings against the left leg
}

TEST(LocomotionGeneratorTest, TurningClipsTurnAtTheRequestedRate) {
  for (double rate : {15.0, 30.0, 60.0}) {
    for (int sign : {1, -1}) {
      const std::string name = std::string(sign > 0 ? "walk_left_" : "walk_right_") + std::to_string(int(rate));
      const Motion& m = Clip(name);
      const FloorTrajectory t = ComputeFloorTrajectory(m, {});
      // Whole gait cycles (4 s): the pelvis' own swing cancels out.
      const double measured = (t.heading.back() - t.heading.front()) / m.duration() * kRadToDeg;
      EXPECT_NEAR(measured, sign * rate, 0.5) << name;
    }
  }
}

TEST(LocomotionGeneratorTest, StartStopStandsAtBothEnds) {
  const Motion& m = Clip("walk_start_stop");
  const int n = m.num_frames(), k = static_cast<int>(0.5 * m.fps());
  EXPECT_LT((m.translation(k, 0) - m.translation(0, 0)).norm(), 2.0);
  EXPECT_LT((m.translation(n - 1, 0) - m.translation(n - 1 - k, 0)).norm(), 2.0);
  double top = 0;
  for (int f = 1; f < n; ++f) top = std::max(top, (m.translation(f, 0) - m.translation(f - 1, 0)).norm() * m.fps());
  EXPECT_GT(top, 100.0);  // cm/s: reaches walking speed in between
  EXPECT_LT(top, 160.0);
  // Still never frozen: no two frames are identical (hygiene would cut them).
  EXPECT_TRUE(AnalyzeClip(m).clean());
}

TEST(LocomotionGeneratorTest, ClipsSharePhaseCompatiblePoses) {
  // Same gait period and phase: at the same time the straight and gently turning
  // walks have nearly the same leg pose.
  const Motion &a = Clip("walk_straight"), &b = Clip("walk_left_15");
  const Skeleton& sk = a.skeleton();
  double worst = 0;
  for (int f = 0; f < a.num_frames(); ++f)
    for (const char* j : {"LeftUpLeg", "LeftLeg", "RightUpLeg", "RightLeg", "LeftArm", "RightArm"})
      worst = std::max(worst, AngleBetween(a.rotation(f, sk.Find(j)), b.rotation(f, sk.Find(j))));
  EXPECT_LT(worst * kRadToDeg, 10.0);
}

TEST(LocomotionGeneratorTest, OptionsChangeRateAndSet) {
  LocomotionOptions o;
  o.fps = 120;
  o.clip_seconds = 3;
  o.turn_rates_deg_s = {45, 22.5};
  o.include_start_stop = false;
  const std::vector<Motion> set = GenerateLocomotionSet(o);
  ASSERT_EQ(set.size(), 5u);
  EXPECT_EQ(set[1].name(), "walk_left_45");
  EXPECT_EQ(set[4].name(), "walk_right_22.5");
  EXPECT_EQ(set[0].num_frames(), 361);
  EXPECT_DOUBLE_EQ(set[0].fps(), 120.0);
  // Nonsense options fall back to the defaults instead of failing.
  o.fps = -1;
  o.clip_seconds = 0;
  EXPECT_EQ(GenerateLocomotionSet(o)[0].num_frames(), 121);
}

TEST(LocomotionGeneratorTest, BvhRoundTripKeepsThePose) {
  for (const Motion& m : Set()) {
    const std::string text = FormatBvh(m);
    auto back = ParseBvh(text, m.name());
    ASSERT_TRUE(back.ok()) << back.error().message;
    ASSERT_EQ(back->num_frames(), m.num_frames());
    ASSERT_EQ(back->num_joints(), m.num_joints());
    EXPECT_NEAR(back->frame_time(), m.frame_time(), 1e-9);
    const auto pa = GlobalPositions(m), pb = GlobalPositions(*back);
    double worst = 0;
    for (size_t i = 0; i < pa.size(); ++i) worst = std::max(worst, (pa[i] - pb[i]).norm());
    EXPECT_LT(worst, 1e-2) << m.name();  // cm, 6 significant digits
  }
}

}  // namespace
}  // namespace mg::core
