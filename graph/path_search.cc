#include "graph/path_search.h"

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <deque>
#include <limits>
#include <string>

#include "core/rotation.h"
#include "graph/search_tables.h"

namespace mg::graph {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
using Clock = std::chrono::steady_clock;

uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// The objective's per-request constants (docs/path_search.md), from the graph, the
// problem and the options. Never changed: a stall-recovery round's raised
// lambda is the Searcher's (Round::lambda), passed to PlayEdge.
struct Context {
  const MotionGraph& graph;
  const SearchProblem& problem;
  const PathSearchOptions& options;
  bool has_path = false;                        // problem.path.valid(): the path terms count
  double path_length = 0;                       // L, file units (0 without a path)
  double bl = 1;                                // body length, Skeleton::CharacteristicLength() (file units)
  double lambda = 0;                            // time cost per output frame: (time_weight bl)^2 with a path, else 0
  double step_max = 1, v_ref = 1;               // per-frame floor steps, file units (search_tables.h)
  double w_transition = 0;                      // w_t * k * bl^2
  double w_location = 0, w_facing = 0;          // w_l; w_l (bl / 2)^2 per squared radian
  int num_stages = 0;                           // K: pose stages (0 without pose constraints)
  Eigen::Vector2d end_point{0, 0};              // P(L), the path's last point
  double end_tolerance = 0, end_extra = 0;      // file units
  const SearchTables& tables;                   // the graph's (SearchWalk's `tables`)
  const std::vector<float>& sample_arc;         // tables.sample_arc
  const std::vector<FloorSample>& node_sample;  // tables.node_sample
  std::vector<LocationTarget> locations;        // problem.locations sorted by frame

  Context(const MotionGraph& graph, const SearchTables& tables, const SearchProblem& problem,
          const PathSearchOptions& options)
      : graph(graph), problem(problem), options(options), tables(tables),
        sample_arc(tables.sample_arc), node_sample(tables.node_sample) {
    has_path = problem.path.valid();
    path_length = has_path ? problem.path.length() : 0;
    const auto& db = graph.database();
    bl = db.skeleton ? db.skeleton->CharacteristicLength() : 1.0;
    lambda = has_path ? (options.time_weight * bl) * (options.time_weight * bl) : 0.0;
    w_transition = options.transition_weight * graph.window_frames() * bl * bl;
    w_location = options.location_weight;
    w_facing = options.location_weight * 0.25 * bl * bl;
    num_stages = problem.stages ? problem.stages->num_stages() : 0;
    if (has_path) end_point = problem.path.points().back();
    end_tolerance = options.end_tolerance_bl * bl;
    end_extra = options.end_extra_bl * bl;
    locations = problem.locations;
    std::stable_sort(locations.begin(), locations.end(),
                     [](const LocationTarget& a, const LocationTarget& b) { return a.frame < b.frame; });
    step_max = tables.step_max;
    v_ref = tables.v_ref;
  }
};

// The distance still to travel before the walk may end, R = max(0, L - a,
// min(|p - P(L)| - end_tolerance, L + end_extra - a)): the walk ends when R = 0,
// i.e. once it has covered the path's length and is near the path's end (or has
// travelled end_extra beyond the length). R shrinks by at most the distance
// travelled, which keeps the bounds admissible.
double Remaining(const Context& cx, double a, const Eigen::Vector2d& p) {
  const double r = std::max(cx.path_length - a, std::min((p - cx.end_point).norm() - cx.end_tolerance, cx.path_length + cx.end_extra - a));
  return std::max(0.0, r);
}

struct State {
  int node = 0;                 // the node the walk is at (its next edge leaves it)
  core::FloorTransform W;       // the node's clip coordinates -> request frame
  double cos_theta = 1, sin_theta = 0;  // cos, sin of W.theta
  double arc = 0;               // the walk's arc length at the next frame to play, file units
  int frame = 0;                // next output frame
  int path_cursor = 0;          // polyline segment cursor (Polyline::At)
  int stage = 0;                // pose constraints met
  int next_location = 0;        // index of the next location target (Context::locations)
  // The last counted frame:
  int last_frame = -1;          // its output frame (-1: none yet)
  double last_arc = 0;          // its arc length
  Eigen::Vector2d last_position{0, 0};  // its floor position, request frame
  int last_edge = -1, last_offset = 0;  // its edge and offset in that edge (-1: before the walk)
  bool ended = false;           // the walk's end was reached (at frame last_frame)
  bool capped = false;          // ended by max_frames
};

enum class Play { kOk, kPruned, kInfeasible };

// Plays edge e from `in`, adding the costs of its frames up to `round_end` (the
// last output frame this round counts) to *g, with `lambda` the per-frame time
// cost in force (cx.lambda, or a stall-recovery round's). Stops when *g exceeds `bound`.
// `out` is the state after the edge (node-level fields) and at the last counted
// frame (last_frame, last_arc, last_position).
Play PlayEdge(const Context& cx, double lambda, const State& in, int e, int round_end, double bound, State* out,
              double* g) {
  const Edge& ed = cx.graph.edge(e);
  const FloorSample* smp = cx.graph.samples(ed).data();
  const float* edge_arc = cx.sample_arc.data() + ed.samples_offset;
  StageOracle::Advance adv{in.stage, -1};
  if (cx.problem.stages) adv = cx.problem.stages->Play(in.stage, e, in.frame);
  *out = in;
  double cost = *g;
  if (ed.kind == EdgeKind::kTransition && in.frame <= round_end) cost += cx.w_transition * double(ed.cost) * double(ed.cost);
  const int n = ed.num_frames;
  const int end_frame = cx.problem.end_frame;
  const int last = std::min(n - 1, round_end - in.frame);
  const double cos_theta = in.cos_theta, sin_theta = in.sin_theta, tx = in.W.tx, tz = in.W.tz;
  // The per-frame state lives in locals (out may alias nothing the loop reads, but the
  // compiler cannot know): written to *out once, at whichever frame the edge stops.
  int cursor = in.path_cursor, next_location = in.next_location;
  const int num_locations = static_cast<int>(cx.locations.size());
  const auto stop_at = [&](int q, double a, const Eigen::Vector2d& p) {
    out->path_cursor = cursor;
    out->next_location = next_location;
    out->last_frame = in.frame + q;
    out->last_arc = a;
    out->last_position = p;
    out->last_edge = e;
    out->last_offset = q;
  };
  for (int q = 0; q <= last; ++q) {
    const int f = in.frame + q;
    const double x = smp[q].position.x(), z = smp[q].position.y();
    const Eigen::Vector2d p(cos_theta * x + sin_theta * z + tx, -sin_theta * x + cos_theta * z + tz);
    const double a = in.arc + edge_arc[q];
    double fc = lambda;
    if (cx.has_path) {
      const Eigen::Vector2d ref = cx.problem.path.AtOnward(std::min(a, cx.path_length), &cursor);
      const double d2 = (p - ref).squaredNorm();
      fc += d2;
    }
    while (next_location < num_locations && cx.locations[next_location].frame <= f) {
      const LocationTarget& t = cx.locations[next_location];
      if (t.frame == f) {
        fc += cx.w_location * (p - t.position).squaredNorm();
        if (t.facing) {
          const double dh = core::WrapAngle(smp[q].heading + in.W.theta - *t.facing);
          fc += cx.w_facing * dh * dh;
        }
      }
      ++next_location;
    }
    cost += fc;
    bool ended = false;
    if (end_frame > 0) {
      if (f == end_frame - 1) {
        if (adv.stage < cx.num_stages || adv.last_event > f) {
          stop_at(q, a, p);
          return Play::kInfeasible;
        }
        ended = true;
      }
    } else if (cx.has_path && a >= cx.path_length && f >= cx.problem.min_frames - 1 && adv.stage >= cx.num_stages && adv.last_event <= f &&
               Remaining(cx, a, p) <= 0) {
      ended = true;
    }
    if (!ended && f >= cx.problem.max_frames - 1) ended = out->capped = true;
    if (ended) {
      if (cx.has_path) cost += lambda * Remaining(cx, a, p) / cx.v_ref;
      stop_at(q, a, p);
      out->ended = true;
      *g = cost;
      return Play::kOk;
    }
    if (cost > bound || q == last) {
      stop_at(q, a, p);
      if (cost > bound) return Play::kPruned;
    }
  }
  *g = cost;
  out->node = ed.target;
  out->arc = in.arc + ed.length;
  out->frame = in.frame + n;
  out->stage = adv.stage;
  if (ed.kind == EdgeKind::kTransition) {
    out->W = core::ComposeWith(in.W, in.cos_theta, in.sin_theta, ed.frame_change);
    out->cos_theta = std::cos(out->W.theta);
    out->sin_theta = std::sin(out->W.theta);
  }
  if (cx.problem.stages && !cx.problem.stages->Feasible(out->stage, out->frame, out->node)) return Play::kInfeasible;
  return Play::kOk;
}

// J of `walk` under cx (EvaluateWalk's definition).
WalkCost Replay(const Context& cx, const Walk& walk) {
  WalkCost wc;
  State cur;
  cur.node = walk.start_node;
  cur.W = walk.start;
  cur.cos_theta = std::cos(walk.start.theta);
  cur.sin_theta = std::sin(walk.start.theta);
  if (cx.problem.stages && !cx.problem.stages->Feasible(0, 0, cur.node)) wc.feasible = false;
  double g = 0;
  for (int e : walk.edges) {
    if (e < 0 || e >= cx.graph.num_edges() || cx.graph.edge(e).source != cur.node) {
      wc.feasible = false;
      break;
    }
    State next;
    if (PlayEdge(cx, cx.lambda, cur, e, INT_MAX, kInf, &next, &g) != Play::kOk) {
      wc.feasible = false;
      break;
    }
    cur = next;
    if (cur.ended) break;
  }
  wc.cost = g;
  wc.frames = cur.last_frame + 1;
  wc.ended = cur.ended;
  return wc;
}

// What Searcher::Bound's tighter bound adds for a child that cannot finish
// inside the round: the frames left at the round's cut at the sustained rate,
// then Tail's deviation there (TailDeviationBound).
struct Beyond {
  double time = 0;   // lambda times the frames over Bound's own count, >= 0
  double reach = 0;  // the most the walk travels from the child's last counted frame to the cut, file units
  double left = 0;   // a lower bound of Tail's frames left at the cut
  int k = 0;         // frames from the child's next frame to the cut
  bool deviation = false;  // Tail's deviation at the cut is to be bounded (the walk is not capped there)
};

struct Child {
  int edge = 0;
  State st;
  double g = 0, key = 0, bound = 0;
  double prune = 0;  // the bound that prunes (>= bound): bound plus Beyond::time
  Beyond beyond;     // Bound's, for the deviation part (added when popped)
  uint64_t tie = 0;
  uint64_t merge_key = 0;  // MergeKey(st), for an incomplete child of the merging best-first search
  bool complete = false;
};

// Best cost so far per merged search state, for one round: open addressing on
// the state's 64-bit key hash (a full-hash collision merges two unrelated
// states; at 2^-64 per pair it is ignored).
class StateTable {
 public:
  void Clear() {
    if (slots_.empty()) slots_.assign(size_t(1) << 12, Slot{});
    ++stamp_;
    used_ = 0;
  }
  // The recorded cost of `key` (infinity when absent).
  double Get(uint64_t key) const {
    const size_t mask = slots_.size() - 1;
    for (size_t i = key & mask;; i = (i + 1) & mask) {
      const Slot& s = slots_[i];
      if (s.stamp != stamp_) return std::numeric_limits<double>::infinity();
      if (s.key == key) return s.g;
    }
  }
  // Brings the first slot `key` probes into the cache (a hint: no effect on results).
  void Prefetch(uint64_t key) const {
    if (!slots_.empty()) __builtin_prefetch(&slots_[key & (slots_.size() - 1)]);
  }
  // True when `key` was recorded with a cost <= g (the new visit is dominated);
  // otherwise records g for the visit `id`, and *superseded is the id of the
  // visit recorded before it (-1: none).
  bool Dominated(uint64_t key, double g, int id, int* superseded) {
    if (2 * (used_ + 1) > slots_.size()) Grow();
    const size_t mask = slots_.size() - 1;
    *superseded = -1;
    for (size_t i = key & mask;; i = (i + 1) & mask) {
      Slot& s = slots_[i];
      if (s.stamp != stamp_) {
        s = {key, g, stamp_, id};
        ++used_;
        return false;
      }
      if (s.key == key) {
        if (s.g <= g) return true;
        s.g = g;
        *superseded = s.id;
        s.id = id;
        return false;
      }
    }
  }

