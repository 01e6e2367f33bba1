#include "graph/foot_cleanup.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "core/bvh_reader.h"
#include "core/foot_contact.h"
#include "core/kinematics.h"
#include "core/limb_ik.h"
#include "core/locomotion_generator.h"
#include "core/runs.h"
#include "core/time_warp.h"
#include "graph/motion_quality.h"
#include "test_data.h"

namespace mg::graph {
namespace {

struct Fixture {
  core::Motion walk;            // generated: planted feet do not move at all
  core::FootJoints feet;
  core::FootContacts contacts;  // labels of the clean walk
  double L = 0;
};

Fixture MakeFixture(double fps = 30) {
  core::LocomotionOptions o;
  o.fps = fps;
  Fixture fx;
  fx.walk = core::GenerateWalk({"walk_left_15", 15.0, false, 4.0}, o);
  auto feet = core::DetectFootJoints(fx.walk.skeleton());
  EXPECT_TRUE(feet.ok());
  fx.feet = feet.value();
  auto c = core::DetectContacts(fx.walk, fx.feet);
  EXPECT_TRUE(c.ok());
  fx.contacts = c.value();
  fx.L = fx.walk.skeleton().CharacteristicLength();
  return fx;
}

// The whole body slides sideways and back (amplitude `amp`, period `period_s`):
// planted feet skate at up to 2 pi amp / period.
core::Motion AddSkate(const core::Motion& m, double amp, double period_s) {
  core::Motion out = m;
  const int slot = out.skeleton().translation_slot(0);
  for (int f = 0; f < out.num_frames(); ++f) {
    const double t = f * out.frame_time();
    out.translation(f, slot).x() += amp * std::sin(2 * std::numbers::pi * t / period_s);
    out.translation(f, slot).z() += 0.5 * amp * std::sin(2 * std::numbers::pi * t / (1.3 * period_s));
  }
  return out;
}

// Mean horizontal speed (units/s) of all foot joints on labelled contact frames,
// skipping each phase's first and last `skip` frames.
double ContactSpeed(const core::Motion& m, const core::FootJoints& feet, const core::FootContacts& c, int skip) {
  const auto g = core::GlobalPositions(m);
  const int nj = m.num_joints(), nf = m.num_frames();
  double sum = 0;
  int n = 0;
  for (int k = 0; k < 2; ++k)
    for (int f = 1; f + 1 < nf; ++f) {
      bool inner = true;
      for (int q = f - skip; q <= f + skip; ++q) inner = inner && q >= 0 && q < nf && c.contact[k][q];
      if (!inner) continue;
      for (int j : feet.feet[k].joints) {
        const Eigen::Vector3d d = g[static_cast<size_t>(f + 1) * nj + j] - g[static_cast<size_t>(f - 1) * nj + j];
        sum += std::hypot(d.x(), d.z()) / (2 * m.frame_time());
        ++n;
      }
    }
  return n ? sum / n : 0.0;
}

double MaxFootStep(const core::Motion& m, const core::FootJoints& feet) {
  const auto g = core::GlobalPositions(m);
  const int nj = m.num_joints();
  double worst = 0;
  for (const core::Foot& foot : feet.feet)
    for (int j : foot.joints)
      for (int f = 1; f < m.num_frames(); ++f)
        worst = std::max(worst, (g[static_cast<size_t>(f) * nj + j] - g[static_cast<size_t>(f - 1) * nj + j]).norm());
  return worst;
}

TEST(FootCleanupTest, SkatingFootGetsPlanted) {
  const Fixture fx = MakeFixture();
  ASSERT_GT(fx.contacts.ContactShare(0), 0.4);
  const core::Motion skating = AddSkate(fx.walk, 0.03 * fx.L, 0.8);
  const double before = ContactSpeed(skating, fx.feet, fx.contacts, 1);
  ASSERT_GT(before, 0.05 * fx.L);  // it really skates (~0.1 body lengths per second)
  core::Motion cleaned = skating;
  auto r = CleanupFootSkate(&cleaned, fx.feet, fx.contacts);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->feet, 2);
  EXPECT_GE(r->phases, 6);
  EXPECT_GT(r->max_correction, 0.01 * fx.L);
  EXPECT_LT(r->max_residual, 1e-6 * fx.L);
  const double after = ContactSpeed(cleaned, fx.feet, fx.contacts, 1);
  EXPECT_LT(after * 5, before) << "before " << before << " after " << after;
  // Even counting the phase end frames, the planted feet barely move.
  EXPECT_LT(ContactSpeed(cleaned, fx.feet, fx.contacts, 0) * 3, ContactSpeed(skating, fx.feet, fx.contacts, 0));
  // Unchanged: frame count, skeleton, the hips (only legs are edited here).
  EXPECT_EQ(cleaned.num_frames(), skating.num_frames());
  EXPECT_EQ(cleaned.skeleton_ptr(), skating.skeleton_ptr());
  for (int f = 0; f < cleaned.num_frames(); ++f)
    EXPECT_LT((cleaned.translation(f, 0) - skating.translation(f, 0)).norm(), 1e-12 + 0.05 * fx.L);
}

TEST(FootCleanupTest, NoDiscontinuityAtPhaseEnds) {
  const Fixture fx = MakeFixture();
  const core::Motion skating = AddSkate(fx.walk, 0.03 * fx.L, 0.8);
  core::Motion cleaned = skating;
  ASSERT_TRUE(CleanupFootSkate(&cleaned, fx.feet, fx.contacts).ok());
  // The largest per-frame step of a foot joint (that is the swing) stays what it was,
  // and no joint gets an acceleration spike above the skating clip's largest.
  EXPECT_LT(MaxFootStep(cleaned, fx.feet), 1.05 * MaxFootStep(skating, fx.feet));
  const Acceleration a_before = MeasureJointAcceleration(skating);
  const Acceleration a_after = MeasureJointAcceleration(cleaned);
  EXPECT_LE(a_after.max, a_before.max) << "frame " << a_after.max_frame << " joint " << a_after.max_joint;
  // A hard switch (no ramps) is worse than the blended one at the phase ends.
  core::Motion hard = skating;
  FootCleanupOptions no_ramp;
  no_ramp.blend_s = 0;
  ASSERT_TRUE(CleanupFootSkate(&hard, fx.feet, fx.contacts, no_ramp).ok());
  EXPECT_GT(MeasureJointAcceleration(hard).max, a_after.max);
}

// Largest acceleration (file units / s^2) of the legs' joints: each foot's
// joints and its hip and knee, over interior frames.
double MaxLegAcceleration(const core::Motion& m) {
  auto feet = core::DetectFootJoints(m.skeleton());
  if (!feet.ok()) return 0;
  std::vector<int> joints;
  for (const core::Foot& foot : feet->feet) {
    joints.insert(joints.end(), foot.joints.begin(), foot.joints.end());
    if (auto ch = core::FindLimbChain(m.skeleton(), foot.ankle()); ch.ok()) {
      joints.push_back(ch->a);
      joints.push_back(ch->b);
    }
  }
  const std::vector<Eigen::Vector3d> p = core::GlobalPositions(m);
  const int nj = m.num_joints();
  const double dt2 = m.frame_time() * m.frame_time();
  double mx = 0;
  for (int f = 1; f + 1 < m.num_frames(); ++f)
    for (int j : joints) {
      const size_t i = static_cast<size_t>(f) * nj + j;
      mx = std::max(mx, (p[i + nj] - 2 * p[i] + p[i - nj]).norm() / dt2);
    }
  return mx;
}

// Real clips of three skeletons (the shared cmu_max/ mixed rotation orders,
// cmu_daz/ ZXY in cm, a few cmu/ walks and runs) at the graph rate of 30 fps:
// the cleanup must not make a leg pop. It once did on cmu_max/131_0x: at toe-off
// the foot points down and back, the knee was turned onto the toe direction, and
// the blend between the two legs swung the toe 10 units in a frame (leg
// acceleration 6-10x the clip's own).
TEST(FootCleanupTest, RealClipsGetNoLegPop) {
  std::vector<std::filesystem::path> files = test::BvhFiles("cmu_max");
  for (const auto& f : test::BvhFiles("cmu_daz")) files.push_back(f);
  for (const auto& f : test::BvhFiles("cmu"))
    for (const char* name : {"07_01", "08_01", "09_01", "02_01", "16_15", "35_01"})
      if (f.stem() == name) files.push_back(f);
  if (files.size() < 4) MOGRAPH_DATA_MISSING() << "shared clips not found under " << test::DataDir();
  for (const auto& file : files) {
    SCOPED_TRACE(file.string());
    auto read = core::ReadBvhFile(file);
    ASSERT_TRUE(read.ok()) << read.error().message;
    auto m = core::Resample(*read, 30);
    ASSERT_TRUE(m.ok()) << m.error().message;
    core::Motion cleaned = *m;
    auto rep = CleanupFootSkate(&cleaned);
    ASSERT_TRUE(rep.ok()) << rep.error().message;
    const double before = MaxLegAcceleration(*m), after = MaxLegAcceleration(cleaned);
    EXPECT_GT(before, 0);
    EXPECT_LE(after, 1.25 * before) << "before " << before << ", after " << after;
    // The acceleration guard (step 6): the clip's largest joint acceleration does not
    // rise beyond its slack (3 %); without the guard it does on 131_01 (2466 -> 2584, 1.048x).
    const Acceleration a0 = MeasureJointAcceleration(*m), a1 = MeasureJointAcceleration(cleaned);
    EXPECT_LE(a1.max, (1 + FootCleanupOptions{}.acceleration_slack + 1e-9) * a0.max) << "frame " << a1.max_frame << " joint " << a1.max_joint;
    // Capped at the clip's own peak (the sources' largest, played as it is, as on cmu_max/):
    // it does not rise, to the tie factor (the zeroing rounds clear the root drop's reach).
    FootCleanupOptions capped;
    capped.acceleration_cap = a0.max;
    core::Motion at_cap = *m;
    ASSERT_TRUE(CleanupFootSkate(&at_cap, capped).ok());
    const Acceleration a2 = MeasureJointAcceleration(at_cap);
    EXPECT_LE(a2.max, (1 + kAccelerationTie + 1e-9) * a0.max) << "frame " << a2.max_frame << " joint " << a2.max_joint;
  }
}

// The longest contact phase of foot k.
core::Run LongestContact(const core::FootContacts& c, int k) {
  core::Run longest;
  for (const core::Run& r : core::RunsOfSet(c.contact[k]))
    if (r.end - r.begin > longest.end - longest.begin) longest = r;
  return longest;
}

// Labels that flicker off for a frame or two inside a contact phase (labels carried
// through a transition's blend switch from one clip's to the other's: cmu_daz/ walks,
// docs/quality.md) split the phase in two, each held at its own spot: the foot had to
// jump between them in the gap (on cmu_daz/ 52 of 200 suite walks got a cleanup peak
// over 2x the uncleaned walk's). The acceleration guard (step 6) keeps every joint
// within the largest acceleration it has in the input, and the foot still mostly
// planted; without it the jump is there.
TEST(FootCleanupTest, SplitPhaseMakesNoJump) {
  const Fixture fx = MakeFixture();
  // A slow, large slide: the two halves of a phase are held apart.
  const core::Motion skating = AddSkate(fx.walk, 0.06 * fx.L, 1.6);
  const double limit = MeasureJointAcceleration(skating).max;
  const core::Run longest = LongestContact(fx.contacts, 0);
  ASSERT_GE(longest.end - longest.begin, 12);
  for (int gap : {1, 2}) {
    SCOPED_TRACE(gap);
    core::FootContacts c = fx.contacts;
    const int mid = (longest.begin + longest.end) / 2;
    for (int f = mid; f < mid + gap; ++f) c.contact[0][f] = 0;
    FootCleanupOptions unguarded;
    unguarded.limit_acceleration = false;
    core::Motion jumped = skating;
    ASSERT_TRUE(CleanupFootSkate(&jumped, fx.feet, c, unguarded).ok());
    if (gap == 1) {  // 1.4x the input's largest acceleration without the guard (2 frames: 1.04x)
      ASSERT_GT(MeasureJointAcceleration(jumped).max, 1.2 * limit) << "the split phase should make the unguarded cleanup jump";
    }

    core::Motion cleaned = skating;
    auto r = CleanupFootSkate(&cleaned, fx.feet, c);
    ASSERT_TRUE(r.ok()) << r.error().message;
    if (gap == 1) {
      EXPECT_GT(r->guard_rounds, 0);
    }
    EXPECT_FALSE(r->guard_gave_up);
    const Acceleration a = MeasureJointAcceleration(cleaned);
    EXPECT_LE(a.max, limit * (1 + FootCleanupOptions{}.acceleration_slack + 1e-9)) << "frame " << a.max_frame << " joint " << a.max_joint;
    // Still a cleanup: the planted feet slide much less than in the input.
    EXPECT_LT(ContactSpeed(cleaned, fx.feet, fx.contacts, 1) * 3, ContactSpeed(skating, fx.feet, fx.contacts, 1));
  }
}

// The guard's cap (FootCleanupOptions::acceleration_cap, the sources' largest in
// Synthesize): the slack lets the peak rise, but not past the cap. On cmu_max/ the 3 %
// slack took walks whose peak was the sources' own past it (docs/quality.md).
TEST(FootCleanupTest, SlackStopsAtTheCap) {
  const Fixture fx = MakeFixture();
  const core::Motion skating = AddSkate(fx.walk, 0.06 * fx.L, 1.6);
  const double limit = MeasureJointAcceleration(skating).max;
  const core::Run longest = LongestContact(fx.contacts, 0);
  core::FootContacts c = fx.contacts;
  c.contact[0][(longest.begin + longest.end) / 2] = 0;  // the split phase of SplitPhaseMakesNoJump: 1.4x unguarded
  FootCleanupOptions o;
  o.acceleration_slack = 0.2;
  core::Motion slack_only = skating;
  ASSERT_TRUE(CleanupFootSkate(&slack_only, fx.feet, c, o).ok());
  ASSERT_GT(MeasureJointAcceleration(slack_only).max, limit * 1.001) << "the slack alone should let the peak rise";
  for (double cap : {limit, 1.05 * limit, 0.5 * limit}) {
    SCOPED_TRACE(cap);
    o.acceleration_cap = cap;
    core::Motion capped = skating;
    auto r = CleanupFootSkate(&capped, fx.feet, c, o);
    ASSERT_TRUE(r.ok()) << r.error().message;
    EXPECT_FALSE(r->guard_gave_up);
    // A cap below the input's own peak leaves the input's peak as the limit.
    EXPECT_LE(MeasureJointAcceleration(capped).max, std::max(cap, limit) * (1 + 1e-9));
    EXPECT_LT(ContactSpeed(capped, fx.feet, fx.contacts, 1) * 3, ContactSpeed(skating, fx.feet, fx.contacts, 1));
  }
  o.acceleration_cap = std::numeric_limits<double>::infinity();
  core::Motion bad = skating;
  EXPECT_FALSE(CleanupFootSkate(&bad, fx.feet, c, o).ok());
}

TEST(FootCleanupTest, CleanMotionIsLeftAlmostUnchanged) {
  const Fixture fx = MakeFixture();
  // Without the root adjustment only the detector's touch-down / lift-off frames
  // (labelled planted while the foot still moves a little) are touched.
  core::Motion cleaned = fx.walk;
  FootCleanupOptions o;
  o.adjust_root_height = false;
  auto r = CleanupFootSkate(&cleaned, fx.feet, fx.contacts, o);
  ASSERT_TRUE(r.ok());
  auto worst_change = [&](const core::Motion& m) {
    const auto a = core::GlobalPositions(fx.walk), b = core::GlobalPositions(m);
    double worst = 0;
    for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, (a[i] - b[i]).norm());
    return worst;
  };
  EXPECT_LT(worst_change(cleaned), 0.01 * fx.L);
  EXPECT_LT(r->max_correction, 0.005 * fx.L);
  // With it, the generator's straight legs also get the hips lowered a little
  // (knees kept below 98% extension), never more than max_root_drop.
  core::Motion lowered = fx.walk;
  auto r2 = CleanupFootSkate(&lowered, fx.feet, fx.contacts);
  ASSERT_TRUE(r2.ok());
  EXPECT_LE(r2->max_root_drop, 0.05 * fx.L + 1e-12);
  EXPECT_LT(worst_change(lowered), 0.02 * fx.L);
  EXPECT_LE(MeasureJointAcceleration(lowered).max, MeasureJointAcceleration(fx.walk).max);
}

