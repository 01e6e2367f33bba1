#include "graph/polyline.h"

#include <algorithm>
#include <cmath>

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
    const Eigen::Vector2d a = p[i] - u1 * t;
    // Centre: from a, perpendicular to u1 towards the turn side.
    const Eigen::Vector2d n1 = cross > 0 ? Eigen::Vector2d(-u1.y(), u1.x()) : Eigen::Vector2d(u1.y(), -u1.x());
    const Eigen::Vector2d c = a + n1 * r;
    const int steps = std::max(1, static_cast<int>(std::ceil(phi / (5.0 * M_PI / 180))));
    const Eigen::Vector2d v0 = a - c;
    for (int k = 0; k <= steps; ++k) {
      const double ang = (cross > 0 ? 1 : -1) * phi * k / steps;
      const double ca = std::cos(ang), sa = std::sin(ang);
      const Eigen::Vector2d q = c + Eigen::Vector2d(ca * v0.x() - sa * v0.y(), sa * v0.x() + ca * v0.y());
      if ((q - out.back()).norm() > 1e-9 * (1 + radius)) out.push_back(q);
    }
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

}  // namespace mg::graph