 private:
  struct Slot {
    uint64_t key = 0;
    double g = 0;
    uint32_t stamp = 0;
    int id = -1;  // the visit that recorded g
  };
  void Grow() {
    std::vector<Slot> old = std::move(slots_);
    slots_.assign(old.size() * 2, Slot{});
    const size_t mask = slots_.size() - 1;
    for (const Slot& s : old) {
      if (s.stamp != stamp_) continue;
      size_t i = s.key & mask;
      while (slots_[i].stamp == stamp_) i = (i + 1) & mask;
      slots_[i] = s;
    }
  }
  std::vector<Slot> slots_;
  uint32_t stamp_ = 0;
  size_t used_ = 0;
};

// The point of `path` nearest p among the arc lengths in [lo, hi] (within
// [0, L]): its arc length (the first such on ties) and its squared distance
// to p, file units. A local projection of p onto the path.
struct NearestPoint {
  double arc = 0;
  double d2 = 0;
};
NearestPoint NearestArc(const Polyline& path, const Eigen::Vector2d& p, double lo, double hi) {
  const auto& cum = path.arc_lengths();
  const auto& pts = path.points();
  lo = std::clamp(lo, 0.0, path.length());
  hi = std::clamp(hi, lo, path.length());
  int i = 0;
  path.At(lo, &i);
  NearestPoint best{lo, kInf};
  for (const int n = static_cast<int>(cum.size()) - 1; i < n && cum[i] <= hi; ++i) {
    const double a = std::max(lo, cum[i]), b = std::min(hi, cum[i + 1]);
    const double t = std::clamp(cum[i] + (p - pts[i]).dot(path.Direction(i)), a, b);
    const double d = (pts[i] + (t - cum[i]) * path.Direction(i) - p).squaredNorm();
    if (d < best.d2) best = {t, d};
  }
  return best;
}

// Constants of one search, derived from the options and the graph's search
// tables before its first round (the objective's constants are in Context).
// Never changed while the search runs.
struct SearchSettings {
  Clock::time_point start;           // when the search began; the deadline counts from here
  bool timed = false;                // deadline_ms > 0
  Clock::time_point deadline;        // start + deadline_ms (when timed)
  long long budget = LLONG_MAX;      // node expansions over all rounds (max_expansions; none: LLONG_MAX)
  int horizon = 1;                   // H: output frames a plain round looks ahead (horizon_s)
  int commit = 1;                    // C: output frames a plain round commits (commit_s), 1..H
  double tolerance = 0;              // absolute pruning slack of a round's score: H (tolerance_bl bl)^2
  double relative_tolerance = 0;     // relative pruning slack, clamped to 0..0.5
  int beam = 0;                      // expansions per output frame of a round; 0: no beam
  int sectors = 1;                   // heading sectors sharing a frame's beam, 1..360 (1: off)
  bool merge = false;                // state merging (kBranchAndBound with both cells > 0)
  double cell = 1, angle_cell = 1;   // merge cells: file units (floor position, arc), radians
  // The reach table (Searcher::FramesToTravel): the graph's shared one when the horizon
  // fits in it, else own_reach computed for this search.
  int reach_frames = 0;              // M >= H: frames per node row, minus one
  const float* reach = nullptr;      // (M + 1) per node
  std::vector<float> own_reach;
  double v_sustained = 1;            // Tail's extrapolation speed, file units per frame
  double sustained_slack = 0;        // SustainedSlack of the reach table at v_sustained, frames
  // Stall recovery (PathSearchOptions::stall_recovery).
  bool recover = false;              // on for this problem
  bool replan = false;               // stall_replan: idle plans caught before they are committed
  bool early_backtrack = false;      // stall_early_backtrack: a replan standing still over two commits goes back
  int long_horizon = 1;              // a recovery round's horizon: min(M, 2 H)
  int stall_window = 2;              // S = 2 H frames: a stall is less than v_ref / 4 of travel over them
  double time_weight_step = 0;       // stall_time_weight_step, >= 0
  double anchor_drift = 0;           // re-anchoring (Searcher::Reanchor): file units; 0: off