TEST(FootCleanupTest, LowersTheRootWhenAPlantedFootIsOutOfReach) {
  const Fixture fx = MakeFixture();
  // A large slide (6% of the body length): holding the feet stretches the legs
  // beyond their reach, so the hips must come down.
  const core::Motion skating = AddSkate(fx.walk, 0.06 * fx.L, 1.6);
  core::Motion cleaned = skating;
  auto r = CleanupFootSkate(&cleaned, fx.feet, fx.contacts);
  ASSERT_TRUE(r.ok());
  EXPECT_GT(r->max_root_drop, 0.005 * fx.L);
  EXPECT_LE(r->max_root_drop, 0.05 * fx.L + 1e-12);
  // The hips only ever go down, and only vertically.
  const int slot = skating.skeleton().translation_slot(0);
  for (int f = 0; f < skating.num_frames(); ++f) {
    const Eigen::Vector3d d = cleaned.translation(f, slot) - skating.translation(f, slot);
    EXPECT_LE(d.y(), 1e-12);
    EXPECT_GE(d.y(), -0.05 * fx.L - 1e-12);
    EXPECT_LT(std::hypot(d.x(), d.z()), 1e-12);
  }
  // Without it the same goals are reached less well.
  core::Motion no_drop = skating;
  FootCleanupOptions o;
  o.adjust_root_height = false;
  o.limit_acceleration = false;  // the stretched legs' IK without the drop is jerky: the guard would undo it
  auto r2 = CleanupFootSkate(&no_drop, fx.feet, fx.contacts, o);
  ASSERT_TRUE(r2.ok());
  EXPECT_EQ(r2->max_root_drop, 0.0);
  EXPECT_GT(r2->max_residual, r->max_residual);
  EXPECT_GT(r2->max_residual, 0.001 * fx.L);
}

