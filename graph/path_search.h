// Path search: finds a graph walk that follows a floor polyline (Kovar, Gleicher,
// Pighin 2002, section 5) and meets timed constraints, by branch-and-bound over
// walks with an optimisation horizon.
//
// ---- The objective (exact definition) ---------------------------------------
// A walk from the start state plays output frames f = 0, 1, ... (graph frames,
// the database's frame time). Frame f has a world floor position p_f and heading
// h_f: the edge's stored floor sample mapped by the floor transform W in force
// (WalkFloorSamples). Its arc length a_f is the walk's own travelled floor
// distance: a_0 = 0, a_{f+1} = a_f + |p_{f+1} - p_f| (across an edge boundary
// the step goes into the next edge's first frame; Edge::length sums these steps).
// P(s) is the polyline point at arc length s, L the polyline length. The
// distance still to go is
//   R_f = max(0, L - a_f, min(|p_f - P(L)| - end_tolerance, L + end_extra - a_f))
// (end_tolerance = end_tolerance_bl body lengths, end_extra = end_extra_bl):
// the length must be covered, and the character be near the path's end or have
// travelled end_extra beyond the length. R shrinks by at most the distance
// travelled.
//
// The walk ends at output frame F-1 (F output frames), the first frame that is
//  - end_frame - 1 when the problem fixes the length (duration constraint, or a
//    constraint-only walk: F = end_frame exactly; the last edge is cut), else
//  - a frame with R_f = 0 (the path is covered), f >= min_frames - 1, and every
//    pose constraint already met; else
//  - frame max_frames - 1 (a safety cap: the path was not covered).
// The cost of a walk is
//   J = sum_{f < F} ( |p_f - P(min(a_f, L))|^2 + lambda )          [path term, Kovar]
//     + lambda * R_{F-1} / v_ref                                    [distance not covered]
//     + sum_{transition edges starting before F} w_t * k * (cost * bl)^2
//     + sum_{locations} w_l * ( |p_i - x|^2 + (0.5 * bl * wrap(h_i - facing))^2 )
// with bl = Skeleton::CharacteristicLength() (file units), lambda =
// (time_weight * bl)^2 per frame (without a path: 0 and no path terms), k the
// window frames, cost the transition's unit-free cost, v_ref the graph's mean
// per-frame floor step on clip edges, i the location's frame. The first sum is
// Kovar's error; lambda makes lingering cost something (pure Kovar gives a
// standing character zero error: its arc length, hence its reference point,
// does not move). Pose constraints are hard: only walks that meet them are
// considered (constraint_search.h, StageOracle).
//
// ---- The search ---------------------------------------------------------------
// Rounds. From the current state (node, W, a, frame, pose stage), the search
// considers every walk extension over the next H = horizon_s frames and scores
// it by
//   score = (J's terms for the extension's frames inside the horizon) + Tail,
// Tail = an estimate of the cost after the horizon from the state at the last
// counted frame: lambda times the fewest frames in which the graph can travel
// the remaining distance from there (a per-node table of the longest distance
// any walk travels in m frames, m up to 8 s, computed once per graph and
// shared: search_tables.h), a deviation estimate, and the location terms still
// to come at the reference speed. An
// extension is complete when it reaches the horizon or the walk's end. The best
// extension's first commit_s worth of edges (at least one edge) is kept and the
// next round starts where they end; a best extension that ends the walk is kept
// whole.
// Each round is an A* (best-first branch and bound) over extension prefixes,
// ordered by g + Bound: g = the prefix's cost so far (a lower bound of every
// extension of it, all terms being >= 0), Bound = an admissible bound of the
// rest: lambda times the fewest frames the remaining distance needs from the
// prefix's node (same table), a deviation bound (after travelling s the
// character is within s of where it was while the reference point is at
// P(a + s), so d >= |P(a + s) - p| - s, at most the table's distance), and the
// location terms' bounds. The incumbent (best complete extension) is seeded by
// a greedy descent and by the previous round's best extension continued; a
// prefix whose g + Bound exceeds it is cut; the search stops when the smallest
// g + Bound left does, or is within tolerance_bl / relative_tolerance of it, so
// each round's result is optimal within that tolerance (tolerance 0 and no
// merging: exactly the minimum-score extension, as kExhaustive finds). State
// merging (merge_cell_bl, an approximation) keeps only the cheapest of prefixes
// that reach the same node at the same frame in the same floor cell. Ties are
// broken by the seeded child order (seed only matters for exact ties).
// Bounds: deadline_ms (wall clock) and max_expansions (node expansions of the
// best-first / exhaustive search, over all rounds: a hard bound, expanded <=
// max_expansions) are shared out over the rounds still to come; a round stopped
// by them keeps its best extension so far, rounds after the budget is spent are
// greedy, and SearchStats says so. The greedy descents (each round's incumbent,
// and the rounds after the budget) are counted apart, in greedy_steps: they
// take one step per edge of the walk, at most two descents per round. Deterministic for a graph, problem and seed unless
// the deadline stops a round.
//
// Frame invariance: SearchWalk runs the search in the request's own frame
// (CanonicalFrame: the path's first point at the origin, its first segment
// along +Z; without a path the start node's first frame as W0 places it), with
// the problem's positions and angles there rounded to a grid (1e-9 body lengths,
// 1e-12 rad, ToFrame) so that the same request moved by any rigid floor transform
// gives bit-identical search inputs (barring a value within rounding error of a
// grid line) and therefore the same walk, its start moved by that transform.
// Every choice inside (heading sectors, merge cells, float accumulation, ties)
// then sees the same numbers. A round stopped by the deadline breaks this, as it
// breaks determinism.
//
// Threading: the graph is only read (its search tables, search_tables.h, are
// computed once on first use, thread-safe); all scratch lives in the call.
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
  int start_node = 0;
  core::FloorTransform start;          // W0: the start node's clip coordinates -> world
  Polyline path;                       // !valid(): no path terms
  std::vector<LocationTarget> locations;
  const StageOracle* stages = nullptr; // null: no pose constraints
  int end_frame = -1;                  // > 0: exactly this many output frames
  int min_frames = 1;                  // path: do not end before this many frames
  int max_frames = 1 << 20;            // safety cap on output frames
};