  SearchSettings() = default;
  SearchSettings(SearchSettings&&) = default;  // keeps `reach` valid (own_reach's buffer moves)
  SearchSettings(const SearchSettings&) = delete;
};

// reach[n * (M + 1) + m]: the longest floor distance any walk from node n
// travels from its first frame to its m-th frame (m = 0..M, M >= H): the
// per-node best-case progress (search_tables.h).
SearchSettings MakeSettings(const Context& cx) {
  const PathSearchOptions& options = cx.options;
  SearchSettings s;
  s.start = Clock::now();
  s.timed = options.deadline_ms > 0;
  s.deadline = s.start + std::chrono::milliseconds(s.timed ? options.deadline_ms : 0);
  s.budget = options.max_expansions > 0 ? options.max_expansions : LLONG_MAX;
  const double ft = cx.graph.database().frame_time;
  const int H = std::max(1, static_cast<int>(std::lround(options.horizon_s / ft)));
  s.horizon = H;
  s.commit = std::clamp(static_cast<int>(std::lround(options.commit_s / ft)), 1, H);
  const SearchTables& t = cx.tables;
  s.reach_frames = std::max(H, t.reach_frames);
  if (s.reach_frames == t.reach_frames) {
    s.reach = t.reach.data();  // the graph's shared table
    s.v_sustained = t.sustained_rate;
    s.sustained_slack = t.sustained_slack;
  } else {
    const double sus = ComputeReach(cx.graph, cx.sample_arc, s.reach_frames, &s.own_reach);  // a horizon beyond 8 s
    s.reach = s.own_reach.data();
    s.v_sustained = std::clamp(sus, cx.v_ref, cx.step_max);
    s.sustained_slack = SustainedSlack(cx.graph, cx.sample_arc, s.own_reach, s.reach_frames, s.v_sustained);
  }
  s.tolerance = H * (options.tolerance_bl * cx.bl) * (options.tolerance_bl * cx.bl);
  s.relative_tolerance = std::clamp(options.relative_tolerance, 0.0, 0.5);
  s.beam = options.mode == SearchMode::kBranchAndBound ? std::max(0, options.beam_width) : 0;
  s.sectors = std::clamp(options.beam_heading_sectors, 1, 360);
  s.merge = options.merge_cell_bl > 0 && options.merge_angle_rad > 0 && options.mode == SearchMode::kBranchAndBound;
  s.cell = std::max(options.merge_cell_bl, 1e-9) * cx.bl;
  s.angle_cell = std::max(options.merge_angle_rad, 1e-9);
  s.recover = options.stall_recovery && cx.has_path && cx.problem.end_frame <= 0 && !cx.problem.stages &&
              options.mode == SearchMode::kBranchAndBound;
  s.replan = s.recover && options.stall_replan;
  s.early_backtrack = s.replan && options.stall_early_backtrack;
  s.long_horizon = std::min(s.reach_frames, 2 * H);
  s.stall_window = 2 * H;
  s.time_weight_step = std::max(0.0, options.stall_time_weight_step);
  s.anchor_drift = cx.has_path ? std::max(0.0, options.anchor_drift_bl) * cx.bl : 0;
  return s;
}

// The parameters of the round being searched (Searcher::BeginRound, ShareLimits).
struct Round {
  int start = 0;                     // its first output frame: the committed walk's next frame
  int end = 0;                       // the last output frame it counts: start + horizon - 1
  int horizon = 1;                   // H, or the long horizon in a stall-recovery round
  int commit = 1;                    // frames it commits: C, or 2 C (at most its horizon) in recovery
  double lambda = 0;                 // the per-frame time cost in force (cx.lambda, raised in recovery)
  long long budget_end = LLONG_MAX;  // stop when the expansions reach it
  int beam = 0;                      // expansions per output frame: settings' beam, or narrower (NarrowRound)
  double rounds_expected = 1;        // rounds still to come, at the pace walked (ShareLimits)
  bool has_deadline = false;
  Clock::time_point deadline;        // stop when the clock passes it (when has_deadline)
};

// The walk committed so far, as the rounds extend it.
struct Committed {
  State cur;                // the state after its last edge
  double cost = 0;          // its cost, each round's edges at that round's lambda
  std::vector<int> edges;
  std::vector<int> warm;    // the last round's best extension past the committed edges
};

// Stall recovery (PathSearchOptions::stall_recovery): the state at the start
// of every round, to go back to when the walk stops making headway.
class StallRecovery {
 public:
  static constexpr int kMaxBacktracks = 4;
  // A round starting at `frame` is a recovery round (long horizon).
  bool Recovering(int frame) const { return frame < long_until_; }
  // The time weight's scale of a recovery round: the k-th recovery in a row
  // (k = streak) weighs time 1 + step (k - 1) times more.
  double TimeScale(double step) const { return 1 + step * std::max(0, streak_ - 1); }
  int backtracks() const { return backtracks_; }
  // Records the committed walk at the start of a round.
  void Record(const Committed& w) { marks_.push_back({w.cur, w.cost, w.edges.size()}); }
  // Stalled: over the last S frames the character moved less than a quarter
  // of the reference speed would take it, with the path not yet covered (a
  // walk caught in a slow corner of the graph - in-place motion with no way
  // out within the horizon - pays deviation every frame but each round's
  // horizon sees nothing better). Goes back one horizon before the stall began
  // (rewinding *w) so that the rounds search that stretch again with twice the
  // horizon, up to one horizon past the stall. True when it rewound.
  // The stall measure: a floor displacement from `from` to `to` under a quarter
  // of what the reference speed covers in `frames`.
  static bool StandsStill(const Context& cx, const Eigen::Vector2d& from, const Eigen::Vector2d& to, int frames) {
    return (to - from).norm() < 0.25 * cx.v_ref * frames;
  }
  bool Check(const Context& cx, const SearchSettings& s, Committed* w) {
    const State& cur = w->cur;
    if (cur.ended || !(cur.last_arc < cx.path_length) || backtracks_ >= kMaxBacktracks) return false;
    const int H = s.horizon, S = s.stall_window;
    int j = static_cast<int>(marks_.size()) - 1;
    while (j >= 0 && marks_[j].st.last_frame > cur.last_frame - S) --j;
    if (j < 0 || !StandsStill(cx, marks_[j].st.last_position, cur.last_position, cur.last_frame - marks_[j].st.last_frame))
      return false;
    streak_ = cur.frame < last_stall_ + S ? streak_ + 1 : 1;
    last_stall_ = cur.frame;
    RewindTo(marks_[j].st.frame - H, cur.frame + H, w);
    return true;
  }
  // A plain round at `frame` whose plan stands still (Searcher::IdlesInCommit,
  // stall_replan): it and the rounds starting before frame + H search long,
  // without going back.
  void Lengthen(int frame, int H) { long_until_ = std::max(long_until_, frame + H); }
  // A recovery round at frame f whose plan stands still too: a stall, found
  // before it is walked. Goes back 2 H frames before f, with the time weight of
  // the next stall in a row; true when it rewound (false: the backtracks are
  // spent).
  bool StallAhead(const SearchSettings& s, int f, Committed* w) {
    if (backtracks_ >= kMaxBacktracks) return false;
    streak_ = std::max(streak_, 1) + 1;
    last_stall_ = f;
    RewindTo(f - 2 * s.horizon, f + s.horizon, w);
    return true;
  }

 private:
  // Goes back to the last mark at or before frame `from` (the first mark when
  // none is); rounds starting before `long_until` search long.
  void RewindTo(int from, int long_until, Committed* w) {
    int k = static_cast<int>(marks_.size()) - 1;
    while (k > 0 && marks_[k].st.frame > from) --k;
    long_until_ = long_until;
    w->cur = marks_[k].st;
    w->cost = marks_[k].cost;
    w->edges.resize(marks_[k].walk_size);
    marks_.resize(k);
    w->warm.clear();
    ++backtracks_;
  }

  struct Mark {
    State st;
    double cost;
    size_t walk_size;
  };
  std::vector<Mark> marks_;
  int long_until_ = -1;           // rounds starting before this frame look long_horizon deep
  int backtracks_ = 0;
  int streak_ = 0;                // stalls in a row at one stretch (each within S frames of the last)
  int last_stall_ = INT_MIN / 2;  // frame at which the last stall was detected
};

// One search: the rounds of path_search.h over a const Context. Its state is
// the current round (round_), the expansion counters and stop flags, the
// round's best extension, and scratch buffers reused from round to round.
class Searcher {
 public:
  Searcher(const Context& cx, const std::atomic<bool>* cancel) : cx_(cx), cancel_(cancel), settings_(MakeSettings(cx)) {}

  Result<SearchOutcome> Run() {
    const SearchProblem& problem = cx_.problem;
    Committed w;
    w.cur.node = problem.start_node;
    w.cur.W = problem.start;
    w.cur.cos_theta = std::cos(problem.start.theta);
    w.cur.sin_theta = std::sin(problem.start.theta);
    if (problem.stages && !problem.stages->Feasible(0, 0, w.cur.node))
      return MakeError(ErrorCode::kUnsatisfiable, "search: the pose constraints cannot be met from the start");
    SearchStats stats;
    StallRecovery stall;
    while (!w.cur.ended) {
      if (Cancelled()) return MakeError(ErrorCode::kCancelled, "search: cancelled");
      if (settings_.anchor_drift > 0) Reanchor(&w.cur);
      if (settings_.recover) stall.Record(w);
      if (!StartRound(w, stall, &stats))
        return MakeError(ErrorCode::kInternal, "search: no edge leaves node " + std::to_string(w.cur.node));
      if (settings_.replan && IdlesInCommit(w.cur)) {
        if (stall.Recovering(w.cur.frame)) {
          if (stall.StallAhead(settings_, w.cur.frame, &w)) continue;
        } else {
          // Searched again as a recovery round before anything is committed.
          stall.Lengthen(w.cur.frame, settings_.horizon);
          ++stats.replans;
          if (!StartRound(w, stall, &stats))
            return MakeError(ErrorCode::kInternal, "search: no edge leaves node " + std::to_string(w.cur.node));
          // A replan whose plan stands still over two of its commits: the next
          // recovery round would start standing and, as a rule, stall ahead
          // (stall_early_backtrack). Go back now, to where that stall would take
          // the walk.
          if (settings_.early_backtrack)
            if (const int next = IdlesOverTwoCommits(w.cur); next >= 0 && stall.StallAhead(settings_, next, &w)) continue;
        }
      }
      if (cancelled_) return MakeError(ErrorCode::kCancelled, "search: cancelled");
      if (!Commit(&w)) return MakeError(ErrorCode::kInternal, "search: committed edge became infeasible");
      if (settings_.recover) stall.Check(cx_, settings_, &w);
    }
    stats.backtracks = stall.backtracks();
    return Finish(std::move(w), stats);
  }

 private:
  // Re-anchoring of the arc-length reference (PathSearchOptions::anchor_drift_bl):
  // when the character's last counted position projects onto the path more than
  // anchor_drift behind its arc a (the projection searched within 4 drifts
  // behind a) and lies within anchor_drift of the path there, a is set back to
  // the projection (at most kMaxAnchoredShare of the arc in all). Done at a
  // round's start: the round's bounds are all relative to its root's arc, so
  // they hold as before.
  void Reanchor(State* cur) {
    if (cur->last_frame < 0 || cur->ended) return;
    const double lo = cur->last_arc - 4 * settings_.anchor_drift;
    const NearestPoint near = NearestArc(cx_.problem.path, cur->last_position, lo, cur->last_arc);
    const double drift = cur->last_arc - near.arc;
    if (!(drift > settings_.anchor_drift)) return;
    if (near.d2 > settings_.anchor_drift * settings_.anchor_drift) return;  // off the path
    if (anchored_ + drift > kMaxAnchoredShare * cur->last_arc) return;
    anchored_ += drift;
    ++anchors_;
    cur->arc -= drift;
    cur->last_arc -= drift;
    cx_.problem.path.At(cur->last_arc, &cur->path_cursor);
  }

  // A round from w.cur: its parameters, incumbents and search (counted in
  // stats->rounds). False when no edge leaves w.cur.
  bool StartRound(const Committed& w, const StallRecovery& stall, SearchStats* stats) {
    ++stats->rounds;
    const Clock::time_point began = Clock::now();  // the round's cost counts from here, its incumbents included
    BeginRound(w.cur, stall);
    const bool search = PlanSearch(w.cur, stats);
    if (!SeedIncumbents(w.cur, w.warm)) return false;
    if (search) SearchRound(w.cur, began, stats);
    return true;
  }

  // Sets round_ for a round starting at cur: its frames, horizon, commit and
  // time weight (raised in a stall-recovery round).
  void BeginRound(const State& cur, const StallRecovery& stall) {
    const bool recovering = stall.Recovering(cur.frame);
    round_.horizon = recovering ? settings_.long_horizon : settings_.horizon;
    // Frames committed per round: C, and in a recovery round (twice the
    // horizon) twice that, the same share of its horizon.
    round_.commit = recovering ? std::min(2 * settings_.commit, round_.horizon) : settings_.commit;
    const double scale = recovering ? stall.TimeScale(settings_.time_weight_step) : 1.0;
    round_.lambda = cx_.lambda * scale * scale;
    round_.end = cur.frame + round_.horizon - 1;
    round_.start = cur.frame;
  }

  // The round's incumbents (best_, best_edges_): a greedy descent, and the
  // previous round's best extension continued. False when no edge leaves cur.
  bool SeedIncumbents(const State& cur, const std::vector<int>& warm) {
    best_ = kInf;
    best_edges_.clear();
    Greedy(cur, 0, {}, &best_, &best_edges_);
    if (!warm.empty()) {
      double s = kInf;
      std::vector<int> edges;
      Greedy(cur, 0, warm, &s, &edges);
      if (s < best_) {
        best_ = s;
        best_edges_ = edges;
      }
    }
    return !best_edges_.empty();
  }

