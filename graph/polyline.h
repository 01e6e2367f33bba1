// Floor polylines: the paths a walk follows, parameterised by arc length, and
// the corner rounding the synthesis applies to them.
#pragma once

#include <Eigen/Core>
#include <algorithm>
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
  double length() const { return length_; }
  const std::vector<Eigen::Vector2d>& points() const { return points_; }
  // Arc length at each point (0 first, length() last).
  const std::vector<double>& arc_lengths() const { return cum_; }
  // P(s), s clamped to [0, L]. `segment` is an in/out cursor (start at 0): the
  // segment holding s (off the cursor's segment: the first one ending at or after
  // s). O(1) for any s, wherever the cursor is: an arc-length bucket table.
  Eigen::Vector2d At(double s, int* segment) const {
    int i = *segment;
    if (!(i >= 0 && i < segments_ && s >= cum_[i] && s <= cum_[i + 1])) {  // off the cursor's segment
      if (!(s > 0 && s < length_)) return AtSearch(s, segment);           // clamped, NaN, no segment
      i = bucket_[std::min(static_cast<int>(s * inv_bucket_width_), last_bucket_)];
      while (s > cum_[i + 1]) ++i;          // stops on the last segment: s < L
      while (i > 0 && s <= cum_[i]) --i;    // a bucket start rounded past s
      *segment = i;
    }
    return points_[i] + (s - cum_[i]) * dir_[i];
  }
  // At() for a cursor that moves forward (s at or past the start of the cursor's
  // segment, as along a walk): the same point and cursor, found by stepping on
  // from the cursor's segment instead of through the bucket table (a step of a
  // walk crosses a few segments at most; farther, the bucket table). Any other s: At().
  Eigen::Vector2d AtOnward(double s, int* segment) const {
    int i = *segment;
    if (!(i >= 0 && i < segments_ && s >= cum_[i] && s < length_)) return AtSearch(s, segment);
    for (const int far = i + 16; s > cum_[i + 1];)  // stops on the last segment: s < L = cum_[segments_]
      if (++i == far) return AtSearch(s, segment);  // farther on: the bucket table
    *segment = i;
    return points_[i] + (s - cum_[i]) * dir_[i];
  }
  // Unit direction of segment i.
  Eigen::Vector2d Direction(int i) const { return dir_[i]; }

 private:
  Eigen::Vector2d AtSearch(double s, int* segment) const;  // At() through the bucket table (any s: clamped, NaN, no segment too)
  std::vector<Eigen::Vector2d> points_, dir_;
  std::vector<double> cum_;  // arc length at each point
  // Arc-length buckets of width L / bucket_.size(): bucket_[b] is the first segment
  // ending at or after b * width (AtSearch's start; a few steps at most from there).
  std::vector<int> bucket_;
  double inv_bucket_width_ = 0;  // buckets per file unit of arc length
  int last_bucket_ = 0;          // bucket_.size() - 1
  int segments_ = 0;             // dir_.size()
  double length_ = 0;            // cum_.back(), file units
};

// The polyline with every corner replaced by a circular arc of `radius` (file
// units; smaller where the neighbouring segments are too short for it), sampled
// every <= 5 degrees. A character turns with a finite radius: following the
// arc-length objective around a sharp corner would otherwise leave it behind
// the reference point for the rest of the path by the distance the cut corner
// saves. radius <= 0 returns the points unchanged.
std::vector<Eigen::Vector2d> RoundCorners(const std::vector<Eigen::Vector2d>& points, double radius);

// The corners of a densely drawn polyline rounded as RoundCorners rounds a
// sparse one's. On a stroke (a vertex every few cm) a corner is spread over many
// vertices, and RoundCorners, which rounds each vertex within half of its
// neighbouring segments, leaves it about as sharp as drawn. Here the polyline is
// simplified first (Douglas-Peucker at `tolerance`, file units); each kept vertex
// with dropped vertices next to it is a corner whose arc of `radius` (tangent
// length at most half of each kept segment) replaces the stroke between its
// tangent points, moved onto the stroke where it leaves it (the offset to the
// stroke there blended along the arc, so the path stays continuous). Two kept
// vertices of one corner (the simplification's segments can meet a smoothed
// corner askew and keep two vertices of it a few tolerances apart) are merged
// first. A kept vertex whose arc would move it by no more than `tolerance` is
// left as drawn: a gentle curve (an arc of a drawn circle, an S curve), whose
// kept vertices lie on it and whose kept segments cut it by at most
// `tolerance`, is not changed when its radius is >= radius + tolerance (nor
// merged when >= 2 radius: tests/graph/polyline_test.cc); tighter curves move by
// less than `tolerance`. A polyline whose vertices all survive the
// simplification (any sparse one: corners farther apart than `tolerance` from
// the chords of their neighbours) comes back as it was, corners left to
// RoundCorners. Consecutive duplicate points are dropped. Work: at most 64
// distance evaluations per vertex in the simplification (beyond that the
// polyline comes back unchanged) and O(n) after it. radius <= 0 or
// tolerance <= 0 returns the points unchanged.
std::vector<Eigen::Vector2d> RoundDenseCorners(const std::vector<Eigen::Vector2d>& points, double radius,
                                               double tolerance);

// The polyline's vertices low-passed along its arc length: each interior vertex
// goes to the Gaussian-weighted mean (standard deviation `sigma`, file units) of
// the vertices within 3 sigma of arc length of it (at most 64 a side), the
// polyline odd-reflected about its end points, which stay. Only vertices closer
// together than a few sigma move: a sparse polyline (corners whose neighbours
// are farther than 3 sigma) comes back exactly as it was, while a dense one's
// jitter (a hand's stroke, a recorded root) goes, and with it the arc length
// the jitter adds, which the search's arc-length reference would make a walk
// spend. A densely sampled curve of radius r moves inward by about
// sigma^2 / (2 r). sigma <= 0 returns the points unchanged.
std::vector<Eigen::Vector2d> SmoothDenseVertices(const std::vector<Eigen::Vector2d>& points, double sigma);

}  // namespace mg::graph
