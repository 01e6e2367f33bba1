// Synthesis: a request (synthesis_request.h) in, a clip and a report out. Synthesize
// runs the stages of synthesis_stages.h in order (Validate -> Resolve -> Search ->
// Render -> Fit -> Cleanup -> Measure). The rules it follows (start placement, when
// the walk ends, location retries, the report's path figures) are defined in
// docs/synthesis.md.
#pragma once

#include <atomic>

#include "core/result.h"
#include "graph/motion_graph.h"
#include "graph/path_search.h"
#include "graph/serving_graph.h"
#include "graph/synthesis_request.h"

namespace mg::graph {

// Longest walk and latest constraint time (duration_s, pose and location time_s),
// seconds; SynthesisOptions::max_seconds may lower it.
inline constexpr double kMaxSynthesisSeconds = 600;

// Knobs beyond the request, for the server's limits, tests and benchmarks.
struct SynthesisOptions {
  // The path search's knobs (path_search.h): mode, weights, tolerances, beam. Its
  // SearchControls (horizon_s, commit_s, deadline_ms, max_expansions, seed) are
  // ignored: Synthesize takes them from the request.
  PathSearchOptions search;
  // false: validate, search, fit and measure only; SynthesisResult::motion is left
  // empty and the report's path figures come from the walk's (fitted) graph-rate
  // floor samples instead of the output's.
  bool render = true;
  // With a path and location constraints: how many times a walk that misses a
  // location is searched again with the location weight 10x higher (0 = never);
  // docs/synthesis.md "Location retries".
  int location_retries = 2;
  // Most seconds of output motion, in (0, kMaxSynthesisSeconds] (the server's
  // --max-synth-seconds): pose windows are cut there, a duration or location time
  // beyond it is refused (kInvalidArgument), a walk that never covers its path stops.
  double max_seconds = kMaxSynthesisSeconds;
  // Most output frames x skeleton joints at the output frame rate (the server's
  // --max-synth-joint-frames): lowers the walk's length limit as max_seconds does.
  long long max_joint_frames = 16'000'000;
  // Path fitting's limits (used when the request has a path and path_fitting).
  PathFittingOptions fitting;
};

// Checks a request against a graph; the error message names the field:
// "path: expected at least 2 points, got 1", "path[3]: not finite",
// "start.clip: unknown clip 'x'", "constraints.poses[0].frame: 900 outside clip '07_01'
// (0..95 graph frames at 30 fps; source frames 1..381 at 120 fps; ...)". Error
// paths are the JSON request's field paths (constraints.poses[i], constraints.locations[i],
// constraints.duration_s).
Status ValidateRequest(const MotionGraph& graph, const SynthesisRequest& request);

// The request validated, searched (path following and/or constraints), rendered and
// reported on `serving` (a graph and its tables, built once when it was loaded:
// serving_graph.h; immutable, shared across threads). Errors: kInvalidArgument (the
// message names the request field), kUnsatisfiable (a hard constraint missed: names
// it and the best error), kCancelled once *cancel is true (polled by every stage).
Result<SynthesisResult> Synthesize(const ServingGraph& serving, const SynthesisRequest& request,
                                   const SynthesisOptions& options = {}, const std::atomic<bool>* cancel = nullptr);
// For tests: the same on a bundle of `graph` made for this one call (its search
// tables; motion matching's too when the request asks for that method), so the call
// pays for building them. Servers, tools and benchmarks make the bundle once.
Result<SynthesisResult> Synthesize(const MotionGraph& graph, const SynthesisRequest& request,
                                   const SynthesisOptions& options = {}, const std::atomic<bool>* cancel = nullptr);

// Where a walk starts (docs/synthesis.md "Start placement").
struct StartPlacement {
  int node = 0;  // the graph node the walk starts on (MotionGraph::node)
  // W0: the start clip's floor coordinates (FloorSample's) -> world floor (the
  // request's path coordinates), file units, radians. Identity without a path,
  // start_position and start_heading_rad.
  core::FloorTransform transform;
};
// The start node and W0 Synthesize uses for `request` (assumed valid: ValidateRequest)
// on `serving`'s graph: with a path, its first point and the first segment's heading
// of the path the search follows (the request's, corners rounded to the bundle's
// turn_radius()).
Result<StartPlacement> ResolveStart(const ServingGraph& serving, const SynthesisRequest& request);

}  // namespace mg::graph
