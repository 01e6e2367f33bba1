#include "graph/polyline.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace mg::graph {
namespace {

TEST(PolylineTest, ArcLengthAndCursor) {
  Polyline pl({{0, 0}, {0, 0}, {3, 0}, {3, 4}});
  ASSERT_TRUE(pl.valid());
  EXPECT_EQ(pl.points().size(), 3u);  // the duplicate dropped
  EXPECT_DOUBLE_EQ(pl.length(), 7.0);
  int seg = 0;
  EXPECT_TRUE(pl.At(1.5, &seg).isApprox(Eigen::Vector2d(1.5, 0)));
  EXPECT_TRUE(pl.At(5, &seg).isApprox(Eigen::Vector2d(3, 2)));
  EXPECT_EQ(seg, 1);
  EXPECT_TRUE(pl.At(100, &seg).isApprox(Eigen::Vector2d(3, 4)));  // clamped to L
  EXPECT_TRUE(pl.At(-1, &seg).isApprox(Eigen::Vector2d(0, 0)));   // the cursor also moves back
  EXPECT_FALSE(Polyline({{1, 1}, {1, 1}}).valid());
}

TEST(RoundCornersTest, RightAngleBecomesArcOfRadius) {
  const double r = 2;
  const auto out = RoundCorners({{0, 0}, {0, 10}, {10, 10}}, r);
  ASSERT_GT(out.size(), 4u);
  EXPECT_TRUE(out.front().isApprox(Eigen::Vector2d(0, 0)));
  EXPECT_TRUE(out.back().isApprox(Eigen::Vector2d(10, 10)));
  // The arc: every interior point lies at distance r from the centre (2, 8).
  for (size_t i = 1; i + 1 < out.size(); ++i) EXPECT_NEAR((out[i] - Eigen::Vector2d(2, 8)).norm(), r, 1e-9) << i;
  // Length: the corner saves (2 - pi/2) r, less the chords' shortfall on the arc.
  const double expect = 20 - (2 - M_PI / 2) * r;
  EXPECT_NEAR(Polyline(out).length(), expect, 0.01);
  EXPECT_LT(Polyline(out).length(), expect);
  // Short segments limit the radius: tangent length at most half a segment.
  const auto tight = RoundCorners({{0, 0}, {0, 1}, {1, 1}}, 5);
  ASSERT_GT(tight.size(), 3u);
  for (size_t i = 1; i + 1 < tight.size(); ++i) EXPECT_NEAR((tight[i] - Eigen::Vector2d(0.5, 0.5)).norm(), 0.5, 1e-9);
  EXPECT_EQ(RoundCorners({{0, 0}, {0, 1}, {1, 1}}, 0).size(), 3u);
}

// At() with a cursor (fast path on the cursor's segment, short walks, binary
// search) against plain code: the segment found by a scan from the start, for
// arc lengths visited forwards in small and large steps, backwards, at the
// points themselves and outside [0, L].
TEST(PolylineTest, CursorLookupMatchesPlainScan) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Eigen::Vector2d> pts = {{0, 0}};
  for (int i = 0; i < 200; ++i) pts.push_back(pts.back() + Eigen::Vector2d(u(rng), u(rng)) * (i % 7 == 0 ? 10.0 : 0.3));
  const Polyline pl(pts);
  ASSERT_TRUE(pl.valid());
  const auto& cum = pl.arc_lengths();
  const double L = pl.length();
  const auto plain = [&](double s) {
    s = std::clamp(s, 0.0, L);
    size_t i = 0;
    while (i + 2 < cum.size() && s > cum[i + 1]) ++i;
    return Eigen::Vector2d(pl.points()[i] + (s - cum[i]) * pl.Direction(static_cast<int>(i)));
  };
  std::vector<double> queries;
  for (double s = -1; s < L + 1; s += 0.05) queries.push_back(s);          // small steps forward
  for (double s = L + 1; s > -1; s -= 0.7) queries.push_back(s);           // backward
  for (int i = 0; i < 2000; ++i) queries.push_back((u(rng) + 1) / 2 * L);  // random jumps
  for (double c : cum) queries.push_back(c);                               // the points themselves
  int seg = 0;
  for (double s : queries) {
    const Eigen::Vector2d got = pl.At(s, &seg), want = plain(s);
    ASSERT_LT((got - want).norm(), 1e-9 * (1 + L)) << "s = " << s;
    ASSERT_GE(seg, 0);
    ASSERT_LT(seg, static_cast<int>(cum.size()) - 1);
    const double sc = std::clamp(s, 0.0, L);
    EXPECT_LE(cum[seg], sc + 1e-12) << "cursor past s = " << s;
    EXPECT_GE(cum[seg + 1], sc - 1e-12) << "cursor before s = " << s;
  }
}

