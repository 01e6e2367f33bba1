// Path fitting: after the search, the walk's floor trajectory is bent toward the
// requested path by a smooth per-frame rigid floor correction C_f (a displacement
// map, Witkin & Popovic 1995, on the travel trajectory as in Gleicher 2001), which
// the renderer applies to each pose before the foot cleanup (walk_renderer.h
// RenderOptions::corrections). The symbols below (x_f, t_f, d_f, phi_f, C_f) and the
// solve are defined in docs/synthesis.md "Path fitting". Frames f are graph-rate
// frames of the walk; positions are world floor (x, z), file units; nothing depends
// on the world frame.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/floor_transform.h"
#include "core/result.h"
#include "graph/motion_graph.h"

namespace mg::graph {

struct PathFittingOptions {
  // Time constant of the displacement map's low pass, seconds (the smoothness
  // weight mu = (smooth_s / dt)^4), > 0.
  double smooth_s = 0.5;
  // Solves of d, each after re-matching t_f to the displaced walk x_f + d_f, >= 1.
  int iterations = 3;
  // Most change of a frame's floor step, as a fraction of its own step:
  // |d_{f+1} - d_f| <= max_speed_change * |x_{f+1} - x_f| (a standing walk stays put).
  double max_speed_change = 0.15;
  // Most displacement |d_f|, body lengths.
  double max_offset_bl = 0.5;
  // Half-width of the chord x_{f+w} - x_{f-w} whose turn gives phi_f, seconds.
  double heading_window_s = 0.5;
  // Most heading offset |phi_f|, degrees.
  double max_heading_deg = 20;
  // Most extra turning |phi_{f+1} - phi_f| / dt, degrees per second.
  double max_turn_rate_deg_s = 30;
  // No corrected floor step longer than max(this, the frame's own step), file
  // units per graph frame (Synthesize passes the graph's largest clip step, so the
  // output's steps stay within the sources'); <= 0: no such limit.
  double max_step = 0;
  // When the walk ended at the path's end, its last frame is moved onto the path's
  // last point (docs/synthesis.md, "end"); false: fitted like every other frame.
  bool end_at_path_end = true;
  // The acceleration guard (FitPath with the walk's joints): the fitted walk's largest
  // joint acceleration may exceed the unfitted walk's by at most acceleration_slack
  // (relative), and not past acceleration_cap (u/s^2; <= 0: none) unless the unfitted
  // walk already does (motion_quality.h AllowedAcceleration). Where a joint would, the
  // correction (d_f and phi_f) is scaled down around that frame: by kGuardKeep there,
  // eased back to 1 over smooth_s either side, the limits above applied again; 6 such
  // rounds, then 4 that scale it to 0 there; what is left is kept (guard_gave_up).
  // Synthesize passes the sources' largest as the cap (ServingGraph::source_acceleration):
  // on cmu_max/ the heading offsets alone took the suite's walks from the sources' 2466
  // to 2476 u/s^2 (docs/quality.md, "The path fitting's acceleration guard").
  bool limit_acceleration = true;
  double acceleration_slack = 0.03;
  double acceleration_cap = 0;
};

// The walk's joints for the acceleration guard: world positions (file units) of every
// joint at every graph-rate frame of the walk, frame-major, num_joints per frame, before
// any correction (core::GlobalPositions of the rendered walk). Null: no guard.
struct WalkJoints {
  const std::vector<Eigen::Vector3d>* positions = nullptr;
  int num_joints = 0;
};

// What the fitting changed (all zero when it did not run).
struct PathFittingReport {
  bool applied = false;             // the fitting ran (a walk of >= 3 frames); false: identity corrections
  double max_offset = 0;            // largest |d_f|, file units
  double max_offset_bl = 0;         // the same in body lengths
  double max_heading_deg = 0;       // largest |phi_f|, degrees
  // Largest relative change of a moving frame's floor step,
  // | |x'_{f+1} - x'_f| / |x_{f+1} - x_f| - 1 | (x' the corrected walk).
  double max_speed_change = 0;
  double max_extra_turn_deg_s = 0;  // largest |phi_{f+1} - phi_f| / dt, degrees per second
  // Mean matched distance |x_f - t_f| before and after the fitting, body lengths.
  double mean_error_before_bl = 0;
  double mean_error_after_bl = 0;
  // The acceleration guard: rounds that scaled the correction
  // down (0: no joint beyond the limit, or no guard), and whether the last round still
  // left one beyond it (that result is kept).
  int guard_rounds = 0;
  bool guard_gave_up = false;
};

struct PathFitting {
  // C_f per graph-rate frame of the walk: world floor -> world floor (rotate by
  // phi_f about x_f, then translate by d_f); the identity on pinned frames.
  std::vector<core::FloorTransform> corrections;
  PathFittingReport report;
};

// The corrections for one walk. `samples`: its world floor samples per graph-rate
// frame (x_f, h_f; WalkFloorSamples); `path`: the requested polyline (>= 2 points,
// world floor, file units); dt: graph frame time, seconds; bl: body length, file
// units; `pinned`: frames whose correction must be the identity (met location
// constraints), indices into `samples` (others ignored); `joints`: the walk's joints
// for the acceleration guard (options.limit_acceleration), one frame per sample.
// Errors (kInvalidArgument): dt or bl not > 0, fewer than 2 distinct path points,
// non-finite samples, options out of range, joints given for another frame count.
Result<PathFitting> FitPath(const std::vector<FloorSample>& samples, const std::vector<Eigen::Vector2d>& path, double dt,
                            double bl, const PathFittingOptions& options = {}, const std::vector<int>& pinned = {},
                            const WalkJoints& joints = {});

}  // namespace mg::graph