  // Whether the round from cur searches (false: greedy mode, or a limit already
  // spent, recorded in *stats: the round keeps its incumbent), and then its share
  // of the limits and its beam (ShareLimits, NarrowRound; a narrowed round is
  // recorded in *stats too).
  bool PlanSearch(const State& cur, SearchStats* stats) {
    const bool spent = expanded_ >= settings_.budget || (settings_.timed && Clock::now() >= settings_.deadline);
    if (cx_.options.mode == SearchMode::kGreedy) return false;
    if (spent) {
      if (expanded_ >= settings_.budget) stats->budget_hit = true;
      else stats->deadline_hit = true;
      return false;
    }
    ShareLimits(cur);
    bool by_time = false;
    // A narrowed round is one the limits cut too: the report says which.
    if (NarrowRound(stats->rounds, &by_time)) {
      (by_time ? stats->deadline_hit : stats->budget_hit) = true;
      ++stats->narrowed_rounds;
    }
    last_beam_ = round_.beam;
    return true;
  }
  // The round's best-first (or exhaustive) search from cur, within what PlanSearch
  // gave it; improves best_ / best_edges_. Records in *stats when a limit stopped it.
  // began: when the round started (its cost, ShareLimits, counts its incumbents too).
  void SearchRound(const State& cur, Clock::time_point began, SearchStats* stats) {
    const SearchMode mode = cx_.options.mode;
    stop_ = false;
    path_.clear();
    const long long expanded_before = expanded_;
    if (settings_.merge) table_.Clear();
    if (mode == SearchMode::kBranchAndBound) AStar(cur);
    else Exhaustive(cur, 0, 0);
    round_seconds_.Add(std::chrono::duration<double>(Clock::now() - began).count());
    round_expansions_.Add(double(expanded_ - expanded_before));
    if (round_.beam > 0) {
      // A round its share stopped counts as full: it needed more than it had.
      const double fill = (stop_by_time_ || stop_by_budget_) ? 1.0 : double(expanded_ - expanded_before) / BeamSlots(round_.beam);
      beam_fill_.Add(fill);
    }
    if (stop_by_time_) stats->deadline_hit = true;
    if (stop_by_budget_) stats->budget_hit = true;
    stop_by_time_ = stop_by_budget_ = false;
  }

  // The round's share of what is left of the limits (time and expansions): twice
  // the even share over the rounds still to come (counted from the distance
  // left at the pace walked so far, or the frames left), or more when the rounds
  // so far say the others will not need it (RoundShare). Before, the rounds were
  // counted at v_ref and got twice the even share only: a long path's first
  // rounds were cut at a sliver of the limit (200 m, 2 s: ~12 ms a round, while
  // a standing start in a cold process needs more), the walk was locked into the
  // slow gait the cut rounds left it in, and the whole search used 3 % of its
  // deadline (docs/path_search.md, "The limits' share on long paths").
  void ShareLimits(const State& cur) {
    const SearchProblem& problem = cx_.problem;
    const long long budget = settings_.budget;
    // The rounds to come, counted at the graph's reference pace v_ref (a slow
    // one: the count is high, which keeps a reserve for the last rounds when the
    // limit is short) and at the pace walked so far (the expected count: v_ref
    // counted a brisk walk's rounds ~3x over).
    double frames_left, frames_at_pace;
    if (problem.end_frame > 0) {
      frames_left = frames_at_pace = problem.end_frame - cur.frame;
    } else if (cx_.has_path) {
      const double pace = cur.frame > 0 ? std::max(cx_.v_ref, cur.arc / cur.frame) : cx_.v_ref;
      frames_left = std::max((cx_.path_length - cur.arc) / cx_.v_ref, double(problem.min_frames - cur.frame));
      frames_at_pace = std::max((cx_.path_length - cur.arc) / pace, double(problem.min_frames - cur.frame));
    } else {
      frames_left = frames_at_pace = settings_.horizon;
    }
    // No walk goes past max_frames (the safety cap): a path longer than the cap
    // walks has no rounds beyond it to keep a share for.
    const double frames_cap = std::max(1, problem.max_frames - cur.frame);
    frames_left = std::min(frames_left, frames_cap);
    frames_at_pace = std::min(frames_at_pace, frames_cap);
    const double rounds_left = std::max(1.0, std::ceil(frames_left / round_.commit));
    const double rounds_expected = std::max(1.0, std::ceil(frames_at_pace / round_.commit));
    round_.rounds_expected = rounds_expected;
    if (budget != LLONG_MAX) {
      const double share = RoundShare(double(budget - expanded_), round_expansions_.Typical(), rounds_left, rounds_expected);
      round_.budget_end = std::min(budget, expanded_ + std::max(1LL, static_cast<long long>(share)));
    } else {
      round_.budget_end = LLONG_MAX;
    }
    round_.has_deadline = settings_.timed;
    if (settings_.timed) {
      const double left_t = std::chrono::duration<double>(settings_.deadline - Clock::now()).count();
      const double share = std::max(0.0, RoundShare(left_t, round_seconds_.Typical(), rounds_left, rounds_expected));
      round_.deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(share));
    }
  }
  // Of `left` (seconds or expansions), what the next round may take: twice the
  // even share over rounds_left (counted at v_ref), or more while the rounds so
  // far (`typical`: their mean cost) say the rounds_expected - 1 others (counted
  // at the pace walked) will not need it, twice over (ShareLimits). When the
  // limit is short of what the rounds need, the spare is gone and the even
  // share keeps some search for every round to the last (rounds after the limit
  // are greedy, and a greedy walk can leave the path: docs/path_search.md).
  // The first two rounds (typical < 0) may take kFirstRoundEvens even shares: a
  // standing start measured at 2-3x a plain round's expansions, more in a cold
  // process, while a short limit keeps nearly all of its even split.
  static double RoundShare(double left, double typical, double rounds_left, double rounds_expected) {
    const double even = left * std::min(1.0, 2.0 / rounds_left);
    const double spare = typical >= 0 ? left - 2 * typical * (rounds_expected - 1) : kFirstRoundEvens * even;
    return std::max(even, std::min(kMaxRoundShare * left, spare));
  }

  // Commits the first round_.commit frames' worth of the round's best
  // extension to *w (all of it when it ends the walk); the rest becomes w->warm.
  // False when a committed edge no longer plays (an internal error).
  bool Commit(Committed* w) {
    size_t used = 0;
    if (!PlayKept(EndsWithin(w->cur), &w->cur, &w->cost, &used)) return false;
    w->edges.insert(w->edges.end(), best_edges_.begin(), best_edges_.begin() + used);
    w->warm.assign(best_edges_.begin() + used, best_edges_.end());
    return true;
  }

  // Plays, from *st, what Commit keeps of the round's best extension: its edges
  // until round_.commit frames are played (all of them when `ends`: the
  // extension ends the walk), adding their cost to *g; *used: how many edges.
  // False when an edge no longer plays.
  bool PlayKept(bool ends, State* st, double* g, size_t* used) {
    *used = 0;
    return PlayOn(ends ? -1 : round_.commit, st, g, used);
  }
  // Plays the round's best extension on from edge *used and *st until `frames`
  // output frames are played (< 0: all its edges), adding their cost to *g and
  // counting the edges in *used. False when an edge no longer plays.
  bool PlayOn(int frames, State* st, double* g, size_t* used) {
    int played = 0;
    while (*used < best_edges_.size() && !st->ended && (frames < 0 || played < frames)) {
      State next;
      if (PlayEdge(cx_, round_.lambda, *st, best_edges_[*used], INT_MAX, kInf, &next, g) != Play::kOk) return false;
      played += next.frame - st->frame;
      *st = next;
      ++*used;
    }
    return true;
  }

  // The outcome of the committed walk. Its cost is J at the plain lambda: with
  // recovery rounds (raised lambda) the walk is scored again, unless it was
  // re-anchored (J knows no anchors: the rounds' own sum then).
  SearchOutcome Finish(Committed w, const SearchStats& stats) const {
    SearchOutcome out;
    out.walk.start_node = cx_.problem.start_node;
    out.walk.start = cx_.problem.start;
    out.walk.edges = std::move(w.edges);
    out.frames = w.cur.last_frame + 1;
    out.cost = w.cost;
    if (stats.backtracks > 0 && anchors_ == 0) out.cost = Replay(cx_, out.walk).cost;
    out.capped = w.cur.capped;
    out.covered = !cx_.has_path || w.cur.last_arc >= cx_.path_length;
    out.stats = stats;
    out.stats.expanded = expanded_;
    out.stats.greedy_steps = greedy_steps_;
    out.stats.seconds = std::chrono::duration<double>(Clock::now() - settings_.start).count();
    return out;
  }

  // Would what Commit keeps of the round's best extension stand still
  // (StallRecovery::StandsStill), the walk neither starting nor ending there?
  bool IdlesInCommit(const State& cur) {
    State end;
    size_t used = 0;
    return IdleCommit(cur, &end, &used);
  }
  // IdlesInCommit, and where the commit ends: the state *end after its *used edges.
  bool IdleCommit(const State& cur, State* end, size_t* used) {
    if (cur.last_frame < 0 || EndsWithin(cur)) return false;
    *end = cur;
    double g = 0;
    if (!PlayKept(false, end, &g, used) || end->ended || end->frame <= cur.frame) return false;
    return StallRecovery::StandsStill(cx_, cur.last_position, end->last_position, end->frame - cur.frame);
  }

  // A recovery round's plan from cur that stands still over its commit and the
  // commit after it (StallRecovery::StandsStill over each, the walk neither
  // starting nor ending there): the frame the commit reaches, at which the next
  // round would start; -1 otherwise.
  int IdlesOverTwoCommits(const State& cur) {
    State mid;
    size_t used = 0;
    if (!IdleCommit(cur, &mid, &used)) return -1;
    State st = mid;
    double g = 0;
    if (!PlayOn(round_.commit, &st, &g, &used) || st.ended || st.frame - mid.frame < round_.commit) return -1;
    return StallRecovery::StandsStill(cx_, mid.last_position, st.last_position, st.frame - mid.frame) ? mid.frame : -1;
  }

