// Path search: a graph walk that follows a floor polyline (Kovar, Gleicher,
// Pighin 2002, section 5) and meets timed constraints, by rounds of
// branch-and-bound over walk extensions within an optimisation horizon.
// SearchWalk minimises the cost J of docs/path_search.md (path deviation at the
// walk's own arc length, time, transitions, location targets; pose constraints
// are hard), each round optimal within the tolerances. That page also has the
// bounds, the beam, state merging, stall recovery and the measurements behind
// the defaults.
//
// Frames and units: floor positions (x, z) in file units, headings in radians
// (core/floor_transform.h), output frames at the graph's frame time; bl =
// Skeleton::CharacteristicLength(). The search runs in the request's own frame
// (CanonicalFrame), so that a request moved by a rigid floor transform gives
// the same walk, moved by it.
//
// Threading: the graph and its search tables (search_tables.h, built once per
// graph: ServingGraph::search_tables) are only read; all scratch lives in the
// call. Deterministic for a graph, problem and seed unless the deadline stops a
// round or narrows its beam (limits shorter than the walk needs: docs/path_search.md,
// "Short limits").
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <cstdint>
#include <optional>
#include <vector>

#include "core/floor_transform.h"
#include "core/result.h"
#include "graph/motion_graph.h"
#include "graph/polyline.h"
#include "graph/search_controls.h"
#include "graph/search_stats.h"
#include "graph/walk.h"

