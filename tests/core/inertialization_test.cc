// Inertialization: the spring's closed form, and continuity of positions and
// velocities at a switch.
#include "core/inertialization.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/rotation.h"
#include "test_fixtures.h"

namespace mg::core {
namespace {

TEST(DecaySpring, HalvesAfterHalfLifeFromRestAndMatchesSmallSteps) {
  // From rest, x(t) = x0 e^{-y t} (1 + y t) with y = 2 ln 2 / h.
  const double h = 0.2, y = 2 * std::log(2.0) / h;
  Eigen::Vector3d x(1, -2, 3), v = Eigen::Vector3d::Zero();
  DecaySpring(&x, &v, h, 0.3);
  const double e = std::exp(-y * 0.3) * (1 + y * 0.3);
  EXPECT_NEAR(x.x(), e, 1e-12);
  EXPECT_NEAR(x.y(), -2 * e, 1e-12);
  // Exact for any dt: one step of 0.3 s equals 300 steps of 1 ms.
  Eigen::Vector3d x2(1, -2, 3), v2 = Eigen::Vector3d::Zero();
  for (int i = 0; i < 300; ++i) DecaySpring(&x2, &v2, h, 0.001);
  EXPECT_NEAR((x - x2).norm(), 0, 1e-9);
  EXPECT_NEAR((v - v2).norm(), 0, 1e-9);
  // Decays to nothing.
  for (int i = 0; i < 100; ++i) DecaySpring(&x, &v, h, 0.1);
  EXPECT_LT(x.norm(), 1e-6);
}

// Source A moves +x at 3 u/s with joint 2 turning at 1 rad/s; B sits elsewhere,
// moving and rotating the other way. Times in seconds.
Pose PoseA(const Skeleton& sk, double t) {
  Pose p;
  p.rotations.assign(sk.num_joints(), Eigen::Quaterniond::Identity());
  p.rotations[2] = ExpQuat(Eigen::Vector3d(0, 0, 1.0 * t));
  p.translations = {Eigen::Vector3d(3 * t, 1, 0)};
  return p;
}
Pose PoseB(const Skeleton& sk, double t) {
  Pose p;
  p.rotations.assign(sk.num_joints(), Eigen::Quaterniond::Identity());
  p.rotations[2] = ExpQuat(Eigen::Vector3d(0, 0, 0.8 - 2.0 * t));
  p.translations = {Eigen::Vector3d(5, 1.5 - t, 2)};
  return p;
}

// Plays A for 1/3 s, then B from its time 2/3 s on, at frame time dt; returns the output.
std::vector<Pose> Play(const Skeleton& sk, double dt, bool inertialize, double halflife = 0.1) {
  Inertializer in(sk);
  std::vector<Pose> out;
  const int n_a = static_cast<int>(std::lround(1.0 / 3 / dt)), b0 = static_cast<int>(std::lround(2.0 / 3 / dt));
  for (int f = 0; f < n_a; ++f) out.push_back(in.Apply(PoseA(sk, f * dt), halflife, dt));
  if (inertialize) in.Transition(PoseA(sk, (n_a - 1) * dt), PoseA(sk, n_a * dt), PoseB(sk, (b0 - 1) * dt), PoseB(sk, b0 * dt), dt);
  for (int f = b0; f < b0 + static_cast<int>(2 / dt); ++f) out.push_back(in.Apply(PoseB(sk, f * dt), halflife, dt));
  return out;
}

// Largest |second difference| / dt^2 of the root translation over the whole output.
double MaxAcceleration(const std::vector<Pose>& out, double dt) {
  double m = 0;
  for (size_t f = 1; f + 1 < out.size(); ++f)
    m = std::max(m, (out[f + 1].translations[0] - 2 * out[f].translations[0] + out[f - 1].translations[0]).norm() / (dt * dt));
  return m;
}

TEST(Inertializer, SwitchIsContinuousInPositionAndVelocity) {
  auto sk = test::FourJointSkeleton();
  ASSERT_TRUE(sk);
  const double dt = 1.0 / 30;
  const std::vector<Pose> out = Play(*sk, dt, true);
  const int s = 10;  // the switch frame: what A's frame 10 would have been
  EXPECT_NEAR((out[s].translations[0] - PoseA(*sk, s * dt).translations[0]).norm(), 0, 1e-12);
  EXPECT_LT(AngleBetween(out[s].rotations[2], PoseA(*sk, s * dt).rotations[2]), 1e-9);
  EXPECT_NEAR(((out[s].translations[0] - out[s - 1].translations[0]) / dt).x(), 3, 1e-9);
  EXPECT_NEAR(AngleBetween(out[s - 1].rotations[2], out[s].rotations[2]) / dt, 1.0, 1e-6);
  // Two seconds later B plays unchanged.
  EXPECT_NEAR((out.back().translations[0] - PoseB(*sk, (20 + 59) * dt).translations[0]).norm(), 0, 1e-3);
  EXPECT_LT(AngleBetween(out.back().rotations[2], PoseB(*sk, (20 + 59) * dt).rotations[2]), 1e-3);

  // Velocity continuity: with the offsets the acceleration stays bounded as the
  // frame time shrinks, by the spring's largest, y^2 |x0| + 2 y |v0| (the sources
  // themselves move at constant velocity); a hard switch's grows as 1 / dt^2.
  const double y = 2 * std::log(2.0) / 0.1;
  const Eigen::Vector3d x0 = PoseA(*sk, 10 * dt).translations[0] - PoseB(*sk, 20 * dt).translations[0];
  const Eigen::Vector3d v0 = Eigen::Vector3d(3, 0, 0) - Eigen::Vector3d(0, -1, 0);
  const double bound = y * y * x0.norm() + 2 * y * v0.norm();
  const double a30 = MaxAcceleration(out, dt), a240 = MaxAcceleration(Play(*sk, dt / 8, true), dt / 8);
  EXPECT_LT(a30, bound);
  EXPECT_LT(a240, bound);
  const double hard30 = MaxAcceleration(Play(*sk, dt, false), dt), hard240 = MaxAcceleration(Play(*sk, dt / 8, false), dt / 8);
  EXPECT_GT(hard240, 30 * hard30);
  EXPECT_GT(hard30, 3 * a30);
}

}  // namespace
}  // namespace mg::core