  // Does the round's best extension end the walk?
  bool EndsWithin(const State& s) {
    State st = s, next;
    double g = 0;
    for (size_t i = 0; i < best_edges_.size(); ++i) {
      if (PlayEdge(cx_, round_.lambda, st, best_edges_[i], INT_MAX, kInf, &next, &g) != Play::kOk) return false;
      if (next.ended) return true;
      st = next;
    }
    return false;
  }

  bool Cancelled() {
    if (cancel_ && cancel_->load(std::memory_order_relaxed)) cancelled_ = true;
    return cancelled_;
  }

  void CheckLimits() {
    if (expanded_ >= round_.budget_end) {
      stop_ = stop_by_budget_ = true;
      return;
    }
    if ((expanded_ & 255) == 0) {
      if (Cancelled()) stop_ = true;
      if (round_.has_deadline && Clock::now() >= round_.deadline) stop_ = stop_by_time_ = true;
    }
  }
  // FramesToTravel(n, x) = the fewest frames after node n's first frame by which a walk
  // from n can have travelled x: from the reach table up to M, beyond it
  // extrapolated at a speed. With speed = the largest per-frame step, FramesToTravel obeys
  // FramesToTravel(n, x) <= m + FramesToTravel(n', x - y) for any walk reaching n' after m frames and
  // y travelled, which keeps Bound() admissible; Tail() extrapolates at the best
  // sustained speed (a realistic estimate, never below Bound's).
  double FramesToTravel(int n, double x, bool admissible) const {
    const float* R = settings_.reach + static_cast<size_t>(n) * (settings_.reach_frames + 1);
    return graph::FramesToTravel(R, settings_.reach_frames, x, admissible ? cx_.step_max : settings_.v_sustained);
  }

  // Scoring estimate of the cost after the last counted frame of `st` (a
  // horizon's cut, or a node). A child cut by the horizon inside its edge is locked into the rest of that
  // edge (cmu/ has clip edges of hundreds of frames): with a path and no end
  // frame or location targets, the rest is scored as it plays (ForcedRestTail),
  // then estimated from the edge's last frame. Without it, a long edge that
  // leaves the path after the cut looked as cheap as any, and the walk took it
  // (docs/path_search.md, "The forced rest of an edge"). Stops adding once
  // the sum passes `enough` (the child is then dropped anyway).
  double Tail(const State& st, double enough = kInf) const {
    if (st.ended) return 0;
    if (cx_.has_path && cx_.problem.end_frame <= 0 && cx_.locations.empty() && st.last_edge >= 0) {
      const Edge& ed = cx_.graph.edge(st.last_edge);
      if (st.last_offset + 1 < ed.num_frames) return ForcedRestTail(st, ed, enough);
    }
    return TailAfter(st);
  }

  // The rest of st's edge after its cut, frame by frame (lambda plus the squared
  // deviation from P(arc), the frames placed by the edge's own transform), up to
  // where the path is covered or the frame cap, then TailAfter from there.
  double ForcedRestTail(const State& st, const Edge& ed, double enough) const {
    const FloorSample* smp = cx_.graph.samples(ed).data();
    const float* edge_arc = cx_.sample_arc.data() + ed.samples_offset;
    const double theta = ed.kind == EdgeKind::kTransition ? st.W.theta - ed.frame_change.theta : st.W.theta;
    const double c = std::cos(theta), sn = std::sin(theta);
    const int q0 = st.last_offset;
    const Eigen::Vector2d s0 = smp[q0].position;
    State end = st;
    double t = 0;
    int cursor = st.path_cursor;
    for (int q = q0 + 1; q < ed.num_frames; ++q) {
      const Eigen::Vector2d d = smp[q].position - s0;
      const Eigen::Vector2d p = st.last_position + Eigen::Vector2d(c * d.x() + sn * d.y(), -sn * d.x() + c * d.y());
      const double a = st.last_arc + (edge_arc[q] - edge_arc[q0]);
      t += round_.lambda + (p - cx_.problem.path.AtOnward(std::min(a, cx_.path_length), &cursor)).squaredNorm();
      end.last_frame = st.last_frame + (q - q0);
      end.last_arc = a;
      end.last_position = p;
      end.last_offset = q;
      if (a >= cx_.path_length || end.last_frame >= cx_.problem.max_frames - 1) break;
      if (t > enough) return t;
    }
    end.path_cursor = cursor;
    return t + TailAfter(end);
  }

  // The estimate from st's last counted frame: lambda for the frames the
  // remaining distance needs at best from there (FramesAfter), a deviation
  // estimate, and the location terms still to come at the reference speed.
  double TailAfter(const State& st) const {
    const int f = st.last_frame;
    double t = 0;
    if (cx_.has_path) {
      const double rem = Remaining(cx_, st.last_arc, st.last_position);
      double frames_left;
      if (cx_.problem.end_frame > 0) {
        frames_left = cx_.problem.end_frame - 1 - f;
        t += round_.lambda * (frames_left + std::max(0.0, rem - frames_left * cx_.v_ref) / cx_.v_ref);
      } else {
        frames_left = FramesAfter(st, rem, false);
        frames_left = std::max(frames_left, double(cx_.problem.min_frames - 1 - f));
        t += round_.lambda * frames_left;
      }
      // Deviation estimate for up to a horizon of frames after the cut: the same
      // disk argument as Bound() at the reference speed.
      int cursor = st.path_cursor;
      const int n = static_cast<int>(std::min<double>(frames_left, round_.horizon));
      const int stride = std::max(1, (n + 15) / 16);
      for (int m0 = 1; m0 <= n; m0 += stride) {
        const int m = std::min(m0 + stride - 1, n);
        const double s = cx_.v_ref * m;
        const double r = (cx_.problem.path.AtOnward(std::min(st.last_arc + s, cx_.path_length), &cursor) - st.last_position).norm() - s;
        if (r <= 0) break;
        t += (m - m0 + 1) * r * r;
      }
    }
    for (size_t k = st.next_location; k < cx_.locations.size(); ++k) {
      const double r = std::max(0.0, (st.last_position - cx_.locations[k].position).norm() - cx_.v_ref * (cx_.locations[k].frame - f));
      t += cx_.w_location * r * r;
    }
    return t;
  }

  // Frames after st's last counted frame until a walk can have travelled x more.
  double FramesAfter(const State& st, double x, bool admissible) const {
    if (x <= 0) return 0;
    if (st.last_edge < 0) return FramesToTravel(st.node, x, admissible);
    const Edge& ed = cx_.graph.edge(st.last_edge);
    const float* edge_arc = cx_.sample_arc.data() + ed.samples_offset;
    const double c0 = edge_arc[st.last_offset];
    // Within the rest of the edge?
    const double rest = ed.length - c0;
    if (x <= rest) {
      for (int q = st.last_offset + 1; q < ed.num_frames; ++q)
        if (edge_arc[q] - c0 >= x) return q - st.last_offset;
      return ed.num_frames - st.last_offset;
    }
    return (ed.num_frames - st.last_offset) + FramesToTravel(ed.target, x - rest, admissible);
  }

  // A lower bound of the deviation Tail counts after the cut of any completion of
  // st that travels at most `reach` (arc) from its last counted point (st.last_arc
  // = a, st.last_position = p) to the cut and has at least `frames_left` frames
  // left there. Tail counts up to a horizon of frames after the cut (a', p'):
  // the forced rest of the edge as played, d = |p'' - P(a'')| with a'' - a' at
  // most step_max a frame, then TailAfter's estimate r(m) = |P(a_e + v_ref m) -
  // p_e| - v_ref m in blocks valued at their last frame. With P 1-Lipschitz in
  // arc length and |p'' - p| <= a'' - a (plus the transitions' jumps), every one
  // of those frames, j frames after the cut, is worth at least
  // |P(a + x) - p| - x - jumps at x = reach + step_max (j + the largest stride - 1),
  // which only falls with x. A walk lagging its reference by d on a straight
  // path pays about d^2 a frame there: this is what keeps such walks' rounds
  // short on long paths. Stops once the sum passes `enough` (still a bound).
  double TailDeviationBound(const State& st, double reach, int k, double frames_left, double enough) const {
    const int n = static_cast<int>(std::min<double>(std::max(0.0, frames_left), round_.horizon));
    if (n <= 0) return 0;
    // Transitions started on the way add their first frame's offset to the
    // position's reach (SearchTables::transition_jump), not to the arc's.
    const int tf = cx_.tables.min_transition_frames;
    const double jumps = ((k + tf - 1) / tf) * cx_.tables.transition_jump;
    const int widest = std::max(1, (round_.horizon + 15) / 16);  // Tail's largest stride
    const int stride = std::max(1, (n + 3) / 4);  // four blocks: it is evaluated for every popped prefix
    int cursor = st.path_cursor;
    double t = 0;
    for (int m0 = 1; m0 <= n; m0 += stride) {
      const int m = std::min(m0 + stride - 1, n);
      const double s = reach + cx_.step_max * (m + widest - 1);
      const double r = (cx_.problem.path.AtOnward(std::min(st.last_arc + s, cx_.path_length), &cursor) - st.last_position).norm() - s - jumps;
      if (r <= 0) break;
      t += (m - m0 + 1) * r * r;
      if (t > enough) break;
    }
    return t;
  }