namespace mg::graph {

struct SearchTables;  // search_tables.h

// Discrete timed constraints that a walk must meet, checked on the time-expanded
// graph (constraint_search.h PoseSchedule implements it). Stages 0..K: stage s
// means the first s constraints are met.
class StageOracle {
 public:
  virtual ~StageOracle() = default;
  virtual int num_stages() const = 0;  // K
  // Can a walk at node `node` whose next edge starts at output frame `frame`,
  // with constraints [stage, K) still to meet, still meet them all?
  virtual bool Feasible(int stage, int frame, int node) const = 0;
  struct Advance {
    int stage = 0;          // stage after playing the edge
    int last_event = -1;    // output frame at which the last constraint met in this edge plays (-1: none)
  };
  // Plays edge `edge` starting at output frame `frame` in stage `stage`.
  virtual Advance Play(int stage, int edge, int frame) const = 0;
};

// Be at `position` (world floor, file units) at output frame `frame`, optionally
// facing `facing` (world heading, radians).
struct LocationTarget {
  int frame = 0;
  Eigen::Vector2d position{0, 0};
  std::optional<double> facing;
};

struct SearchProblem {
  // The node the walk starts at, 0..num_nodes - 1.
  int start_node = 0;
  // W0: the start node's clip coordinates -> world (where and which way the
  // walk starts).
  core::FloorTransform start;
  // The floor polyline to follow (world, file units); !valid(): no path terms,
  // and end_frame must end the walk.
  Polyline path;
  // Floor positions (and headings) to be at on given output frames: soft terms
  // weighted by location_weight; any order.
  std::vector<LocationTarget> locations;
  // The pose constraints (constraint_search.h PoseSchedule), hard: only walks
  // that meet them all are considered. Null: none. Not owned.
  const StageOracle* stages = nullptr;
  // > 0: the walk has exactly this many output frames (duration, or a
  // constraint-only walk); its last edge is cut. <= 0: the path ends it.
  int end_frame = -1;
  // With a path: the walk does not end before this many output frames.
  int min_frames = 1;
  // Safety cap on output frames (>= 1): a walk that reaches it ends there,
  // capped, whether the path is covered or not.
  int max_frames = 1 << 20;
};

enum class SearchMode {
  kBranchAndBound,  // rounds of best-first branch and bound (the default)
  kExhaustive,      // the same rounds, every extension enumerated depth first (reference for tests; exponential)
  kGreedy,          // baseline: each step takes the edge with the best immediate score estimate
};

// The objective's weights and the search's approximations. horizon_s,
// commit_s, deadline_ms, max_expansions and seed: SearchControls. Rationale and
// measurements: docs/path_search.md.
struct PathSearchOptions : SearchControls {
  SearchMode mode = SearchMode::kBranchAndBound;
  // Time cost per output frame with a path: lambda = (time_weight bl)^2. Makes
  // lingering cost something (a standing walk has no path error).
  double time_weight = 0.05;
  // w_t: a transition edge costs w_t k (cost bl)^2 (k the graph's window
  // frames, cost the transition's unit-free cost).
  double transition_weight = 1.0;
  // w_l: a location target costs w_l |p - x|^2, and w_l (bl / 2)^2 per squared
  // radian of heading error when it has a facing.
  double location_weight = 100.0;
  // The walk's end with a path: within end_tolerance_bl body lengths of the
  // path's last point once its length is covered, or end_extra_bl beyond the
  // path's length.
  double end_tolerance_bl = 0.1;
  double end_extra_bl = 1.0;
  // Absolute pruning slack: a prefix is cut when its bound exceeds the best
  // score minus H (tolerance_bl bl)^2, so each round's score is within that of
  // the round's optimum (0: exact).
  double tolerance_bl = 0.01;
  // Relative pruning slack: also cut when the bound exceeds (1 -
  // relative_tolerance) times the best score, clamped to 0..0.5 (0: exact).
  double relative_tolerance = 0.1;
  // State merging (kBranchAndBound): of the prefixes that reach the same node
  // and frame (same pose stage and next location) with their next frame's
  // position, heading and arc length in the same cell (merge_cell_bl body
  // lengths, merge_angle_rad), only the cheapest is searched on. 0: off.
  double merge_cell_bl = 0.02;
  double merge_angle_rad = 0.035;
  // Beam (kBranchAndBound): at most beam_width expansions per output frame of
  // a round, the best-bounded prefixes; a child whose frame is full is not
  // played. An approximation; 0: off (exact within the tolerances). Narrower in
  // a round that the limits (deadline_ms, max_expansions) leave less than a
  // full round takes (SearchStats::narrowed_rounds).
  int beam_width = 64;
  // Beam diversity: at most half of a frame's beam (rounded up) goes to
  // prefixes whose next frame heads into one of beam_heading_sectors equal
  // heading sectors (request frame; sector 0 starts at the path's start
  // direction). <= 1: off.
  int beam_heading_sectors = 8;
  // Stall recovery (kBranchAndBound, a path, no pose or duration constraints):
  // when the walk moved less than v_ref / 4 per frame over the last 2 H frames
  // with the path not covered, it goes back H frames before that stretch and
  // searches it again with a 2 H horizon (at most the 8 s reach table), 2 C
  // frames committed per round and half the beam past H; at most 4 times a walk.
  bool stall_recovery = true;
  // With stall_recovery: a stall found before it is walked. A plain round whose
  // committed part would move less than v_ref / 4 per frame (the path not
  // covered) is searched again as a recovery round before anything is
  // committed; a recovery round whose committed part would, counts as a stall
  // (same budget and time weight) and goes back 2 H frames.
  bool stall_replan = true;
  // With stall_replan: a replan whose plan stands still over its commit and the
  // commit after it goes back at once, 2 H frames before the frame its commit
  // reaches, as a stall ahead found there (the next recovery round, which as a
  // rule stands still too, is not searched). Off: the replan is committed and
  // the next round decides.
  bool stall_early_backtrack = true;
  // The k-th stall in a row at one stretch (each within 2 H frames of the last)
  // searches with time_weight x (1 + stall_time_weight_step (k - 1)).
  // SearchOutcome::cost is J with the plain time weight all the same.
  double stall_time_weight_step = 0.5;
  // Re-anchoring of the arc-length reference (with a path), body lengths; <= 0:
  // off. A walk's floor arc a grows faster than its progress along the path
  // (the hips sway: ~0.15 % of the distance on cmu/), so on a long path P(a)
  // runs ever farther ahead of the character: late corners are cut and swaying
  // (brisk) clips look costly. At the start of a round, when the character's
  // last counted position projects onto the path (searched within 4 drifts
  // behind a) more than anchor_drift_bl behind a, and lies within
  // anchor_drift_bl of the path there, a is set back to the projection (in all
  // at most 5 % of the arc walked, so that a walk making no headway still ends). 0.15 bl, the largest deviation the quality targets allow: short
  // paths rarely drift that far (5 of the bench's 200 suite walks changed), long
  // ones are corrected every ~100 m (docs/path_search.md, "Long paths").
  // EvaluateWalk's J knows no anchors: SearchOutcome::cost is the rounds' own
  // when the walk was re-anchored.
  double anchor_drift_bl = 0.15;
};

struct SearchOutcome {
  Walk walk;               // from problem.start_node, placed by problem.start (world)
  int frames = 0;          // output frames F (<= the walk's total edge frames: the last edge may be cut)
  double cost = 0;         // J of the walk (docs/path_search.md), in the request frame
  bool covered = false;    // the walk's arc length reached the path's length (true without a path)
  bool capped = false;     // ended by max_frames
  SearchStats stats;       // effort, and whether the deadline or the budget cut a round
};

// Runs the search on `graph` with its tables (`tables`: ComputeSearchTables of
// this graph, e.g. ServingGraph::search_tables; the search reads them, never
// builds them). Errors: kInvalidArgument for a bad problem (start node out of
// range, neither a path nor end_frame) or tables of another graph (node count),
// kUnsatisfiable when the pose stages are infeasible from the start, kCancelled
// when *cancel becomes true.
Result<SearchOutcome> SearchWalk(const MotionGraph& graph, const SearchTables& tables, const SearchProblem& problem,
                                 const PathSearchOptions& options, const std::atomic<bool>* cancel = nullptr);

// The request frame -> world transform SearchWalk searches in: origin at the
// path's first point, +Z along its first segment; without a path, the start
// node's first floor sample (tables.node_sample) placed by problem.start
// (docs/path_search.md, "Frame invariance").
core::FloorTransform CanonicalFrame(const SearchTables& tables, const SearchProblem& problem);
// `problem` with its world positions and headings (start, path, locations)
// mapped by t and rounded to the grid (1e-9 bl positions, 1e-12 rad angles,
// angles wrapped to (-pi, pi]).
SearchProblem ToFrame(const SearchProblem& problem, const core::FloorTransform& t, double bl);

// J of a given walk (the definition above), and where it ends; evaluated in
// the request frame, as SearchWalk evaluates it. Edges past the
// walk's end are ignored; a walk that runs out of edges before its end is scored
// over the frames it has (ended = false).
struct WalkCost {
  double cost = 0;
  int frames = 0;
  bool ended = false;
  bool feasible = true;    // meets the pose stages (false also when it leaves a Feasible state)
};
WalkCost EvaluateWalk(const MotionGraph& graph, const SearchTables& tables, const SearchProblem& problem,
                      const PathSearchOptions& options, const Walk& walk);

}  // namespace mg::graph