// Off the cursor's segment, At() finds the first segment ending at or after s
// (its bucket table) from any cursor: the same point, bit for bit, as a scan
// from the start, on a rounded path whose corner arcs are many short segments
// next to long legs, at bucket edges, at the points and outside [0, L].
TEST(PolylineTest, BucketLookupFromAnyCursorEqualsPlainScan) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Eigen::Vector2d> corners = {{0, 0}};
  for (int i = 0; i < 30; ++i) corners.push_back(corners.back() + Eigen::Vector2d(u(rng) * 8 - 4, u(rng) * 8 - 4));
  const Polyline pl(RoundCorners(corners, 1.5));
  ASSERT_TRUE(pl.valid());
  const auto& cum = pl.arc_lengths();
  const double L = pl.length();
  const int segments = static_cast<int>(cum.size()) - 1;
  ASSERT_GT(segments, 200);
  const auto first_segment = [&](double s) {
    int i = 0;
    while (i + 1 < segments && s > cum[i + 1]) ++i;
    return i;
  };
  std::vector<double> queries = {-3, 0, L, L + 2};
  for (int i = 0; i < 5000; ++i) queries.push_back(u(rng) * L);
  for (double c : cum) {  // the points and their neighbouring doubles
    queries.push_back(c);
    queries.push_back(std::nextafter(c, -1.0));
    queries.push_back(std::nextafter(c, 2 * L));
  }
  for (int b = 0; b <= 64 * segments; ++b) queries.push_back(L * b / (64.0 * segments));
  for (double s : queries) {
    const double sc = std::clamp(s, 0.0, L);
    const int want = first_segment(sc);
    int seg = static_cast<int>(u(rng) * segments);
    if (cum[seg] <= sc && sc <= cum[seg + 1]) seg = (seg + segments / 2) % segments;  // off the cursor's segment
    if (cum[seg] <= sc && sc <= cum[seg + 1]) continue;
    const Eigen::Vector2d got = pl.At(s, &seg);
    ASSERT_EQ(seg, want) << "s = " << s;
    const Eigen::Vector2d plain = pl.points()[want] + (sc - cum[want]) * pl.Direction(want);
    ASSERT_EQ(got.x(), plain.x()) << "s = " << s;
    ASSERT_EQ(got.y(), plain.y()) << "s = " << s;
  }
}

// AtOnward() is At() for a cursor moving forward (the search's walks): the same
// point and cursor, bit for bit, over runs of forward steps of every size (a
// few segments, and past its bucket-table fallback), at the points and their
// neighbouring doubles, at 0 and L, past L, backward, and for NaN.
TEST(PolylineTest, OnwardLookupEqualsAt) {
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Eigen::Vector2d> corners = {{0, 0}};
  for (int i = 0; i < 20; ++i) corners.push_back(corners.back() + Eigen::Vector2d(u(rng) * 8 - 4, u(rng) * 8 - 4));
  const Polyline pl(RoundCorners(corners, 1.5));
  const auto& cum = pl.arc_lengths();
  const double L = pl.length();
  std::vector<double> queries;
  for (int run = 0; run < 400; ++run) {  // a walk: forward steps of one size from a random start
    const double step = L * std::pow(10.0, -4 + 3.5 * u(rng));
    for (double s = u(rng) * L; s < L + step; s += step * (0.5 + u(rng))) queries.push_back(s);
    queries.push_back(u(rng) * L);  // then a jump back
  }
  for (double c : cum) {
    queries.push_back(std::nextafter(c, -1.0));
    queries.push_back(c);
    queries.push_back(std::nextafter(c, 2 * L));
  }
  queries.insert(queries.end(), {0.0, -1.0, L, 2 * L, std::nan(""), 0.5 * L});
  int a = 0, b = 0;
  for (double s : queries) {
    const Eigen::Vector2d pa = pl.At(s, &a), pb = pl.AtOnward(s, &b);
    ASSERT_EQ(a, b) << "s = " << s;
    if (s == s) {
      ASSERT_EQ(pa.x(), pb.x()) << "s = " << s;
      ASSERT_EQ(pa.y(), pb.y()) << "s = " << s;
    } else {
      ASSERT_TRUE(pb.hasNaN());
    }
  }
}