  // Admissible bound of the score still to come for a child that stops at a node
  // (st.frame = the next frame, st.last_frame = st.frame - 1) inside the round.
  // The return value orders the best-first search; *beyond describes what a
  // tighter bound adds for a child that cannot finish inside the round (Beyond:
  // the frames left at the round's cut at the sustained rate, then Tail's
  // deviation there). The sum prunes (it is admissible too) but does not
  // reorder: ordered by it, the beam's slots went to other prefixes and the
  // suite's walks got worse at corners (docs/path_search.md, "Bounds on long paths").
  double Bound(const State& st, Beyond* beyond) const {
    *beyond = Beyond{};
    const auto& problem = cx_.problem;
    const int f = st.frame;
    int last = round_.end;
    if (problem.end_frame > 0) last = std::min(last, problem.end_frame - 1);
    last = std::min(last, problem.max_frames - 1);
    const int k = last - f + 1;
    if (k <= 0) return 0;
    const float* R = settings_.reach + static_cast<size_t>(st.node) * (settings_.reach_frames + 1);
    const double base = st.arc - st.last_arc;  // step from the last counted frame into frame f
    double t = 0;
    if (cx_.has_path) {
      const double lam = round_.lambda, rem = std::max(0.0, Remaining(cx_, st.last_arc, st.last_position) - base);
      int counted = k;  // frames f .. f + counted - 1 are surely output
      if (problem.end_frame > 0) {
        const double far = R[k - 1];
        t += lam * k;
        if (problem.end_frame - 1 <= round_.end) {
          t += lam * std::max(0.0, rem - far) / cx_.v_ref;
        } else {
          const double j = problem.end_frame - 1 - round_.end;
          t += lam * j + lam * std::max(0.0, rem - far - j * cx_.v_ref) / cx_.v_ref;
        }
      } else {
        // Ends at frame f + j with j >= FramesToTravel (j >= min_frames - 1 - f), or is cut
        // (or capped) and its Tail needs the rest; only frames up to the earliest
        // possible end are surely counted.
        const double phi = FramesToTravel(st.node, rem, true);
        const double first_end = std::max(phi, double(problem.min_frames - 1 - f));
        if (last < round_.end) {
          t += lam * std::min<double>(k, first_end + 1);  // capped inside this round
        } else {
          double frames = first_end + 1;
          if (phi >= k) {
            // It cannot cover the path inside the round (not even at the reach's
            // pace), so every completion counts the k frames up to the round's end
            // and, at its cut, Tail's frames for what is left there, which are
            // >= (left) / v_sustained - slack from any cut (SustainedSlack); what
            // is left is at least rem less the most it can travel in k - 1
            // frames. On a long path this is far above phi's step_max pace.
            const int M = settings_.reach_frames;
            const double travel = k - 1 <= M ? double(R[k - 1]) : double(R[M]) + (k - 1 - M) * cx_.step_max;
            const double left = (rem - travel) / settings_.v_sustained - settings_.sustained_slack;
            beyond->time = lam * std::max(0.0, k + left - frames);
            // Tail's deviation estimate at that cut, unless the walk may be capped there.
            if (problem.max_frames - 1 > round_.end) *beyond = {beyond->time, base + travel, left, k, true};
          }
          t += lam * frames;
        }
        counted = static_cast<int>(std::min<double>(k, first_end + 1));
      }
      // Deviation, in-horizon frames: after travelling s from its last counted
      // frame the character is within s of p there, and the reference point is
      // P(a + s), so d >= |P(a + s) - p| - s, which does not grow with s; s is at
      // most base + R[m] on frame f + m.
      // r(m) does not grow with m, so blocks of `stride` frames each count the
      // value at their last frame (at most 16 evaluations; still a lower bound).
      int cursor = st.path_cursor;
      const int n = std::min(counted, settings_.reach_frames + 1);
      const int stride = std::max(1, (n + 15) / 16);
      for (int m0 = 0; m0 < n; m0 += stride) {
        const int m = std::min(m0 + stride, n) - 1;
        const double s = base + R[m];
        const double r = (cx_.problem.path.AtOnward(std::min(st.last_arc + s, cx_.path_length), &cursor) - st.last_position).norm() - s;
        if (r <= 0) break;
        t += (m - m0 + 1) * r * r;
      }
    }
    for (size_t i = st.next_location; i < cx_.locations.size(); ++i) {
      const LocationTarget& lt = cx_.locations[i];
      if (lt.frame < f) continue;
      const double dist = (st.last_position - lt.position).norm();
      const double r = lt.frame <= last ? dist - (base + R[std::min(lt.frame - f, settings_.reach_frames)])
                                        : dist - (base + R[std::min(k - 1, settings_.reach_frames)]) - cx_.v_ref * (lt.frame - last);
      if (r > 0) t += cx_.w_location * r * r;
    }
    return t;
  }

  // Merged state of a child at a node: node, next frame, pose stage, location
  // index, and cells of its next frame's floor position, heading (both in the
  // request frame, SearchWalk) and arc length. Walks in one cell continue (almost) alike; the cheaper one is kept.
  uint64_t MergeKey(const State& st) const {
    const FloorSample& s0 = cx_.node_sample[st.node];
    const double x = st.cos_theta * s0.position.x() + st.sin_theta * s0.position.y() + st.W.tx;
    const double z = -st.sin_theta * s0.position.x() + st.cos_theta * s0.position.y() + st.W.tz;
    const double h = s0.heading + st.W.theta;
    const int64_t q[7] = {st.node, st.frame, st.stage * 65536 + st.next_location, static_cast<int64_t>(std::floor(x / settings_.cell)),
                          static_cast<int64_t>(std::floor(z / settings_.cell)), static_cast<int64_t>(std::floor(h / settings_.angle_cell)),
                          static_cast<int64_t>(std::floor(st.arc / settings_.cell))};
    uint64_t k = 0x243F6A8885A308D3ull;
    for (int64_t v : q) k = SplitMix64(k ^ static_cast<uint64_t>(v));
    return k;
  }

  // Heading sector (0 .. settings_.sectors - 1) of the heading, in the request frame
  // (SearchWalk: heading 0 = the path's start direction), of a node child's
  // next frame (the first sample of its node's out-edges, which all start at
  // the node's frame).
  int Sector(const State& st) const { return SectorOf(st.node, st.W.theta); }
  int SectorOf(int node, double theta) const {
    const double h = cx_.node_sample[node].heading + theta;
    const double u = (h - 2 * M_PI * std::floor(h / (2 * M_PI))) / (2 * M_PI);  // [0, 1]
    return std::min(settings_.sectors - 1, static_cast<int>(u * settings_.sectors));
  }

  // Would the child of s over edge e be dropped by the beam when popped? True
  // only for a child that stops at a node inside the round (not complete, not
  // ending the walk within the edge) whose frame, or frame and heading sector,
  // has already had all its beam expansions: the counts only grow, so the pop
  // would skip it. Such children are not played, and not recorded for merging
  // either (a prefix the beam drops does not stand in for one in another
  // heading sector of the same merge cell).
  bool BeamFull(const State& s, int e) const {
    const Edge& ed = cx_.graph.edge(e);
    const int n = ed.num_frames;
    const int last = s.frame + n - 1;  // the edge's last output frame
    if (last >= round_.end) return false;                                   // complete: reaches the horizon
    if (cx_.problem.end_frame > 0 && cx_.problem.end_frame - 1 <= last) return false; // may end the walk
    if (last >= cx_.problem.max_frames - 1) return false;                        // may be capped
    if (cx_.has_path && s.arc + cx_.sample_arc[ed.samples_offset + n - 1] >= cx_.path_length) return false;  // may cover the path
    const int fi = last + 1 - round_.start;
    if (per_frame_[fi] >= BeamAt(fi)) return true;
    if (settings_.sectors <= 1) return false;
    // Compose(W, frame_change).theta, as PlayEdge computes it.
    const double theta = ed.kind == EdgeKind::kTransition ? s.W.theta + ed.frame_change.theta : s.W.theta;
    return per_sector_[static_cast<size_t>(fi) * settings_.sectors + SectorOf(ed.target, theta)] >= SectorCapAt(fi);
  }

  // The beam of the round's frame fi (frames from the round's start): settings_.beam, and
  // in a stall-recovery round (horizon round_.horizon beyond the plain settings_.horizon) half of it past
  // the plain horizon: that stretch is there to see the way out of the stall, not
  // to choose among near-equal walks.
  int BeamAt(int fi) const { return (round_.horizon > settings_.horizon && fi >= settings_.horizon) ? std::max(1, (round_.beam + 1) / 2) : round_.beam; }
  // The expansions a round of this horizon may make at beam b: b for each frame of the
  // plain horizon, half of b past it (BeamAt).
  double BeamSlots(int b) const {
    const int plain = std::min(round_.horizon, settings_.horizon);
    return double(b) * plain + double((b + 1) / 2) * (round_.horizon - plain);
  }
  // Sets round_.beam: settings_.beam, unless what the limits leave for a round
  // (an even split of what is left over the rounds expected at the pace walked:
  // expansions, and seconds at the search's Children calls a second so far, the
  // incumbents' greedy steps taken out) is short of what a round at that beam
  // takes (its slots times the share of them the rounds so far used). Then the
  // beam that split pays for (at least kMinBeam, at most twice the last round's),
  // and the round may take that split even where its share (ShareLimits) is less.
  // Before two rounds, nothing says what a round takes (the first, a standing
  // start, takes more) and the round's share stands in for the split. Why: a
  // best-first round stopped by its share has looked only a few frames deep and
  // keeps its greedy incumbent. On a long path with a short limit every round was
  // stopped that way (100 ms, 150 m: 256 expansions a round against ~2,100), and
  // the walk, greedy from round to round, left the path by tens of body lengths; a
  // narrow round reaches its horizon and follows the path (docs/path_search.md,
  // "Short limits"). Returns which limit narrowed it (*by_time: the deadline).
  // With limits the walk needs less than, the beam stays settings_.beam.
  bool NarrowRound(int rounds_done, bool* by_time) {
    round_.beam = settings_.beam;
    if (settings_.beam <= 0) return false;
    const bool known = beam_fill_.Typical() >= 0;
    const double rounds = round_.rounds_expected;
    const Clock::time_point now = Clock::now();
    double budget_cap = kInf, time_cap = kInf;  // the split: expansions, Children calls
    double share = kInf;                        // the round's share (ShareLimits), the same units
    double rate = 0;                            // Children calls a second
    if (round_.budget_end != LLONG_MAX) {
      share = double(round_.budget_end - expanded_);
      budget_cap = known ? double(settings_.budget - expanded_) / rounds : share;
    }
    if (round_.has_deadline) {
      const double work = double(expanded_ + greedy_steps_);
      const double spent = std::chrono::duration<double>(now - settings_.start).count();
      if (work > 0 && spent > 0) {
        rate = work / spent;
        const double greedy = double(greedy_steps_) / std::max(1, rounds_done);
        const double all_left = std::max(0.0, std::chrono::duration<double>(settings_.deadline - now).count());
        const double round_left = std::max(0.0, std::chrono::duration<double>(round_.deadline - now).count());
        share = std::min(share, round_left * rate);
        time_cap = known ? all_left * rate / rounds - greedy : round_left * rate;
      }
    }
    const double cap = std::min(budget_cap, time_cap);
    const double fill = known ? std::clamp(beam_fill_.Typical(), 0.05, 1.0) : 1.0;
    // A round whose own share pays for a full one keeps the full beam: the split
    // alone, measured over a few rounds, also falls short on a passing slow spell
    // of the host, with the limit ample.
    const double full = fill * BeamSlots(settings_.beam);
    if ((share >= full || cap >= full) && last_beam_ >= settings_.beam) return false;
    const double per_beam = fill * BeamSlots(2) / 2;  // expansions a unit of beam takes
    // At most twice the last round's beam: a round that ended at once (its
    // incumbent proven best) says little about what a wider one would take.
    const int most = std::min(settings_.beam, 2 * std::max(1, last_beam_));
    round_.beam = std::max(std::min(kMinBeam, most), static_cast<int>(std::min(std::max(0.0, cap) / per_beam, double(most))));
    if (round_.beam >= settings_.beam) return false;  // back to the full beam (cap was enough)
    if (known && budget_cap < kInf)
      round_.budget_end = std::min(settings_.budget, std::max(round_.budget_end, expanded_ + static_cast<long long>(budget_cap)));
    if (known && time_cap < kInf && rate > 0)
      round_.deadline = std::min(settings_.deadline, std::max(round_.deadline, now + std::chrono::duration_cast<Clock::duration>(
                                                                                     std::chrono::duration<double>(std::max(0.0, time_cap) / rate))));
    *by_time = time_cap < budget_cap;
    return true;
  }
  // Expansions of frame fi allowed in one heading sector: half its beam, rounded up.
  int SectorCapAt(int fi) const { return (BeamAt(fi) + 1) / 2; }
  uint64_t Tie(int edge) const { return SplitMix64(cx_.options.seed ^ (static_cast<uint64_t>(edge) * 0x9E3779B97F4A7C15ull)); }