TEST(FootCleanupTest, DetectsContactsItselfWhenNoLabelsAreGiven) {
  Fixture fx = MakeFixture();
  core::Motion m = AddSkate(fx.walk, 0.01 * fx.L, 1.0);  // slow enough to be detected as planted
  const double before = ContactSpeed(m, fx.feet, fx.contacts, 1);
  auto r = CleanupFootSkate(&m);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->feet, 2);
  EXPECT_GT(r->phases, 4);
  EXPECT_LT(ContactSpeed(m, fx.feet, fx.contacts, 2) * 3, before);
}

TEST(FootCleanupTest, RejectsBadInput) {
  Fixture fx = MakeFixture();
  core::Motion m = fx.walk;
  EXPECT_FALSE(CleanupFootSkate(nullptr, fx.feet, fx.contacts).ok());
  core::Motion empty;
  EXPECT_FALSE(CleanupFootSkate(&empty).ok());
  core::FootContacts short_labels = fx.contacts;
  short_labels.num_frames -= 1;
  short_labels.contact[0].pop_back();
  short_labels.contact[1].pop_back();
  auto r = CleanupFootSkate(&m, fx.feet, short_labels);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("expected " + std::to_string(m.num_frames())), std::string::npos)
      << r.error().message;
  FootCleanupOptions o;
  o.blend_s = -1;
  auto r2 = CleanupFootSkate(&m, fx.feet, fx.contacts, o);
  ASSERT_FALSE(r2.ok());
  EXPECT_NE(r2.error().message.find("blend_s"), std::string::npos);
  o = FootCleanupOptions{};
  o.max_root_drop = std::nan("");
  auto r3 = CleanupFootSkate(&m, fx.feet, fx.contacts, o);
  ASSERT_FALSE(r3.ok());
  EXPECT_NE(r3.error().message.find("max_root_drop"), std::string::npos);
  core::FootJoints bad = fx.feet;
  bad.feet[0].joints = {m.num_joints() + 3};
  auto r4 = CleanupFootSkate(&m, bad, fx.contacts);
  ASSERT_FALSE(r4.ok());
  EXPECT_NE(r4.error().message.find("out of range"), std::string::npos);
}

}  // namespace
}  // namespace mg::graph