double ArcLength(const std::vector<Eigen::Vector2d>& p) {
  double l = 0;
  for (size_t i = 1; i < p.size(); ++i) l += (p[i] - p[i - 1]).norm();
  return l;
}

// A sparse polyline (every neighbour farther than 3 sigma) comes back exactly;
// a dense straight line too (the odd reflection keeps its ends straight), up to
// rounding.
TEST(SmoothDenseVerticesTest, SparseCornersAndDenseLinesStay) {
  const std::vector<Eigen::Vector2d> zigzag = {{0, 0}, {30, 5}, {10, 40}, {50, 42}, {51, 80}};
  EXPECT_EQ(SmoothDenseVertices(zigzag, 1.0), zigzag);
  EXPECT_EQ(SmoothDenseVertices(zigzag, 0.0), zigzag);
  std::vector<Eigen::Vector2d> line;
  for (int i = 0; i <= 200; ++i) line.emplace_back(0.5 * i, 0.25 * i);
  const auto out = SmoothDenseVertices(line, 3.0);
  ASSERT_EQ(out.size(), line.size());
  for (size_t i = 0; i < line.size(); ++i) EXPECT_LT((out[i] - line[i]).norm(), 1e-9) << i;
}

// A densely sampled circle with jitter: the jitter's extra arc length goes (the
// smoothed length is within 1 % of the clean circle's), the points stay within
// the jitter's reach of the clean curve, the ends stay exactly.
TEST(SmoothDenseVerticesTest, JitterAndItsArcLengthGo) {
  const double r = 100, spacing = 2, jitter = 0.5, sigma = 3;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, jitter);
  std::vector<Eigen::Vector2d> clean, noisy;
  const int n = static_cast<int>(2 * M_PI * r * 0.9 / spacing);
  for (int i = 0; i <= n; ++i) {
    const double t = 0.9 * 2 * M_PI * i / n;
    clean.emplace_back(r * std::cos(t), r * std::sin(t));
    noisy.push_back(clean.back() + (i == 0 ? Eigen::Vector2d(0, 0) : Eigen::Vector2d(noise(rng), noise(rng))));
  }
  const double L = ArcLength(clean);
  ASSERT_GT(ArcLength(noisy), 1.05 * L);  // jitter this dense adds > 5 % of arc length
  const auto out = SmoothDenseVertices(noisy, sigma);
  EXPECT_LT(std::abs(ArcLength(out) - L), 0.01 * L);
  EXPECT_EQ(out.front(), noisy.front());
  EXPECT_EQ(out.back(), noisy.back());
  for (size_t i = 0; i < out.size(); ++i) EXPECT_LT((out[i] - clean[i]).norm(), 4 * jitter) << i;
  // Without jitter a circle moves inward by about sigma^2 / (2 r).
  const auto smooth = SmoothDenseVertices(clean, sigma);
  for (size_t i = 1; i + 1 < clean.size(); ++i) EXPECT_LT((smooth[i] - clean[i]).norm(), 1.5 * sigma * sigma / (2 * r)) << i;
}

// Hostile input: a huge run of coincident points costs at most 64 neighbours a
// side per point (no quadratic blow-up), and comes back unchanged.
TEST(SmoothDenseVerticesTest, CoincidentPointsAreBoundedWork) {
  std::vector<Eigen::Vector2d> p(200000, Eigen::Vector2d(3, 4));
  p.back() = Eigen::Vector2d(10, 4);
  const auto out = SmoothDenseVertices(p, 1.0);
  ASSERT_EQ(out.size(), p.size());
  for (size_t i = 0; i + 1 < p.size(); i += 997) EXPECT_LT((out[i] - p[i]).norm(), 1e-9) << i;
}

