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
}

}  // namespace
}  // namespace mg::graph