  // Children of s in visiting order (score estimate, then the seeded tie-break).
  // A child whose cost exceeds `bound` while its edge plays is left out.
  // with_bound (the best-first search): incomplete children get their bound and,
  // as their estimate, the bound too (the search orders them by bound only; the
  // Tail estimate is only needed to score complete extensions); with merging,
  // an incomplete child that the state table already dominates is left out
  // before its bound is computed (the search would drop it: the table's costs
  // only go down), and the others carry their merge key.
  void Children(const State& s, double g, double bound, bool with_bound, std::vector<Child>* kids) {
    kids->clear();
    const bool beam_filter = with_bound && settings_.beam > 0;
    // Two passes: the edges are played first and the memory the second pass
    // reads (the state table's slot, the reach table's row) is requested for
    // every child at once, so that the cache misses overlap; the edges' samples
    // are requested before the first is played.
    for (int e : cx_.graph.out_edges(s.node)) {
      const Edge& ed = cx_.graph.edge(e);
      __builtin_prefetch(cx_.graph.samples(ed).data());
      __builtin_prefetch(cx_.sample_arc.data() + ed.samples_offset);
    }
    for (int e : cx_.graph.out_edges(s.node)) {
      if (beam_filter && BeamFull(s, e)) continue;
      Child& c = kids->emplace_back();
      c.edge = e;
      c.g = g;
      if (PlayEdge(cx_, round_.lambda, s, e, round_.end, bound, &c.st, &c.g) != Play::kOk) {
        kids->pop_back();
        continue;
      }
      c.complete = c.st.ended || c.st.last_frame >= round_.end;
      if (with_bound && !c.complete) {
        if (settings_.merge) {
          c.merge_key = MergeKey(c.st);
          table_.Prefetch(c.merge_key);
        }
        // Bound reads R[M] and R[m] for the round's frames left (16 floats a line).
        const float* R = settings_.reach + static_cast<size_t>(c.st.node) * (settings_.reach_frames + 1);
        const int rows = std::min(settings_.reach_frames, round_.end - c.st.frame + 1);
        for (int m = 0; m <= rows; m += 16) __builtin_prefetch(R + m);
        __builtin_prefetch(R + settings_.reach_frames);
      }
    }
    size_t n = 0;
    for (size_t i = 0; i < kids->size(); ++i) {
      Child& c = (*kids)[i];
      if (with_bound && !c.complete) {
        if (settings_.merge && table_.Get(c.merge_key) <= c.g) continue;
        c.bound = c.key = c.g + Bound(c.st, &c.beyond);
        c.prune = c.bound + c.beyond.time;  // the deviation part is added if it is popped
      } else {
        c.key = c.g + Tail(c.st, bound - c.g);
        c.prune = c.bound = c.key;
      }
      c.tie = Tie(c.edge);
      if (n != i) (*kids)[n] = c;
      ++n;
    }
    kids->resize(n);
    std::sort(kids->begin(), kids->end(), [](const Child& a, const Child& b) {
      return a.key < b.key || (a.key == b.key && (a.tie < b.tie || (a.tie == b.tie && a.edge < b.edge)));
    });
  }

  // Greedy descent from s to the end of the round, first following `prefix` as
  // far as it stays playable. Updates *best / *edges when it scores lower.
  void Greedy(const State& s0, double g0, const std::vector<int>& prefix, double* best, std::vector<int>* edges) {
    State s = s0;
    double g = g0;
    std::vector<int> walk;
    std::vector<Child> kids;
    size_t i = 0;
    for (;;) {
      ++greedy_steps_;  // not an expansion: max_expansions bounds the best-first search only
      Children(s, g, kInf, false, &kids);
      if (kids.empty()) return;
      const Child* pick = &kids[0];
      if (i < prefix.size()) {
        const Child* follow = nullptr;
        for (const Child& c : kids)
          if (c.edge == prefix[i]) follow = &c;
        if (follow) {
          pick = follow;
          ++i;
        } else {
          i = prefix.size();  // the previous plan no longer applies: greedy from here
        }
      }
      walk.push_back(pick->edge);
      if (pick->complete) {
        if (pick->key < *best) {
          *best = pick->key;
          *edges = walk;
        }
        return;
      }
      s = pick->st;
      g = pick->g;
    }
  }

  // Best-first (A*) over the round's walk prefixes, ordered by g + Bound (ties:
  // the deeper prefix, then the seeded tie-break). Stops when the smallest
  // bound left cannot beat the best complete extension by more than the
  // tolerance: that extension is then optimal within it.
  struct Open {
    State st;
    double g;
    int parent, edge;
    Beyond beyond;  // Child::beyond
  };
  // The fields the pop needs (bound, g, frame, sector) are copied here so that
  // prefixes skipped at the pop (merged, over the beam) never touch the arena.
  struct QItem {
    double bound, g;
    double prune;  // Child::prune
    uint64_t tie;
    int id;
    int frame;     // the prefix's next output frame
    int sector;    // heading sector of its next frame (beam diversity)
    bool operator<(const QItem& o) const {  // std heap: max-heap, so "less" = worse
      if (bound != o.bound) return bound > o.bound;
      if (g != o.g) return g < o.g;
      return tie > o.tie;
    }
  };

  double Threshold() const { return best_ * (1 + 1e-9 - settings_.relative_tolerance) - settings_.tolerance; }

  void AStar(const State& root) {
    per_frame_.assign(round_.end - round_.start + 2, 0);
    if (settings_.beam > 0 && settings_.sectors > 1) per_sector_.assign(per_frame_.size() * settings_.sectors, 0);
    arena_.clear();
    superseded_.clear();
    superseded_.push_back(0);
    heap_.clear();
    arena_.push_back({root, 0, -1, -1, Beyond{}});
    heap_.push_back({0, 0, 0, 0, 0, root.frame, 0});
    std::vector<Child>& kids = kids_.empty() ? kids_.emplace_back() : kids_[0];
    while (!heap_.empty()) {
      // Proof of optimality: the heap pops in bound order, so its top is the
      // smallest bound still open.
      if (heap_.front().bound > Threshold()) break;
      {  // the top's prefix is read below: request it before the heap is reordered
        const char* a = reinterpret_cast<const char*>(&arena_[heap_.front().id]);
        for (size_t b = 0; b < sizeof(Open); b += 64) __builtin_prefetch(a + b);
      }
      std::pop_heap(heap_.begin(), heap_.end());
      const QItem it = heap_.back();
      heap_.pop_back();
      if (settings_.merge && superseded_[it.id]) continue;  // beaten since pushed
      if (it.prune > Threshold()) continue;  // cannot beat the incumbent found since it was pushed
      if (const Beyond& b = arena_[it.id].beyond; b.deviation) {
        // The deviation part of the pruning bound, computed for the prefixes
        // popped only (most children are never popped).
        const double cut = Threshold() - it.prune;
        if (TailDeviationBound(arena_[it.id].st, b.reach, b.k, b.left, cut) > cut) continue;
      }
      if (settings_.beam > 0) {
        // At most BeamAt(fi) expansions per output frame: the best-bounded prefixes that
        // reach it; at most SectorCapAt(fi) of them in one heading sector.
        const int fi = std::clamp(it.frame - round_.start, 0, static_cast<int>(per_frame_.size()) - 1);
        int& n = per_frame_[fi];
        if (n >= BeamAt(fi)) continue;
        if (settings_.sectors > 1) {
          int& ns = per_sector_[static_cast<size_t>(fi) * settings_.sectors + it.sector];
          if (ns >= SectorCapAt(fi)) continue;
          ++ns;
        }
        ++n;
      }
      ++expanded_;
      CheckLimits();
      if (stop_) break;
      const State st = arena_[it.id].st;
      const double g = arena_[it.id].g;
      // Children whose cost passes the cut while their edge plays are not
      // played further (their bound could only be higher).
      Children(st, g, std::min(best_, Threshold()), true, &kids);
      for (const Child& c : kids) {
        if (c.prune > Threshold()) continue;
        if (c.complete) {
          if (c.key < best_) {
            best_ = c.key;
            best_edges_.clear();
            best_edges_.push_back(c.edge);
            for (int id = it.id; id > 0; id = arena_[id].parent) best_edges_.push_back(arena_[id].edge);
            std::reverse(best_edges_.begin(), best_edges_.end());
          }
          continue;
        }
        const uint64_t key = c.merge_key;
        const int id = static_cast<int>(arena_.size());
        if (settings_.merge) {
          int superseded = -1;
          if (table_.Dominated(key, c.g, id, &superseded)) continue;
          if (superseded >= 0) superseded_[superseded] = 1;  // beaten: skipped when popped
        }
        if (arena_.size() >= kMaxOpen) {
          stop_ = stop_by_budget_ = true;
          break;
        }
        arena_.push_back({c.st, c.g, it.id, c.edge, c.beyond});
        superseded_.push_back(0);
        heap_.push_back({c.bound, c.g, c.prune, c.tie, id, c.st.frame, settings_.sectors > 1 && settings_.beam > 0 ? Sector(c.st) : 0});
        std::push_heap(heap_.begin(), heap_.end());
      }
      if (stop_) break;
    }
  }