// The polyline resampled every <= `spacing` along each segment (its corners kept).
std::vector<Eigen::Vector2d> Resampled(const std::vector<Eigen::Vector2d>& corners, double spacing) {
  std::vector<Eigen::Vector2d> out = {corners[0]};
  for (size_t i = 0; i + 1 < corners.size(); ++i) {
    const Eigen::Vector2d d = corners[i + 1] - corners[i];
    const int n = static_cast<int>(std::ceil(d.norm() / spacing));
    for (int k = 1; k <= n; ++k) out.push_back(corners[i] + d * (static_cast<double>(k) / n));
  }
  return out;
}

// Distance from q to the polyline p.
double DistanceTo(const Eigen::Vector2d& q, const std::vector<Eigen::Vector2d>& p) {
  double best = (q - p[0]).norm();
  for (size_t i = 0; i + 1 < p.size(); ++i) {
    const Eigen::Vector2d d = p[i + 1] - p[i];
    const double t = std::clamp((q - p[i]).dot(d) / d.squaredNorm(), 0.0, 1.0);
    best = std::min(best, (q - p[i] - t * d).norm());
  }
  return best;
}

// Largest distance from a point of a to the polyline b.
double FarthestFrom(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b) {
  double m = 0;
  for (const Eigen::Vector2d& q : a) m = std::max(m, DistanceTo(q, b));
  return m;
}

// A right-angle corner drawn densely (a vertex every 0.03, with and without 0.015
// of jitter per axis, smoothed as the synthesis smooths it) comes out as the
// sparse corner's RoundCorners: both within the tolerance (plus the jitter the
// smoothing leaves) of each other. RoundCorners alone leaves the stroke's corner
// sharp: the sparse corner's arc, R (sqrt 2 - 1) inside the corner at its middle,
// is missed by more than half of that.
TEST(RoundDenseCornersTest, DenseCornerIsRoundedLikeTheSparseOne) {
  const double radius = 0.7, tolerance = 0.05, sigma = 0.05;
  const std::vector<Eigen::Vector2d> corner = {{0, 0}, {0, 3}, {3, 3}};
  const auto sparse = RoundCorners(corner, radius);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 1);
  for (double jitter : {0.0, 0.015}) {
    SCOPED_TRACE(jitter);
    auto stroke = Resampled(corner, 0.03);
    for (size_t i = 1; i + 1 < stroke.size(); ++i) stroke[i] += jitter * Eigen::Vector2d(noise(rng), noise(rng));
    const auto smooth = SmoothDenseVertices(stroke, sigma);
    const auto out = RoundCorners(RoundDenseCorners(smooth, radius, tolerance), radius);
    EXPECT_EQ(out.front(), stroke.front());
    EXPECT_EQ(out.back(), stroke.back());
    EXPECT_LT(FarthestFrom(out, sparse), tolerance + 3 * jitter);
    EXPECT_LT(FarthestFrom(sparse, out), tolerance + 3 * jitter);
    EXPECT_GT(FarthestFrom(sparse, RoundCorners(smooth, radius)), 0.5 * radius * (std::sqrt(2.0) - 1));
  }
}

// Zigzags drawn densely (a vertex every 0.03, turns of 20-150 deg alternating,
// legs of 1.4-2.8: the suite's zigzags and corners in body lengths, with the cmu/
// graph's turning radius 0.22 and the synthesis's smoothing and tolerance of
// 0.05): every corner is rounded as the sparse zigzag's, so the two prepared
// paths lie within the tolerance of each other. That includes the corners where
// the simplification keeps two vertices of one corner a few hundredths apart (one
// of these 200 here: 0.148 apart when they are not merged, OneVertexPerCorner).
TEST(RoundDenseCornersTest, DenseZigzagsAreRoundedLikeTheSparseOnes) {
  const double radius = 0.22, tolerance = 0.05, sigma = 0.05;
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(0, 1);
  double worst = 0;
  for (int path = 0; path < 200; ++path) {
    std::vector<Eigen::Vector2d> corners = {{0, 0}};
    double heading = 2 * M_PI * u(rng), side = u(rng) < 0.5 ? -1 : 1;
    for (int leg = 0; leg < 5; ++leg) {
      corners.push_back(corners.back() + (1.4 + 1.4 * u(rng)) * Eigen::Vector2d(std::cos(heading), std::sin(heading)));
      heading += side * (20 + 130 * u(rng)) * M_PI / 180;
      side = -side;
    }
    const auto sparse = RoundCorners(SmoothDenseVertices(corners, sigma), radius);
    const auto dense = RoundCorners(RoundDenseCorners(SmoothDenseVertices(Resampled(corners, 0.03), sigma), radius, tolerance), radius);
    worst = std::max({worst, FarthestFrom(dense, sparse), FarthestFrom(sparse, dense)});
  }
  EXPECT_LT(worst, tolerance);
}

