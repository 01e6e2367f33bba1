// Floor polylines: the paths a walk follows, parameterised by arc length, and
// the corner rounding the synthesis applies to them.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace mg::graph {

// A floor polyline (x, z), file units, parameterised by arc length.
class Polyline {
 public:
  Polyline() = default;
  // Consecutive duplicate points are dropped.
  explicit Polyline(const std::vector<Eigen::Vector2d>& points);
  // At least one segment of positive length.
  bool valid() const { return points_.size() >= 2; }
  double length() const { return cum_.empty() ? 0.0 : cum_.back(); }
  const std::vector<Eigen::Vector2d>& points() const { return points_; }
  // Arc length at each point (0 first, length() last).
  const std::vector<double>& arc_lengths() const { return cum_; }
  // P(s), s clamped to [0, L]. `segment` is an in/out cursor (start at 0): the
  // segment holding s; from a cursor at or before s the lookup is amortised O(1).
  Eigen::Vector2d At(double s, int* segment) const {
    const int i = *segment;  // fast path: s on the cursor's segment (the same point AtSearch gives)
    if (i >= 0 && i + 1 < static_cast<int>(cum_.size()) && s >= cum_[i] && s <= cum_[i + 1])
      return points_[i] + (s - cum_[i]) * dir_[i];
    return AtSearch(s, segment);
  }
  // Unit direction of segment i.
  Eigen::Vector2d Direction(int i) const { return dir_[i]; }

 private:
  Eigen::Vector2d AtSearch(double s, int* segment) const;  // At() off the cursor's segment
  std::vector<Eigen::Vector2d> points_, dir_;
  std::vector<double> cum_;  // arc length at each point
};

// The polyline with every corner replaced by a circular arc of `radius` (file
// units; smaller where the neighbouring segments are too short for it), sampled
// every <= 5 degrees. A character turns with a finite radius: following the
// arc-length objective around a sharp corner would otherwise leave it behind
// the reference point for the rest of the path by the distance the cut corner
// saves. radius <= 0 returns the points unchanged.
std::vector<Eigen::Vector2d> RoundCorners(const std::vector<Eigen::Vector2d>& points, double radius);

}  // namespace mg::graph
