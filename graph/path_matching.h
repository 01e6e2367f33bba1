// Monotone matching of a floor trajectory to a floor polyline: the definition of
// "the point of the path a frame is at" that the path measures (motion_quality.h:
// deviation, progress) and the path fitting (path_fitting.h) share.
//
// The polyline P(s) (arc length s in [0, L], file units) is cut into M pieces of
// length h = L / M, about 0.05 body lengths (fewer for very long inputs: at most
// 8e6 frame x piece cells). Each frame f is matched to one piece j_f, the
// sequence j_0 <= j_1 <= ... never going back along the path and chosen by
// dynamic programming to minimise the summed distances; within its piece the
// frame is matched to the nearest point, P(s_f). So a walk that cuts a sharp
// corner is matched to the leg it is on, even where the path turns back towards
// where it came from (a nearest point would stay on the first leg), and a closed
// path ends at its end, not at its start. Within a piece s may step back, by < h.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "graph/polyline.h"

namespace mg::graph {

struct PathMatch {
  std::vector<Eigen::Vector2d> point;  // P(s_f), world floor, file units
  std::vector<double> arc;             // s_f, file units
  std::vector<double> distance;        // |x_f - P(s_f)|, file units
};

// positions: per frame (x, z), file units; `line` valid; body_length > 0 (file
// units; sets the piece length). No positions: an empty match.
PathMatch MatchPathMonotone(const std::vector<Eigen::Vector2d>& positions, const Polyline& line, double body_length);

}  // namespace mg::graph