// Gentle curves stay as drawn: densely drawn arcs of radius >= 2 radius (the
// simplification's vertices lie on them and its segments cut them by at most the
// tolerance, so no arc of `radius` moves them by more, and no two of its vertices
// are one corner) and S curves come back exactly; one of radius + tolerance moves
// by less than the tolerance. So does a sparse polyline, whose vertices all
// survive the simplification (its corners are RoundCorners' alone). A sharp
// corner between two dense arcs is rounded.
TEST(RoundDenseCornersTest, GentleCurvesAndSparsePolylinesStay) {
  const double radius = 0.7, tolerance = 0.05;
  const std::vector<Eigen::Vector2d> zigzag = {{0, 0}, {3, 0.5}, {1, 4}, {5, 4.2}, {5.1, 8}};
  EXPECT_EQ(RoundDenseCorners(zigzag, radius, tolerance), zigzag);
  const auto arc = [](double r, double from, double to, const Eigen::Vector2d& centre) {
    std::vector<Eigen::Vector2d> p;
    const int n = static_cast<int>(std::ceil(std::abs(to - from) * r / 0.03));
    for (int k = 0; k <= n; ++k) {
      const double a = from + (to - from) * k / n;
      p.push_back(centre + r * Eigen::Vector2d(std::cos(a), std::sin(a)));
    }
    return p;
  };
  const auto tight = arc(radius + tolerance, 0, 1.8 * M_PI, {0, 0});
  const auto moved = RoundDenseCorners(tight, radius, tolerance);
  EXPECT_LT(std::max(FarthestFrom(moved, tight), FarthestFrom(tight, moved)), tolerance);
  for (double r : {2 * radius, 5 * radius}) {
    SCOPED_TRACE(r);
    const auto circle = arc(r, 0, 1.8 * M_PI, {0, 0});
    EXPECT_EQ(RoundDenseCorners(circle, radius, tolerance), circle);
    auto s = arc(r, M_PI, M_PI / 2, {r, 0});  // a quarter, then a quarter turning back
    const auto back = arc(r, -M_PI / 2, 0, {r, 2 * r});
    s.insert(s.end(), back.begin() + 1, back.end());
    EXPECT_EQ(RoundDenseCorners(s, radius, tolerance), s);
    // The two quarters meeting at a right angle instead: a corner, rounded.
    auto cornered = arc(r, M_PI, M_PI / 2, {r, 0});
    const auto on = arc(r, M_PI, 3 * M_PI / 2, {2 * r, 2 * r});
    cornered.insert(cornered.end(), on.begin() + 1, on.end());
    EXPECT_GT(FarthestFrom({{r, r}}, RoundDenseCorners(cornered, radius, tolerance)), tolerance);
  }
}

// Hostile input: a million coincident points (one segment after the duplicates
// go) and a long dense random walk come back in bounded time, the ends kept.
TEST(RoundDenseCornersTest, HostileInputIsBoundedWork) {
  std::vector<Eigen::Vector2d> p(1000000, Eigen::Vector2d(3, 4));
  p.back() = Eigen::Vector2d(10, 4);
  const auto two = RoundDenseCorners(p, 1.0, 0.05);
  ASSERT_EQ(two.size(), 2u);
  EXPECT_EQ(two.back(), p.back());
  std::mt19937 rng(9);
  std::normal_distribution<double> step(0, 0.03);
  std::vector<Eigen::Vector2d> walk = {{0, 0}};
  for (int i = 0; i < 200000; ++i) walk.push_back(walk.back() + Eigen::Vector2d(step(rng), step(rng)));
  const auto out = RoundDenseCorners(walk, 0.7, 0.05);
  ASSERT_GE(out.size(), 2u);
  EXPECT_EQ(out.front(), walk.front());
  EXPECT_EQ(out.back(), walk.back());
}

}  // namespace
}  // namespace mg::graph