enum class SearchMode {
  kBranchAndBound,  // the search described above (best-first branch and bound per round)
  kExhaustive,      // the same rounds, every extension enumerated depth first (reference for tests; exponential)
  kGreedy,          // baseline: each step takes the edge with the best immediate score estimate
};

// horizon_s, commit_s, deadline_ms, max_expansions and seed: SearchControls.
struct PathSearchOptions : SearchControls {
  SearchMode mode = SearchMode::kBranchAndBound;
  double time_weight = 0.05;            // lambda = (time_weight * bl)^2 per frame, with a path
  double transition_weight = 1.0;       // w_t
  double location_weight = 100.0;       // w_l
  // The walk's end (see the objective): within end_tolerance_bl body lengths of
  // the path's last point, or end_extra_bl beyond the path's length.
  double end_tolerance_bl = 0.1;
  double end_extra_bl = 1.0;
  // Pruning slack: a prefix is cut when its bound exceeds the best score minus
  // H * (tolerance_bl * bl)^2, so each round's score is within that of the
  // round's optimum (0 = exact: the same walk as kExhaustive).
  double tolerance_bl = 0.01;
  // Relative pruning slack: also cut when the bound exceeds (1 - relative_tolerance)
  // times the best score (each round within that fraction of its optimum). 0.1 by
  // default since 2026-12-17: on the cmu/ suite the same deviations (mean / p90 /
  // max 0.015 / 0.025 / 0.049 bl against 0.016 / 0.026 / 0.057 with 0), 17 % fewer
  // expansions and the slowest path 1.7x faster (docs/quality.md, "Search speed").
  double relative_tolerance = 0.1;
  // State merging (kBranchAndBound only): two walk prefixes that reach the same
  // node at the same frame (same pose stage) with their next frame's floor
  // position, heading and arc length in the same cell (merge_cell_bl body
  // lengths, merge_angle_rad) continue alike; only the cheaper is searched on.
  // An approximation; 0 turns it off (then the search is exact up to tolerance_bl).
  double merge_cell_bl = 0.02;
  double merge_angle_rad = 0.035;
  // Beam (kBranchAndBound only): at most beam_width prefixes are expanded per
  // output frame of a round - the best-bounded ones, since the search pops in
  // bound order. A child whose frame (or frame and heading sector, below) has
  // had all its expansions already is not even played. Caps a round at
  // beam_width * H expansions on dense graphs (nodes on nearly every frame),
  // where the near-optimal band is too wide to prove; an approximation, 0 = off
  // (exact within the tolerances).
  int beam_width = 64;
  // Beam diversity: the frame's beam is shared over beam_heading_sectors equal
  // sectors of heading (of the prefix's next frame, in the request frame: sector
  // 0 starts at the path's start direction): at most half of
  // beam_width (rounded up) of a frame's expansions go to prefixes heading into
  // one sector. At a sharp corner the best-bounded prefixes are near-identical
  // walks still going straight (their bound has not yet seen the turn); the
  // rule keeps the ones that turn early in the beam. <= 1: off (the plain beam).
  int beam_heading_sectors = 8;
  // Stall recovery (kBranchAndBound path following without pose or duration
  // constraints): when the walk moved less than a quarter of the reference speed
  // over the last 2 H frames while the path is not covered, the search goes back
  // H frames before that stretch and searches it again with a 2 H horizon
  // (capped at the 8 s reach table) committing 2 C frames per round (the same
  // share of the horizon as a plain round) and with half the beam on the frames
  // past H, at most 4 times per walk. When the walk
  // stalls again in the same stretch (detected within 2 H frames of the last
  // stall), the k-th recovery in a row also weighs time more: time_weight x
  // (1 + stall_time_weight_step (k - 1)), lambda x its square. A walk that
  // creeps along the path (in-place clips edging sideways: little deviation,
  // since its reference point creeps too) then becomes dearer than the detour
  // out of that corner of the graph, at the price of some deviation there.
  // SearchOutcome::cost is J with the plain lambda all the same.
  bool stall_recovery = true;
  double stall_time_weight_step = 0.5;
};

struct SearchOutcome {
  Walk walk;
  int frames = 0;          // output frames F (<= the walk's total edge frames: the last edge may be cut)
  double cost = 0;         // J of the walk
  bool covered = false;    // the path's length was reached (true without a path)
  bool capped = false;     // stopped by max_frames
  SearchStats stats;
};

// Runs the search. Errors: kInvalidArgument for a bad problem (start node out of
// range, neither a path nor end_frame), kUnsatisfiable when the pose stages are
// infeasible from the start, kCancelled when *cancel becomes true.
Result<SearchOutcome> SearchWalk(const MotionGraph& graph, const SearchProblem& problem,
                                 const PathSearchOptions& options, const std::atomic<bool>* cancel = nullptr);

// The request frame -> world transform SearchWalk searches in (see "Frame
// invariance"): origin at the path's first point, +Z along its first segment;
// without a path, the start node's first floor sample placed by problem.start.
core::FloorTransform CanonicalFrame(const MotionGraph& graph, const SearchProblem& problem);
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
WalkCost EvaluateWalk(const MotionGraph& graph, const SearchProblem& problem, const PathSearchOptions& options,
                      const Walk& walk);

}  // namespace mg::graph
