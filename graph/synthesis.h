// Synthesis: a request (synthesis_request.h) in, a clip and a report out.
//
//   ValidateRequest -> start node and placement W0 -> pose schedule (time-expanded
//   DP, constraint_search.h) -> SearchWalk (path_search.h) -> RenderWalk
//   (walk_renderer.h, cut at the walk's end frame) -> report.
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
// Report path figures are measured on the rendered output (its travel joint,
// graph::MeasurePathDeviation): path_error_* is the arc-length error of the
// objective (distance to the polyline point at the walk's own travelled
// distance), progress is how far along the polyline the output ends (tracked
// projection), final_distance the distance from the last frame to the path's end.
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
  // baseline), weights, tolerances. horizon_s, commit_s, deadline_ms,
  // max_expansions and seed are taken from the request.
  PathSearchOptions search;
  bool render = true;   // false: search and report only (motion left empty)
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
