// The synthesis (graph search) as a pipeline of stages, each callable alone:
//
//   Validate -> Resolve -> Search -> Render -> Fit -> Cleanup -> Measure
//
// Synthesize (synthesis.h) runs them in this order for SynthesisMethod::kGraphSearch.
// The graph is shared and never changed; a request's state is the values passed from
// one stage to the next. Coordinates are the graph's canonical floor (Y up, file
// units); Synthesize maps a source layout's coordinates in and out.
#pragma once

#include <atomic>
#include <chrono>
#include <memory>
#include <optional>
#include <vector>

#include "core/result.h"
#include "graph/constraint_search.h"
#include "graph/motion_graph.h"
#include "graph/motion_quality.h"
#include "graph/path_fitting.h"
#include "graph/path_search.h"
#include "graph/pose_match.h"
#include "graph/render_steps.h"
#include "graph/synthesis.h"
#include "graph/walk_renderer.h"

namespace mg::graph {

// Validate: the request in clip / frame form (start and pose positions given as source
// frames or seconds mapped to graph frames; poses given as motions replaced by their
// nearest kept graph frame, pose_match.h; kCancelled once *cancel is true), then
// checked by ValidateRequest.
struct ValidatedRequest {
  SynthesisRequest request;                       // clip / frame form
  std::vector<std::optional<PoseMatch>> matched;  // per pose constraint: its match when given as a pose
  std::chrono::steady_clock::time_point start;    // the search deadline counts from here
};
Result<ValidatedRequest> ValidateStage(const MotionGraph& graph, const SynthesisRequest& request,
                                       const std::atomic<bool>* cancel = nullptr);

// Resolve: the start (ResolveStart) and the search problem: the path with corners
// rounded to the graph's turning radius (the bundle's turn_radius()), the output's length limit (options.max_seconds,
// max_joint_frames; a duration, location or pose window beyond it is refused), the pose
// schedule (kUnsatisfiable when a pose cannot be played in its window) and the location
// targets. `request` as ValidateStage gives it.
struct ResolvedSynthesis {
  SearchProblem problem;                   // problem.stages points into schedule
  std::unique_ptr<PoseSchedule> schedule;  // null without pose constraints
  std::vector<PoseTarget> targets;         // ResolvePoseTargets, windows cut at the limit
  std::vector<double> location_tolerance;  // per location constraint, file units
};
Result<ResolvedSynthesis> ResolveStage(const ServingGraph& serving, const SynthesisRequest& request,
                                       const SynthesisOptions& options, const std::atomic<bool>* cancel = nullptr);

// Search: SearchWalk on the bundle's graph and search tables, with the request's
// knobs (horizon_s, commit_s, seed; deadline_ms counted from `start`,
// max_expansions), again with the location weight 10x higher while a location is
// missed (location retries, synthesis.h). The walk kept, its constraint checks and
// the statistics summed over the runs.
struct SearchedWalk {
  SearchOutcome outcome;
  std::vector<ConstraintError> checks;  // CheckConstraints of outcome's walk
  SearchStats stats;
};
Result<SearchedWalk> SearchStage(const ServingGraph& serving, const SynthesisRequest& request,
                                 const ResolvedSynthesis& resolved, const SynthesisOptions& options,
                                 std::chrono::steady_clock::time_point start, const std::atomic<bool>* cancel = nullptr);

// Render: the walk's frames placed and blended at the graph's frame rate, cut at its
// end frame (RenderStitched; no fitting, cleanup or time warp yet).
Result<RenderedWalk> RenderStage(const MotionGraph& graph, const SynthesisRequest& request, const SearchedWalk& searched,
                                 const std::atomic<bool>* cancel = nullptr);

// Fit: with a path and request.path_fitting, the per-frame floor corrections bending
// the walk toward the request's path (FitPath on the walk's floor samples; location
// targets stay pinned; options.fitting), applied to `rendered` when given; with it,
// the fitting's acceleration guard on the rendered walk's joints, capped at
// `source_acceleration` (u/s^2, ServingGraph::source_acceleration; <= 0: options.fitting's
// own cap). nullopt without a path or with path fitting off.
Result<std::optional<PathFitting>> FitStage(const MotionGraph& graph, const SynthesisRequest& request,
                                            const ResolvedSynthesis& resolved, const SearchedWalk& searched,
                                            const SynthesisOptions& options, RenderedWalk* rendered = nullptr,
                                            double source_acceleration = 0);

// Cleanup: foot-skate cleanup (request.foot_cleanup; its acceleration guard's cap
// `source_acceleration`, u/s^2, <= 0: none) and the time warp to request.fps (FinishRender).
Status CleanupStage(const MotionGraph& graph, const SynthesisRequest& request, RenderedWalk* rendered,
                    const std::atomic<bool>* cancel = nullptr, double source_acceleration = 0);

// Measure: the result: the walk, its motion (empty when rendered is null), and the
// report: segments, constraints, frames, path figures measured on the output (or, not
// rendered, on the fitted walk samples), warnings. kUnsatisfiable, naming the field, when
// a hard constraint is not met.
Result<SynthesisResult> MeasureStage(const MotionGraph& graph, const ValidatedRequest& validated,
                                     const ResolvedSynthesis& resolved, SearchedWalk searched,
                                     const std::optional<PathFitting>& fit, RenderedWalk* rendered);

// The report's path figures (path_error_*, final_distance, progress, arc_error_*) from
// a path deviation (motion_quality.h) and the body length bl; Measure's and motion
// matching's.
void SetPathFigures(const PathDeviation& pd, double bl, SynthesisReport* report);

}  // namespace mg::graph
