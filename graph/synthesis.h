// Synthesis: a request (synthesis_request.h) in, a clip and a report out.
//
//   ValidateRequest -> start node and placement W0 -> pose schedule (time-expanded
//   DP, constraint_search.h) -> SearchWalk (path_search.h) -> FitPath (with a
//   path and request.path_fitting: path_fitting.h, the walk's floor trajectory
//   bent toward the request's path) -> RenderWalk (walk_renderer.h, cut at the
//   walk's end frame, the fitting's corrections applied before foot cleanup)
//   -> report.
//
// Start placement. The start node is request.start (the node of that clip
// nearest the frame; frame -1: the clip's first node) or the graph's default.
// Its first floor sample is put at start_position (default: path[0]) and its
// start direction is turned to start_heading_rad (default: along the first path
// segment). The start direction is the start clip's direction of travel over the
// next second (its facing heading when it moves less than 0.1 body length in
// that time). Without a path and without start_position / start_heading_rad the
// walk stays in the start clip's own coordinates (W0 = identity).
//
// When the walk ends. With duration_s: exactly round(T / dt) + 1 graph frames
// (the output is then time-warped to request.fps). With a path: when it is
// covered, but not before the last location constraint or before every pose
// constraint is met. Constraint-only: at the latest constrained frame (pose
// windows' ends, location times). A safety cap (three times the path's length at
// the graph's mean speed, plus 10 s; at most kMaxSynthesisSeconds) stops a walk
// that never covers its path; the report warns.
//
// Location retries. Locations are hard constraints but soft terms of the search
// (w_l, path_search.h): with a path, a walk that misses one is searched again
// with w_l 10x higher, up to SynthesisOptions::location_retries times, within
// what is left of deadline_ms and max_expansions; the first walk meeting every
// location is kept (else the closest, and the error names the miss). The
// report's search statistics sum the runs.
//
// Report path figures, measured on the rendered output (its travel joint's floor
// trajectory x_f, f = 0 .. frames-1, at the output frame rate) against the
// request's polyline P (its own points; the search follows the same polyline
// with corners rounded to the graph's turning radius, polyline.h RoundCorners),
// L = P's length, file units:
//  - arc_error_*: Kovar et al.'s arc-length error, the objective's path term:
//    e_f = |x_f - P(min(a_f, L))| with a_0 = 0, a_f = a_{f-1} + |x_f - x_{f-1}|
//    (the output's own travelled floor distance). arc_error_mean / _max = mean /
//    largest e_f; arc_error_sum_sq = sum_f e_f^2 (file units^2), the objective
//    (Kovar 2002, section 5) evaluated on the output.
//  - path_error_*: deviation from the path, graph::MeasurePathDeviation's tracked
//    projection: d_f = |x_f - P(s_f)|, s_f the projection of x_f tracked along
//    the polyline (motion_quality.h). Unlike e_f it does not grow when the walk
//    is slower or faster than its reference point; it is the figure the quality
//    targets (docs/quality.md) use.
//  - progress = s_last / L; final_distance = |x_last - P(L)|.
// *_bl: the same divided by the body length bl (Skeleton::CharacteristicLength: the
// standing height read from the frames, core/body_analysis.h).
#pragma once

#include <atomic>

#include "core/result.h"
#include "graph/motion_graph.h"
#include "graph/path_search.h"
#include "graph/synthesis_request.h"

namespace mg::graph {

// Times (duration, pose and location times) are limited to this many seconds.
inline constexpr double kMaxSynthesisSeconds = 600;

// Knobs beyond the request, for tests and benchmarks.
struct SynthesisOptions {
  // Search knobs (path_search.h): mode (kGreedy = the one-edge-at-a-time
  // baseline), weights, tolerances. Its SearchControls (horizon_s, commit_s,
  // deadline_ms, max_expansions, seed) are taken from the request.
  PathSearchOptions search;
  bool render = true;   // false: search and report only (motion left empty)
  // With a path and location constraints: searches again with the location
  // weight 10x higher while a location is missed, at most this many times
  // (Synthesize, "location retries").
  int location_retries = 2;
  // Output size limits, applied before any search or rendering (the server's
  // --max-synth-seconds / --max-synth-joint-frames): whatever the constraints ask
  // (a pose tolerance of an hour, a path that is never covered), the walk has at
  // most max_seconds of motion (at most kMaxSynthesisSeconds) and at most
  // max_joint_frames output frames x skeleton joints; pose windows are cut at that
  // end, a duration or location beyond it is refused (kInvalidArgument).
  double max_seconds = kMaxSynthesisSeconds;
  long long max_joint_frames = 16'000'000;
  // Path fitting (request.path_fitting): the displacement map's limits.
  PathFittingOptions fitting;
};

Result<SynthesisResult> Synthesize(const MotionGraph& graph, const SynthesisRequest& request,
                                   const SynthesisOptions& options, const std::atomic<bool>* cancel = nullptr);

// The start node and W0 Synthesize uses for a request (request assumed valid).
struct StartPlacement {
  int node = 0;
  core::FloorTransform transform;
};
Result<StartPlacement> ResolveStart(const MotionGraph& graph, const SynthesisRequest& request);

}  // namespace mg::graph