  // Every extension of the round, depth first, no pruning (the reference the
  // tests compare the best-first search with).
  void Exhaustive(const State& s, double g, size_t depth) {
    ++expanded_;
    CheckLimits();
    if (stop_) return;
    while (kids_.size() <= depth) kids_.emplace_back();
    std::vector<Child>& kids = kids_[depth];
    Children(s, g, kInf, false, &kids);
    for (const Child& c : kids) {
      if (stop_) return;
      if (c.complete) {
        if (c.key < best_) {
          best_ = c.key;
          best_edges_ = path_;
          best_edges_.push_back(c.edge);
        }
        continue;
      }
      path_.push_back(c.edge);
      Exhaustive(c.st, c.g, depth + 1);
      path_.pop_back();
    }
  }


  const Context& cx_;
  const std::atomic<bool>* cancel_;
  const SearchSettings settings_;
  Round round_;
  // Counters and stop flags, over the whole search (the stop flags: per round).
  int anchors_ = 0;             // re-anchorings (Reanchor), rewound ones included
  double anchored_ = 0;         // arc they took back in all, file units
  // At most this share of the arc walked is ever taken back: a walk that makes
  // no headway still reaches the path's length (and end_extra past it).
  static constexpr double kMaxAnchoredShare = 0.05;
  long long expanded_ = 0;      // node expansions of the best-first / exhaustive searches
  // What the rounds searched so far took (ShareLimits): a round's typical cost is
  // their mean, the first round's left out (a standing start, several times a plain
  // round's: a mean it inflates took the spare from every round after it); -1
  // before two rounds.
  struct RoundCosts {
    int rounds = 0;
    double after_first = 0;  // the sum over rounds 2..
    void Add(double cost) {
      if (rounds++ > 0) after_first += cost;
    }
    double Typical() const { return rounds < 2 ? -1 : after_first / (rounds - 1); }
  };
  RoundCosts round_seconds_, round_expansions_;  // seconds, expansions
  static constexpr double kMaxRoundShare = 0.25;  // most of what is left one round may take
  static constexpr double kFirstRoundEvens = 8;   // the first round's most, in even shares
  // The share of its beam's slots a round uses (NarrowRound), as round costs: the
  // mean without the first round (1 for a round its share stopped).
  RoundCosts beam_fill_;
  static constexpr int kMinBeam = 2;
  int last_beam_ = 1 << 20;  // the last searched round's beam (NarrowRound)
  long long greedy_steps_ = 0;  // greedy descent steps (incumbents, rounds after the budget)
  bool stop_ = false, stop_by_time_ = false, stop_by_budget_ = false, cancelled_ = false;
  // The round's best complete extension and its score.
  double best_ = kInf;
  std::vector<int> best_edges_;
  // Scratch, reused from round to round.
  std::vector<int> path_;                // Exhaustive's current prefix
  std::deque<std::vector<Child>> kids_;  // per depth; a deque keeps references stable while it grows
  static constexpr size_t kMaxOpen = size_t(1) << 20;  // prefixes kept per round (~160 MB at most)
  std::vector<Open> arena_;
  // Per arena entry: a cheaper prefix with the same merge key was recorded after
  // it (the state table's cost for its key went below its g), so its pop is skipped.
  std::vector<char> superseded_;
  std::vector<QItem> heap_;       // open prefixes by bound (then the deeper, then the seeded tie-break)
  std::vector<int> per_frame_;    // beam: expansions per frame of the round
  std::vector<int> per_sector_;   // beam diversity: expansions per (frame, heading sector) of the round
  StateTable table_;
};

}  // namespace

Result<SearchOutcome> SearchWalk(const MotionGraph& graph, const SearchTables& tables, const SearchProblem& problem,
                                 const PathSearchOptions& options, const std::atomic<bool>* cancel) {
  if (tables.node_sample.size() != static_cast<size_t>(graph.num_nodes()))
    return MakeError(ErrorCode::kInvalidArgument, "search: tables of another graph: " +
                                                      std::to_string(tables.node_sample.size()) + " nodes, the graph has " +
                                                      std::to_string(graph.num_nodes()));
  if (problem.start_node < 0 || problem.start_node >= graph.num_nodes())
    return MakeError(ErrorCode::kInvalidArgument, "search: start node " + std::to_string(problem.start_node) +
                                                      " out of range (graph has " + std::to_string(graph.num_nodes()) + " nodes)");
  if (!problem.path.valid() && problem.end_frame <= 0)
    return MakeError(ErrorCode::kInvalidArgument, "search: nothing ends the walk: expected a path or an end frame");
  if (problem.max_frames < 1)
    return MakeError(ErrorCode::kInvalidArgument, "search: max_frames must be >= 1, got " + std::to_string(problem.max_frames));
  if (!(options.horizon_s > 0) || !(options.commit_s > 0))
    return MakeError(ErrorCode::kInvalidArgument, "search: horizon_s and commit_s must be > 0");
  // The search runs in the request's own frame (CanonicalFrame), so that a
  // request moved by a rigid floor transform gives the same walk moved by it.
  const core::FloorTransform to_world = CanonicalFrame(tables, problem);
  const double bl = graph.database().skeleton ? graph.database().skeleton->CharacteristicLength() : 1.0;
  const SearchProblem local = ToFrame(problem, core::Inverse(to_world), bl);
  const Context cx(graph, tables, local, options);
  Searcher s(cx, cancel);
  auto out = s.Run();
  if (!out.ok()) return out;
  out->walk.start = core::Compose(to_world, out->walk.start);
  return out;
}

core::FloorTransform CanonicalFrame(const SearchTables& tables, const SearchProblem& problem) {
  core::FloorTransform f;
  if (problem.path.valid()) {
    const Eigen::Vector2d d = problem.path.Direction(0);
    const Eigen::Vector2d o = problem.path.points()[0];
    f.theta = std::atan2(d.x(), d.y());
    f.tx = o.x();
    f.tz = o.y();
    return f;
  }
  // No path: the start node's first frame as placed by W0.
  FloorSample s0;
  if (problem.start_node >= 0 && problem.start_node < static_cast<int>(tables.node_sample.size())) s0 = tables.node_sample[problem.start_node];
  const Eigen::Vector2d o = core::Apply(problem.start, s0.position);
  f.theta = core::WrapAngle(s0.heading + problem.start.theta);
  f.tx = o.x();
  f.tz = o.y();
  return f;
}

namespace {
// Rounds to a grid of `q`: a value computed two ways that differ only by
// floating-point rounding (~1e-16 relative) lands on the same grid point unless
// it straddles a grid line (probability ~ the rounding error / q).
double Snap(double v, double q) { return std::round(v / q) * q; }
Eigen::Vector2d Snap(const Eigen::Vector2d& v, double q) { return {Snap(v.x(), q), Snap(v.y(), q)}; }
constexpr double kPositionGrid = 1e-9;  // body lengths
constexpr double kAngleGrid = 1e-12;    // radians
core::FloorTransform SnapTransform(core::FloorTransform w, double bl) {
  w.theta = Snap(core::WrapAngle(w.theta), kAngleGrid);
  w.tx = Snap(w.tx, kPositionGrid * bl);
  w.tz = Snap(w.tz, kPositionGrid * bl);
  return w;
}
}  // namespace

SearchProblem ToFrame(const SearchProblem& problem, const core::FloorTransform& t, double bl) {
  const double q = kPositionGrid * bl;  // file units
  constexpr double qa = kAngleGrid;
  SearchProblem out = problem;
  out.start = SnapTransform(core::Compose(t, problem.start), bl);
  if (problem.path.valid()) {
    std::vector<Eigen::Vector2d> pts;
    pts.reserve(problem.path.points().size());
    for (const Eigen::Vector2d& p : problem.path.points()) pts.push_back(Snap(core::Apply(t, p), q));
    out.path = Polyline(pts);
  }
  for (LocationTarget& l : out.locations) {
    l.position = Snap(core::Apply(t, l.position), q);
    if (l.facing) *l.facing = Snap(core::WrapAngle(*l.facing + t.theta), qa);
  }
  return out;
}

WalkCost EvaluateWalk(const MotionGraph& graph, const SearchTables& tables, const SearchProblem& problem,
                      const PathSearchOptions& options, const Walk& walk) {
  // In the frame SearchWalk searches in, so that J agrees with its cost to rounding.
  const core::FloorTransform to_world = CanonicalFrame(tables, problem);
  const double bl = graph.database().skeleton ? graph.database().skeleton->CharacteristicLength() : 1.0;
  const core::FloorTransform from_world = core::Inverse(to_world);
  const SearchProblem local = ToFrame(problem, from_world, bl);
  Walk w = walk;
  w.start = SnapTransform(core::Compose(from_world, walk.start), bl);
  const Context cx(graph, tables, local, options);
  return Replay(cx, w);
}

}  // namespace mg::graph
