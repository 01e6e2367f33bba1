#include "graph/polyline.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <utility>

namespace mg::graph {

Polyline::Polyline(const std::vector<Eigen::Vector2d>& points) {
  for (const Eigen::Vector2d& p : points)
    if (points_.empty() || (p - points_.back()).norm() > 0) points_.push_back(p);
  if (points_.size() < 2) return;
  cum_.assign(1, 0.0);
  for (size_t i = 0; i + 1 < points_.size(); ++i) {
    const Eigen::Vector2d d = points_[i + 1] - points_[i];
    const double n = d.norm();
    dir_.push_back(d / n);
    cum_.push_back(cum_.back() + n);
  }
  // Buckets no wider than the shortest segment (so a bucket spans at most two
  // segments), capped at 16 per segment where a few segments are much shorter.
  const int segments = static_cast<int>(dir_.size());
  double shortest = cum_.back();
  for (int i = 0; i < segments; ++i) shortest = std::min(shortest, cum_[i + 1] - cum_[i]);
  const double wanted = std::ceil(cum_.back() / shortest);
  const int buckets = static_cast<int>(std::clamp(wanted, 1.0, 16.0 * segments));
  inv_bucket_width_ = buckets / cum_.back();
  last_bucket_ = buckets - 1;
  segments_ = segments;
  length_ = cum_.back();
  bucket_.resize(buckets);
  for (int b = 0, i = 0; b < buckets; ++b) {
    const double s = b / inv_bucket_width_;
    while (i + 1 < segments && s > cum_[i + 1]) ++i;
    bucket_[b] = i;
  }
}

Eigen::Vector2d Polyline::AtSearch(double s, int* segment) const {
  if (points_.empty()) return {0, 0};
  if (points_.size() < 2) return points_[0];
  int i = std::clamp(*segment, 0, segments_ - 1);
  if (s == s) {  // not NaN (a NaN s keeps the cursor and gives NaN)
    s = std::clamp(s, 0.0, length_);
    // The first segment ending at or after s: from the bucket of s, whose first
    // segment ends at or after the bucket's start <= s, step forward.
    i = bucket_[std::min(static_cast<int>(s * inv_bucket_width_), last_bucket_)];
    while (i + 1 < segments_ && s > cum_[i + 1]) ++i;
    while (i > 0 && s <= cum_[i]) --i;  // a bucket start rounded past s
  }
  *segment = i;
  return points_[i] + (s - cum_[i]) * dir_[i];
}

namespace {

// The arc of radius r leaving tangent point a along unit direction u1 and turning
// by phi radians (to the left, counter-clockwise, when `left`), sampled every
// <= 5 degrees: a first, the end tangent point last.
std::vector<Eigen::Vector2d> CornerArc(const Eigen::Vector2d& a, const Eigen::Vector2d& u1, bool left, double r,
                                       double phi) {
  // Centre: from a, perpendicular to u1 towards the turn side.
  const Eigen::Vector2d n1 = left ? Eigen::Vector2d(-u1.y(), u1.x()) : Eigen::Vector2d(u1.y(), -u1.x());
  const Eigen::Vector2d c = a + n1 * r;
  const int steps = std::max(1, static_cast<int>(std::ceil(phi / (5.0 * M_PI / 180))));
  const Eigen::Vector2d v0 = a - c;
  std::vector<Eigen::Vector2d> out;
  for (int k = 0; k <= steps; ++k) {
    const double ang = (left ? 1 : -1) * phi * k / steps;
    const double ca = std::cos(ang), sa = std::sin(ang);
    out.push_back(c + Eigen::Vector2d(ca * v0.x() - sa * v0.y(), sa * v0.x() + ca * v0.y()));
  }
  return out;
}

}  // namespace

std::vector<Eigen::Vector2d> RoundCorners(const std::vector<Eigen::Vector2d>& points, double radius) {
  std::vector<Eigen::Vector2d> p;
  for (const Eigen::Vector2d& q : points)
    if (p.empty() || (q - p.back()).norm() > 0) p.push_back(q);
  if (radius <= 0 || p.size() < 3) return p;
  std::vector<Eigen::Vector2d> out = {p[0]};
  for (size_t i = 1; i + 1 < p.size(); ++i) {
    const Eigen::Vector2d d1 = p[i] - p[i - 1], d2 = p[i + 1] - p[i];
    const double l1 = d1.norm(), l2 = d2.norm();
    const Eigen::Vector2d u1 = d1 / l1, u2 = d2 / l2;
    const double cross = u1.x() * u2.y() - u1.y() * u2.x();
    const double phi = std::atan2(std::abs(cross), u1.dot(u2));  // turn angle, 0..pi
    if (phi < 1e-3) {
      out.push_back(p[i]);
      continue;
    }
    // Tangent length; at most half of each neighbouring segment.
    double t = radius * std::tan(std::min(phi, 3.0) / 2);
    t = std::min({t, 0.5 * l1, 0.5 * l2});
    const double r = t / std::tan(std::min(phi, 3.0) / 2);
    for (const Eigen::Vector2d& q : CornerArc(p[i] - u1 * t, u1, cross > 0, r, phi))
      if ((q - out.back()).norm() > 1e-9 * (1 + radius)) out.push_back(q);
  }
  if ((p.back() - out.back()).norm() > 0) out.push_back(p.back());
  return out;
}

std::vector<Eigen::Vector2d> SmoothDenseVertices(const std::vector<Eigen::Vector2d>& points, double sigma) {
  const int n = static_cast<int>(points.size());
  if (!(sigma > 0) || n < 3) return points;
  constexpr int kMaxSide = 64;  // neighbours a side: bounds the work on any input
  std::vector<double> s(n, 0.0);  // arc length at each vertex
  for (int i = 1; i < n; ++i) s[i] = s[i - 1] + (points[i] - points[i - 1]).norm();
  const double reach = 3 * sigma, L = s[n - 1];
  const double inv = 1 / (2 * sigma * sigma);
  std::vector<Eigen::Vector2d> out(points);
  for (int i = 1; i + 1 < n; ++i) {
    Eigen::Vector2d acc = points[i];
    double wsum = 1;
    const auto add = [&](const Eigen::Vector2d& q, double d) {
      const double w = std::exp(-d * d * inv);
      acc += w * q;
      wsum += w;
    };
    for (int j = i - 1; j >= 0 && i - j <= kMaxSide && s[i] - s[j] <= reach; --j) add(points[j], s[i] - s[j]);
    for (int j = i + 1; j < n && j - i <= kMaxSide && s[j] - s[i] <= reach; ++j) add(points[j], s[j] - s[i]);
    // Odd reflection about the ends: vertex j mirrored through points[0] lies at
    // arc -s[j], through points[n - 1] at 2 L - s[j].
    for (int j = 1; j < n && j <= kMaxSide && s[i] + s[j] <= reach; ++j) add(2 * points[0] - points[j], s[i] + s[j]);
    for (int j = n - 2; j >= 0 && n - 1 - j <= kMaxSide && (L - s[j]) + (L - s[i]) <= reach; --j)
      add(2 * points[n - 1] - points[j], (L - s[j]) + (L - s[i]));
    out[i] = acc / wsum;
  }
  return out;
}

namespace {

// Distance from q to the segment [a, b] (to a when a == b: a closed stroke's chord).
double SegmentDistance(const Eigen::Vector2d& q, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d d = b - a;
  const double dd = d.squaredNorm();
  const double t = dd > 0 ? std::clamp((q - a).dot(d) / dd, 0.0, 1.0) : 0.0;
  return (q - a - t * d).norm();
}

// Douglas-Peucker at `tolerance` (file units): the indices of the vertices kept,
// ascending, the ends included, every dropped vertex within `tolerance` of its
// kept segment. Iterative (no recursion depth on any input); the distance
// evaluations are capped at kSimplifyWorkPerVertex per vertex (a balanced
// simplification of n vertices into k takes about n log2 k): empty beyond that.
constexpr long long kSimplifyWorkPerVertex = 64;
std::vector<int> SimplifiedVertices(const std::vector<Eigen::Vector2d>& p, double tolerance) {
  const int n = static_cast<int>(p.size());
  std::vector<char> keep(n, 0);
  keep[0] = keep[n - 1] = 1;
  const long long budget = kSimplifyWorkPerVertex * n;
  long long work = 0;
  std::vector<std::pair<int, int>> todo = {{0, n - 1}};
  while (!todo.empty()) {
    const auto [i, j] = todo.back();
    todo.pop_back();
    if (j - i < 2) continue;
    work += j - i - 1;
    if (work > budget) return {};
    double worst = -1;
    int at = -1;
    for (int k = i + 1; k < j; ++k) {
      const double d = SegmentDistance(p[k], p[i], p[j]);
      if (d > worst) {
        worst = d;
        at = k;
      }
    }
    if (worst <= tolerance) continue;
    keep[at] = 1;
    todo.emplace_back(i, at);
    todo.emplace_back(at, j);
  }
  std::vector<int> out;
  for (int i = 0; i < n; ++i)
    if (keep[i]) out.push_back(i);
  return out;
}

// Signed turn at p[at] from direction p[prev] -> p[at] to p[at] -> p[next],
// radians, positive to the left (counter-clockwise); 0 on a zero-length segment.
double SignedTurn(const std::vector<Eigen::Vector2d>& p, int prev, int at, int next) {
  const Eigen::Vector2d d1 = p[at] - p[prev], d2 = p[next] - p[at];
  if (!(d1.norm() > 0 && d2.norm() > 0)) return 0;
  return std::atan2(d1.x() * d2.y() - d1.y() * d2.x(), d1.dot(d2));
}

// The simplification's vertices with each corner of the stroke kept once. Where
// the simplified chords meet a smoothed corner askew, it can keep two vertices
// of one corner a few cm apart (each with part of its turn), and rounding either
// within half of the short segment between them would leave the corner sharp.
// Two neighbouring kept vertices that turn the same way, with dropped vertices
// between them (never two vertices of a sparse polyline), closer together than
// the sum of their arcs' tangent lengths at `radius` (the arcs would overlap),
// are one corner: the one that turns less is dropped, and its neighbour's turn
// then spans both. A vertex merges once at most (two of a smoothed corner, never
// a cascade along a tight curve). O(kept vertices).
std::vector<int> OneVertexPerCorner(const std::vector<Eigen::Vector2d>& p, const std::vector<int>& keys, double radius) {
  const auto tangent = [&](double turn) { return radius * std::tan(std::min(std::abs(turn), 3.0) / 2); };
  std::vector<int> out;
  std::vector<char> merged;  // out[i] is the survivor of a merge: it merges no further
  for (int key : keys) {
    out.push_back(key);
    merged.push_back(0);
    const size_t m = out.size();
    if (m < 4) continue;  // out[m - 3] and out[m - 2] both interior, their neighbours known
    const int a = out[m - 3], b = out[m - 2];
    const double ta = SignedTurn(p, out[m - 4], a, b), tb = SignedTurn(p, a, b, out[m - 1]);
    if (merged[m - 3] || merged[m - 2] || b == a + 1 || ta * tb <= 0 ||
        (p[b] - p[a]).norm() >= tangent(ta) + tangent(tb))
      continue;
    const size_t drop = std::abs(ta) < std::abs(tb) ? m - 3 : m - 2;
    out.erase(out.begin() + static_cast<long>(drop));
    merged.erase(merged.begin() + static_cast<long>(drop));
    merged[m - 3] = 1;  // the survivor, now at m - 3
  }
  return out;
}

// One corner of the simplification rounded on the stroke: p[before] and p[after]
// stay, the vertices between them are replaced by `arc`.
struct DenseCorner {
  int before = 0, after = 0;
  std::vector<Eigen::Vector2d> arc;  // file units, from the stroke at the first tangent point to it at the second
};

// The point where the stroke p[from] .. p[to] (one step apart) crosses projection
// `at` onto direction u from v: proj(p[from]) and proj(p[to]) straddle `at`.
Eigen::Vector2d Crossing(const Eigen::Vector2d& p0, const Eigen::Vector2d& p1, const Eigen::Vector2d& v,
                         const Eigen::Vector2d& u, double at) {
  const double a0 = (p0 - v).dot(u), a1 = (p1 - v).dot(u);
  return p0 + (p1 - p0) * ((at - a0) / (a1 - a0));
}

// Simplified vertex p[at] (its kept neighbours p[prev], p[next]) rounded as
// RoundCorners rounds a vertex: the arc of `radius` tangent to the two kept
// segments, its tangent length at most half of each. Nothing when no dropped
// vertex lies next to it (a sparse corner: RoundCorners rounds it alone, exactly
// as before) or when the arc moves the corner by no more than `tolerance` (file
// units: on a gentle curve of radius r the simplified vertices lie on the curve
// and its chords' sagitta is at most `tolerance`, so the arc cuts a vertex by at
// most radius tolerance / (r - tolerance): no more than `tolerance` when
// r >= radius + tolerance, and the curve stays as drawn).
// The arc is moved onto the stroke where it leaves it: at each tangent point
// the stroke's own point there (where it crosses the normal to the kept segment)
// replaces the arc's, the offset blended linearly along the arc, so the path
// stays continuous.
std::optional<DenseCorner> FitDenseCorner(const std::vector<Eigen::Vector2d>& p, int prev, int at, int next,
                                          double radius, double tolerance) {
  if (prev == at - 1 && next == at + 1) return std::nullopt;
  const Eigen::Vector2d& v = p[at];
  const Eigen::Vector2d d1 = v - p[prev], d2 = p[next] - v;
  const double l1 = d1.norm(), l2 = d2.norm();
  if (!(l1 > 0 && l2 > 0)) return std::nullopt;
  const Eigen::Vector2d u1 = d1 / l1, u2 = d2 / l2;
  const double cross = u1.x() * u2.y() - u1.y() * u2.x();
  const double phi = std::atan2(std::abs(cross), u1.dot(u2));  // turn angle, 0..pi
  if (phi < 1e-3) return std::nullopt;
  const double half = std::min(phi, 3.0) / 2;
  const double t = std::min({radius * std::tan(half), 0.5 * l1, 0.5 * l2});
  const double r = t / std::tan(half);
  if (r * (1 / std::cos(half) - 1) <= tolerance) return std::nullopt;
  // The stroke's last vertex before the first tangent point (projection -t on
  // u1 from v: p[prev]'s is -l1 <= -2t) and its first after the second (+t on u2).
  DenseCorner c;
  c.before = at - 1;
  while (c.before > prev && (p[c.before] - v).dot(u1) > -t) --c.before;
  c.after = at + 1;
  while (c.after < next && (p[c.after] - v).dot(u2) < t) ++c.after;
  const Eigen::Vector2d on_a = Crossing(p[c.before], p[c.before + 1], v, u1, -t);
  const Eigen::Vector2d on_b = Crossing(p[c.after - 1], p[c.after], v, u2, t);
  c.arc = CornerArc(v - u1 * t, u1, cross > 0, r, phi);
  const Eigen::Vector2d da = on_a - c.arc.front(), db = on_b - c.arc.back();
  const double steps = static_cast<double>(c.arc.size() - 1);
  for (size_t k = 0; k < c.arc.size(); ++k) c.arc[k] += (1 - k / steps) * da + (k / steps) * db;
  return c;
}

}  // namespace

std::vector<Eigen::Vector2d> RoundDenseCorners(const std::vector<Eigen::Vector2d>& points, double radius,
                                               double tolerance) {
  std::vector<Eigen::Vector2d> p;
  for (const Eigen::Vector2d& q : points)
    if (p.empty() || (q - p.back()).norm() > 0) p.push_back(q);
  if (!(radius > 0) || !(tolerance > 0) || p.size() < 4) return p;
  const std::vector<int> keys = OneVertexPerCorner(p, SimplifiedVertices(p, tolerance), radius);
  if (keys.size() < 3) return p;
  std::vector<Eigen::Vector2d> out;
  int copied = 0;  // p[0, copied) are in out
  const auto emit = [&](const Eigen::Vector2d& q) {
    if (out.empty() || (q - out.back()).norm() > 0) out.push_back(q);
  };
  for (size_t j = 1; j + 1 < keys.size(); ++j) {
    const auto c = FitDenseCorner(p, keys[j - 1], keys[j], keys[j + 1], radius, tolerance);
    if (!c || c->before < copied) continue;  // none, or overlapping the previous corner's arc
    for (; copied <= c->before; ++copied) emit(p[copied]);
    for (const Eigen::Vector2d& q : c->arc) emit(q);
    copied = c->after;
  }
  for (; copied < static_cast<int>(p.size()); ++copied) emit(p[copied]);
  return out;
}

}  // namespace mg::graph
