// Path fitting (graph/path_fitting.h): a walk beside its path is bent onto it
// within the stated limits (speed change per frame, offset, heading offset and
// extra turning rate); a character standing still is never slid; the result
// moves with the request (rigid invariance); bad input is refused; the walk is
// matched to the path as the path measures match it (path_matching.h), so at a
// corner that turns back it is pulled to the leg it is on.
#include "graph/path_fitting.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "core/rotation.h"
#include "graph/motion_quality.h"
#include "graph/polyline.h"

namespace mg::graph {
namespace {

using Eigen::Vector2d;
constexpr double kDt = 1.0 / 30, kBl = 25.0;

// A straight walk along +Z at `speed` units per frame, `lateral` units to the side.
std::vector<FloorSample> Walk(int frames, double speed, double lateral) {
  std::vector<FloorSample> s(frames);
  for (int f = 0; f < frames; ++f) s[f].position = Vector2d(lateral + 0.02 * kBl * std::sin(f * 0.2), f * speed);
  return s;
}

// The corrected floor positions.
std::vector<Vector2d> Corrected(const std::vector<FloorSample>& s, const PathFitting& fit) {
  std::vector<Vector2d> y;
  for (size_t f = 0; f < s.size(); ++f) y.push_back(core::Apply(fit.corrections[f], s[f].position));
  return y;
}

void ExpectWithinLimits(const std::vector<FloorSample>& s, const PathFitting& fit, const PathFittingOptions& o) {
  const std::vector<Vector2d> y = Corrected(s, fit);
  for (size_t f = 0; f + 1 < s.size(); ++f) {
    const Vector2d d0 = y[f] - s[f].position, d1 = y[f + 1] - s[f + 1].position;
    EXPECT_LE((d1 - d0).norm(), o.max_speed_change * (s[f + 1].position - s[f].position).norm() + 1e-9) << "frame " << f;
    EXPECT_LE(std::abs(fit.corrections[f + 1].theta - fit.corrections[f].theta),
              o.max_turn_rate_deg_s * std::numbers::pi / 180 * kDt + 1e-12);
  }
  for (size_t f = 0; f < s.size(); ++f) {
    EXPECT_LE((y[f] - s[f].position).norm(), o.max_offset_bl * kBl + 1e-9);
    EXPECT_LE(std::abs(fit.corrections[f].theta), o.max_heading_deg * std::numbers::pi / 180 + 1e-12);
  }
}

TEST(PathFittingTest, WalkBesideThePathIsBentOntoIt) {
  const std::vector<FloorSample> s = Walk(300, 0.035 * kBl, 0.3 * kBl);  // 10 s, 0.3 bl to the side
  const std::vector<Vector2d> path{{0, 0}, {0, 300 * 0.035 * kBl}};
  const PathFittingOptions o;
  auto fit = FitPath(s, path, kDt, kBl, o);
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  const PathFittingReport& r = fit->report;
  EXPECT_TRUE(r.applied);
  EXPECT_NEAR(r.mean_error_before_bl, 0.3, 0.02);
  EXPECT_LT(r.mean_error_after_bl, 0.1);  // the speed limit takes ~2 s to shift 0.3 bl
  EXPECT_LE(r.max_speed_change, o.max_speed_change + 1e-9);
  EXPECT_GT(r.max_offset_bl, 0.25);
  ExpectWithinLimits(s, *fit, o);
  // Toward the path: the last second is on it within 0.05 bl (sway aside).
  const std::vector<Vector2d> y = Corrected(s, *fit);
  for (size_t f = 270; f < y.size(); ++f) EXPECT_LT(std::abs(y[f].x()), 0.05 * kBl) << f;
}

TEST(PathFittingTest, StandingStillIsNotSlid) {
  std::vector<FloorSample> s(90);
  for (FloorSample& x : s) x.position = Vector2d(0.4 * kBl, 0);
  auto fit = FitPath(s, {{0, 0}, {0, 10 * kBl}}, kDt, kBl);
  ASSERT_TRUE(fit.ok());
  for (size_t f = 0; f + 1 < s.size(); ++f) {
    const Vector2d d0 = core::Apply(fit->corrections[f], s[f].position) - s[f].position;
    const Vector2d d1 = core::Apply(fit->corrections[f + 1], s[f + 1].position) - s[f + 1].position;
    EXPECT_LT((d1 - d0).norm(), 1e-12);
  }
}

TEST(PathFittingTest, MovesWithTheRequest) {
  std::vector<FloorSample> s = Walk(200, 0.035 * kBl, 0.2 * kBl);
  std::vector<Vector2d> path{{0, 0}, {0, 4 * kBl}, {3 * kBl, 7 * kBl}};
  auto ref = FitPath(s, path, kDt, kBl);
  ASSERT_TRUE(ref.ok());
  const core::FloorTransform T{2.1, 500, -300};
  for (FloorSample& x : s) {
    x.position = core::Apply(T, x.position);
    x.heading += T.theta;
  }
  for (Vector2d& p : path) p = core::Apply(T, p);
  auto moved = FitPath(s, path, kDt, kBl);
  ASSERT_TRUE(moved.ok());
  const std::vector<Vector2d> a = Corrected(s, *moved);
  std::vector<FloorSample> s0 = Walk(200, 0.035 * kBl, 0.2 * kBl);
  const std::vector<Vector2d> b = Corrected(s0, *ref);
  for (size_t f = 0; f < a.size(); ++f) {
    EXPECT_LT((a[f] - core::Apply(T, b[f])).norm(), 1e-6 * kBl);
    EXPECT_NEAR(moved->corrections[f].theta, ref->corrections[f].theta, 1e-9);
  }
}

// Pinned frames (location constraints) keep the walk where the search put it.
TEST(PathFittingTest, PinnedFramesStay) {
  const std::vector<FloorSample> s = Walk(300, 0.035 * kBl, 0.3 * kBl);
  const PathFittingOptions o;
  auto fit = FitPath(s, {{0, 0}, {0, 300 * 0.035 * kBl}}, kDt, kBl, o, {150});
  ASSERT_TRUE(fit.ok());
  EXPECT_LT((core::Apply(fit->corrections[150], s[150].position) - s[150].position).norm(), 1e-6 * kBl);
  EXPECT_EQ(fit->corrections[150].theta, 0.0);
  ExpectWithinLimits(s, *fit, o);
  // Away from the pin the walk is still pulled onto the path.
  EXPECT_LT(std::abs(core::Apply(fit->corrections[299], s[299].position).x()), 0.05 * kBl);
}

// A walk that ends beside and short of the path's last point (as the search's end
// rule allows: within end_tolerance_bl) ends on it after the fitting; the offset is
// spread over the frames before within the limits. A walk that stops far short is
// not dragged to the end, and end_at_path_end = false keeps the plain fitting.
TEST(PathFittingTest, TheWalkEndsOnThePathsLastPoint) {
  const double speed = 0.035 * kBl;
  std::vector<FloorSample> s(240);
  for (int f = 0; f < 240; ++f) s[f].position = Vector2d(0.06 * kBl * f / 239.0, f * speed);  // drifts 0.06 bl aside
  const Vector2d end(0, 239 * speed + 0.07 * kBl);                                           // 0.07 bl further on
  const std::vector<Vector2d> path{{0, 0}, end};
  const PathFittingOptions o;
  auto fit = FitPath(s, path, kDt, kBl, o);
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  ExpectWithinLimits(s, *fit, o);
  const std::vector<Vector2d> y = Corrected(s, *fit);
  EXPECT_LT((y.back() - end).norm(), 1e-3 * kBl) << y.back().transpose();

  PathFittingOptions plain = o;
  plain.end_at_path_end = false;
  auto fit0 = FitPath(s, path, kDt, kBl, plain);
  ASSERT_TRUE(fit0.ok());
  EXPECT_GT((Corrected(s, *fit0).back() - end).norm(), 0.05 * kBl);  // lateral pull only: still short

  // Stopping halfway: the end is not pulled along the path.
  const std::vector<Vector2d> longer{{0, 0}, {0, 2 * 239 * speed}};
  auto half = FitPath(s, longer, kDt, kBl, o);
  ASSERT_TRUE(half.ok());
  EXPECT_LT(std::abs(Corrected(s, *half).back().y() - s.back().position.y()), 0.01 * kBl);
}

// A corner that turns back by 149 degrees, walked the way a graph walk takes it: the
// corner cut by a wide turn (the path's corner rounded at 1 bl), ending 0.05 bl short
// of the last point. Near the corner the second leg passes close to the first, and a
// nearest point tracked along the path (the fitting's matching before) slid back down
// the first leg: here a mean matched distance of 0.68 bl against the measure's 0.038,
// the end not recognised, the fitted walk 0.33 bl from the end and further from the
// path than before (0.088 bl); on the suite's seed-12 corner of 149 degrees progress
// fell from 0.991 to 0.973. The
// fitting's matching is the measure's: its error before is the measured deviation,
// the fitted walk ends on the last point and is closer to the path than before.
TEST(PathFittingTest, ACornerThatTurnsBackIsMatchedToTheLegTheWalkIsOn) {
  const double turn = 149 * std::numbers::pi / 180;
  const Vector2d apex(0, 10 * kBl);
  const std::vector<Vector2d> path{{0, 0}, apex, apex + 6 * kBl * Vector2d(std::sin(turn), std::cos(turn))};
  const Polyline rounded(RoundCorners(path, kBl));
  const double speed = 0.035 * kBl;
  std::vector<FloorSample> s;
  int cursor = 0;
  for (double a = 0; a <= rounded.length() - 0.05 * kBl; a += speed) s.push_back({rounded.At(a, &cursor), 0});
  std::vector<Vector2d> x;
  for (const FloorSample& f : s) x.push_back(f.position);
  const PathDeviation measured = MeasurePathDeviation(x, path, kBl);
  ASSERT_GT(measured.mean_bl, 0.02);  // the cut corner is off the path

  const PathFittingOptions o;
  auto fit = FitPath(s, path, kDt, kBl, o);
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  EXPECT_NEAR(fit->report.mean_error_before_bl, measured.mean_bl, 1e-9);
  ExpectWithinLimits(s, *fit, o);
  const std::vector<Vector2d> y = Corrected(s, *fit);
  EXPECT_LT((y.back() - path.back()).norm(), 1e-3 * kBl) << y.back().transpose();
  const PathDeviation after = MeasurePathDeviation(y, path, kBl);
  EXPECT_NEAR(fit->report.mean_error_after_bl, after.mean_bl, 1e-9);
  EXPECT_LT(after.mean_bl, measured.mean_bl);
  EXPECT_GT(after.progress, 0.999);
}

// The walk's joints for the acceleration guard: the travel joint at its floor sample
// (0.9 bl up) and four joints 0.3 bl around it that each make one sharp jerk at frame
// f0 (a Gaussian bump of 0.002 bl, ~32 u/s^2), toward +x, -x, +z and -z: whatever
// acceleration the correction adds there, it raises one of them.
std::vector<Eigen::Vector3d> JerkingJoints(const std::vector<FloorSample>& s, int f0) {
  const Eigen::Vector3d dir[4] = {{1, 0, 0}, {-1, 0, 0}, {0, 0, 1}, {0, 0, -1}};
  std::vector<Eigen::Vector3d> p;
  for (size_t f = 0; f < s.size(); ++f) {
    const Eigen::Vector3d root(s[f].position.x(), 0.9 * kBl, s[f].position.y());
    p.push_back(root);
    const double u = (static_cast<double>(f) - f0) / 1.5, bump = 0.002 * kBl * std::exp(-u * u);
    for (const Eigen::Vector3d& d : dir) p.push_back(root + 0.3 * kBl * Eigen::Vector3d(d.z(), -0.5, d.x()) + bump * d);
  }
  return p;
}

// The fitted joints: frame f's moved by C_f.
std::vector<Eigen::Vector3d> FittedJoints(const std::vector<Eigen::Vector3d>& p, int nj, const PathFitting& fit) {
  std::vector<Eigen::Vector3d> out(p.size());
  for (size_t i = 0; i < p.size(); ++i) out[i] = core::Apply(fit.corrections[i / nj], p[i]);
  return out;
}

// The acceleration guard: with the cap at the walk's own peak (its jerks are the
// sources' largest, as on cmu_max/), the fitted walk's largest joint acceleration
// does not rise, while the fitting still bends the walk toward the path within its
// limits. Without the guard (limit_acceleration = false, or no joints) it rises.
TEST(PathFittingTest, TheGuardKeepsTheFittedWalksAccelerationWithinTheCap) {
  std::vector<FloorSample> s(300);  // 10 s straight along +Z (no sway); the path bends 17 degrees at 4 bl
  for (int f = 0; f < 300; ++f) s[f].position = Vector2d(0, f * 0.035 * kBl);
  const std::vector<Vector2d> path{{0, 0}, {0, 4 * kBl}, {2 * kBl, 10.5 * kBl}};
  constexpr int nj = 5;
  // The jerks where the fitting alone accelerates a joint most (a point 0.3 bl beside the walk).
  auto plain = FitPath(s, path, kDt, kBl);
  ASSERT_TRUE(plain.ok());
  std::vector<Eigen::Vector3d> q;
  for (const FloorSample& x : s) q.push_back(Eigen::Vector3d(x.position.x() + 0.3 * kBl, 0, x.position.y()));
  const std::vector<Eigen::Vector3d> moved = FittedJoints(q, 1, *plain);
  int f0 = 1;
  for (int f = 1; f + 1 < 300; ++f)
    if ((moved[f + 1] - 2 * moved[f] + moved[f - 1]).norm() > (moved[f0 + 1] - 2 * moved[f0] + moved[f0 - 1]).norm()) f0 = f;
  const std::vector<Eigen::Vector3d> p = JerkingJoints(s, f0);
  const double peak = LargestJointAcceleration(p, nj, kDt);
  PathFittingOptions o;
  o.acceleration_cap = peak;
  PathFittingOptions off = o;
  off.limit_acceleration = false;
  auto unguarded = FitPath(s, path, kDt, kBl, off, {}, WalkJoints{&p, nj});
  ASSERT_TRUE(unguarded.ok()) << unguarded.error().message;
  ASSERT_GT(LargestJointAcceleration(FittedJoints(p, nj, *unguarded), nj, kDt), peak * 1.001)
      << "the unguarded fitting should raise the peak (frame " << f0 << ")";
  auto no_joints = FitPath(s, path, kDt, kBl, o);
  ASSERT_TRUE(no_joints.ok());
  EXPECT_EQ(no_joints->report.guard_rounds, 0);
  for (size_t f = 0; f < s.size(); ++f) EXPECT_EQ(no_joints->corrections[f].tx, unguarded->corrections[f].tx);

  auto fit = FitPath(s, path, kDt, kBl, o, {}, WalkJoints{&p, nj});
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  EXPECT_GT(fit->report.guard_rounds, 0);
  EXPECT_FALSE(fit->report.guard_gave_up);
  EXPECT_LE(LargestJointAcceleration(FittedJoints(p, nj, *fit), nj, kDt), peak * (1 + 1e-9));
  ExpectWithinLimits(s, *fit, o);
  // Still a fitting: nearly as close to the path as without the guard.
  EXPECT_LT(fit->report.mean_error_after_bl, 0.7 * fit->report.mean_error_before_bl);  // 0.59 -> 0.38 bl
  EXPECT_LT(fit->report.mean_error_after_bl, unguarded->report.mean_error_after_bl + 0.01);
  // A slack without a cap lets it rise, by that much at most.
  o.acceleration_cap = 0;
  o.acceleration_slack = 0.0005;
  auto slack = FitPath(s, path, kDt, kBl, o, {}, WalkJoints{&p, nj});
  ASSERT_TRUE(slack.ok());
  EXPECT_LE(LargestJointAcceleration(FittedJoints(p, nj, *slack), nj, kDt), peak * (1.0005 + 1e-9));
  EXPECT_FALSE(FitPath(s, path, kDt, kBl, {}, {}, WalkJoints{&p, 4}).ok());  // 5 joints per frame, not 4
}

TEST(PathFittingTest, RefusesBadInput) {
  const std::vector<FloorSample> s = Walk(30, 1, 0);
  EXPECT_FALSE(FitPath(s, {{0, 0}}, kDt, kBl).ok());
  EXPECT_FALSE(FitPath(s, {{0, 0}, {0, 0}}, kDt, kBl).ok());
  EXPECT_FALSE(FitPath(s, {{0, 0}, {0, 1}}, 0, kBl).ok());
  std::vector<FloorSample> bad = s;
  bad[3].position.x() = std::nan("");
  auto r = FitPath(bad, {{0, 0}, {0, 1}}, kDt, kBl);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("frame 3"), std::string::npos);
  PathFittingOptions o;
  o.smooth_s = -1;
  EXPECT_FALSE(FitPath(s, {{0, 0}, {0, 1}}, kDt, kBl, o).ok());
  o = PathFittingOptions{};
  o.acceleration_slack = -0.1;
  EXPECT_FALSE(FitPath(s, {{0, 0}, {0, 1}}, kDt, kBl, o).ok());
}

}  // namespace
}  // namespace mg::graph
