// ServingGraph: a frozen graph with everything a request reads beside it, built
// once when the graph is loaded or created (server/graph_registry.cc, the CLI's
// synth and batch, the benchmarks), then shared read-only by every request on it.
// The graph itself (motion_graph.h) keeps nothing of the search or of motion
// matching: their tables are here.
//
// Threading: immutable once made; share it as ServingGraphPtr. A request, a
// session (server/session_store.h) or a MotionMatcher that reads it keeps the
// pointer (or outlives nothing it points into).
#pragma once

#include <memory>
#include <string>

#include "graph/motion_graph.h"
#include "graph/search_tables.h"

namespace mg::graph {

struct MatchingTables;  // feature_search.h

class ServingGraph {
 public:
  // The bundle of `graph` (not null): the path search's tables
  // (ComputeSearchTables over DefaultReachFrames), and motion matching's:
  // `matching` when given (the graph file's stored features, LoadedGraph::matching),
  // else built from the graph's database. A database that cannot be matched (no
  // two feet, every clip too short) gives a bundle without them, and
  // matching_error() says why.
  static std::shared_ptr<const ServingGraph> Make(MotionGraphPtr graph,
                                                  std::shared_ptr<const MatchingTables> matching = nullptr);
  // The search tables alone, for a graph-search-only caller (tests, the
  // search benchmarks, Synthesize's MotionGraph overload): matching() is null.
  static std::shared_ptr<const ServingGraph> ForSearch(MotionGraphPtr graph);

  const MotionGraph& graph() const { return *graph_; }
  const MotionGraphPtr& graph_ptr() const { return graph_; }
  // The path search's per-graph tables (search_tables.h), for SearchWalk.
  const SearchTables& search_tables() const { return search_; }
  // The graph's turning radius, file units (EstimateTurnRadius; 0 when its clips
  // never turn): the radius a request's path has its corners rounded to before
  // the search follows it (synthesis.cc SearchPath), in both bundles.
  double turn_radius() const { return turn_radius_; }
  // The largest joint acceleration of the graph's source clips (every database clip,
  // motion_quality.h LargestJointAcceleration: MeasureJointAcceleration's max),
  // file units / s^2, computed once when the bundle is made: the cap the path
  // fitting's and the foot cleanup's acceleration guards keep their slack under
  // (synthesis.cc FitStage, CleanupStage), in both bundles.
  double source_acceleration() const { return source_acceleration_; }
  // Motion matching's features and index (feature_search.h), or null: see
  // matching_error().
  const MatchingTables* matching() const { return matching_.get(); }
  const std::shared_ptr<const MatchingTables>& matching_ptr() const { return matching_; }
  // Why matching() is null ("" when it is not): the feature build's message, or
  // that this bundle was made without them (ForSearch).
  const std::string& matching_error() const { return matching_error_; }

 private:
  ServingGraph() = default;
  MotionGraphPtr graph_;
  SearchTables search_;
  double turn_radius_ = 0;  // file units
  double source_acceleration_ = 0;  // file units / s^2
  std::shared_ptr<const MatchingTables> matching_;
  std::string matching_error_;
};

using ServingGraphPtr = std::shared_ptr<const ServingGraph>;

// A turning radius the graph's clips comfortably achieve, file units: over the
// clips' floor trajectories, chords of one second before and after each frame
// (a full gait cycle, so the hips' sway cancels); frames where both chords are
// at least 0.1 body length long and the direction turns at >= 10 deg/s give a
// radius (chord length / turn angle); the 20th percentile of those. 0 when the
// clips never turn. Reads every frame of every clip: ServingGraph computes it
// once per graph (turn_radius()).
double EstimateTurnRadius(const MotionGraph& graph);

}  // namespace mg::graph
