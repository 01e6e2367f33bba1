// Path fitting by motion warping (Witkin & Popovic 1995 displacement maps, applied
// to the travel trajectory as in Gleicher 2001, "Motion path editing"): after the
// search, the walk's floor trajectory is bent toward the requested path by a
// smooth per-frame rigid floor correction, which the renderer applies to each
// pose before the foot cleanup (walk_renderer.h RenderOptions::corrections). The
// cleanup's limb IK then holds the planted feet the correction would slide.
//
// Definitions (graph-rate frames f = 0 .. F-1, world floor, file units):
//  x_f, h_f   the walk's travel-joint floor position and heading (WalkFloorSamples)
//  t_f        the point of the path x_f is matched to: the monotone matching the
//             path measures use (path_matching.h: never going back along the path,
//             the summed distances least), so a walk that cuts a corner of a path
//             turning back is pulled to the leg it is on
//  d_f        the position displacement: the minimiser of
//               sum_f |x_f + d_f - t_f|^2 + mu sum_f |d_{f+1} - 2 d_f + d_{f-1}|^2,
//             mu = (smooth_s / dt)^4 (a low pass with a time constant ~ smooth_s),
//             with t_f re-matched to x_f + d_f and solved again (`iterations` times)
//  limits     speed: |d_{f+1} - d_f| <= max_speed_change * |x_{f+1} - x_f| (the
//             walk's floor speed changes by at most that fraction; a character
//             standing still is not slid) and <= max_step - |x_{f+1} - x_f| (no
//             step grows beyond max_step); offset |d_f| <= max_offset_bl body
//             lengths. Where a frame breaks them, d is scaled down by a smooth
//             factor around it (a running minimum widened by smooth_s, then a
//             moving average), repeated until every frame keeps them
//  phi_f      the heading offset: the change of the direction of travel over
//             +-heading_window_s (chord x_{f+w} - x_{f-w} before and after the
//             displacement; 0 where the chord is shorter than 0.1 bl), clamped to
//             max_heading_deg and then rate-limited to max_turn_rate_deg_s of extra
//             turning (forward and backward passes)
//  C_f        the correction: rotate by phi_f about x_f, then translate by d_f:
//             the travel joint goes to x_f + d_f, the heading to h_f + phi_f.
//  end        when the walk's last frame is matched within max_offset_bl of the
//             path's length (the walk ended at the path's end, as the search's end
//             rule lets it: within end_tolerance_bl of the last point, or past it),
//             its data term is replaced by a weight of 1e8 on |x_{F-1} + d_{F-1} -
//             P(L)|^2: the walk ends on the path's last point, the offset spread
//             over the frames before by the smoothing (and the limits below still
//             hold). Off with end_at_path_end = false, or when the last frame is pinned
//  pinned     frames where C_f is the identity (d_f = 0, phi_f = 0): location
//             constraints the search met stay met. The data term there is
//             replaced by a weight of 1e8 on |d_f|^2, and |phi| is first capped to
//             the turn rate times the distance to the nearest pinned frame.
// Nothing depends on the world frame: every quantity moves with the request.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/floor_transform.h"
#include "core/result.h"
#include "graph/motion_graph.h"

namespace mg::graph {

struct PathFittingOptions {
  double smooth_s = 0.5;            // displacement map time constant, seconds
  int iterations = 3;               // re-match and solve
  double max_speed_change = 0.15;   // |delta d| per frame, as a fraction of the frame's floor step
  double max_offset_bl = 0.5;       // |d|, body lengths
  double heading_window_s = 0.5;    // half-width of the direction-of-travel chord, seconds
  double max_heading_deg = 20;      // |phi|
  double max_turn_rate_deg_s = 30;  // |phi_{f+1} - phi_f| / dt
  // No corrected floor step longer than max(this, the frame's own step), file
  // units per frame (the graph's largest clip step keeps the output's steps
  // within the sources'); <= 0: no such limit.
  double max_step = 0;
  bool end_at_path_end = true;      // the walk's end goes to the path's last point (above)
};

// What the fitting changed (all zero when it did nothing).
struct PathFittingReport {
  bool applied = false;
  double max_offset = 0;            // largest |d_f|, file units
  double max_offset_bl = 0;         // the same in body lengths
  double max_heading_deg = 0;       // largest |phi_f|
  double max_speed_change = 0;      // largest relative change of a frame's floor step, | |x'_{f+1} - x'_f| / |x_{f+1} - x_f| - 1 | over moving frames
  double max_extra_turn_deg_s = 0;  // largest |phi_{f+1} - phi_f| / dt
  double mean_error_before_bl = 0;  // mean |x_f - t_f| (the matched distance) before and after, body lengths
  double mean_error_after_bl = 0;
};

struct PathFitting {
  std::vector<core::FloorTransform> corrections;  // C_f per graph-rate frame (world -> world)
  PathFittingReport report;
};

// `samples`: the walk's world floor samples per graph-rate frame (x_f, h_f);
// `path`: the requested polyline (>= 2 points, world floor, file units);
// dt: frame time, s; bl: body length, file units. Errors (kInvalidArgument):
// fewer than 2 path points, non-finite samples, options out of range.
Result<PathFitting> FitPath(const std::vector<FloorSample>& samples, const std::vector<Eigen::Vector2d>& path, double dt,
                            double bl, const PathFittingOptions& options = {}, const std::vector<int>& pinned = {});

}  // namespace mg::graph
