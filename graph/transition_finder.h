// Candidate transitions of a motion graph (Kovar, Gleicher, Pighin 2002): the local
// minima of the aligned window distance D (window_distance.h) below a threshold.
// docs/graph.md ("Transition candidates") has the definitions in full and why they
// are so; the contract:
// - The matrix: entry (a, b) = D(window a, window b), a and b window starts (global
//   frames), +inf when a window crosses a clip boundary. D is symmetric, so one
//   minimum (a, b) gives transition a -> b (from_frame i = a, to_frame j = b + k - 1,
//   transition.h) and b -> a, each kept when its frames exist (i + k <= frames(A),
//   j + 1 < frames(B)).
// - A local minimum: defined, below the threshold, not trivial (same clip and
//   |a - b| < exclude_diagonal_frames), no larger than any of its 8 neighbours in the
//   same clip pair (ties: the first in row-major order). Compared on the exact D, so
//   the same motion in another layout, unit or up axis gives the same minima.
// - Contacts (require_contact_match): dropped unless mask[a] == mask[b] and
//   mask[a + k - 1] == mask[b + k - 1] (both ends of the blend).
// - Costs are relative: sqrt(D) / Skeleton::CharacteristicLength() (unit-free).
// - kDense finds every minimum; kCandidates (FLANN neighbours, then descents) a
//   subset of them, within a budget per window for near-duplicate takes
//   (takes_per_family; dense mode only when asked). Results do not depend on the
//   thread count.
// Each returned Transition carries the cost and align of the double-precision
// reference (ReferenceWindowDistance), not the float kernel's value.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/result.h"
#include "graph/build_params.h"
#include "graph/distance_image.h"
#include "graph/motion_database.h"
#include "graph/pose_cloud.h"
#include "graph/transition.h"

namespace mg::graph {

// The fixed threshold callers use when they want one: a relative cost of 0.035 (an
// RMS point distance of 3.5 % of the body size, about 6 cm for a 1.75 m body).
inline constexpr double kDefaultRelativeThreshold = 0.035;

// An automatic threshold and how it was found.
struct AutoThreshold {
  double threshold = 0;     // relative cost (unit-free), > 0
  std::string description;  // for people: "auto: ..." with the rule's numbers
};

// What FindTransitions searches with (a build sets them from BuildParams,
// build_params.h). Out-of-range values are refused (kInvalidArgument naming the field).
struct TransitionFinderParams {
  // k, graph frames (>= 1): the window compared, and a transition's blend (unless
  // max_blend_scale lengthens it). About 1/3 s at the working rate; the caller
  // converts seconds.
  int window_frames = 10;
  // The relative cost a minimum must be below (> 0); nullopt: the automatic threshold
  // (ResolveAutoThreshold over this search's minima).
  std::optional<double> threshold;
  // Lee et al. 2002: a minimum is kept only when the contact states agree at both ends
  // of the blend (above). No effect while contact_mask is empty.
  bool require_contact_match = true;
  // Per global frame of the database (size num_frames, or empty: no check): bit f set
  // when foot f is in contact (core/foot_contact.h).
  std::vector<uint8_t> contact_mask;
  // kDense: every pair (exact, O(N^2) time); kCandidates: FLANN neighbours (a subset of
  // the minima, for large databases); kAuto: dense below dense_limit_frames frames.
  enum class Mode { kAuto, kDense, kCandidates } mode = Mode::kAuto;
  int dense_limit_frames = kDefaultDenseLimitFrames;  // kAuto's switch, database frames (>= 0)
  // Candidate mode: the non-trivial FLANN neighbours searched per window (>= 1); more
  // finds more of the dense minima, at more cost.
  int knn = kDefaultKnn;
  // Candidate mode: the steps one window's k-NN search may take in the k-d tree (leaves
  // entered plus branches weighed on the way back, in the tree's depth-first order; it
  // then keeps the nearest it found), so that a query costs the same at any database
  // size. 0: automatic (2 a neighbour asked: 298 for knn 128), -1: no bound (the k-d
  // tree's search with eps = 2 to its end), >= 1: this many.
  long long knn_search_steps = 0;
  // Candidate mode: the pairs one thread's descents keep in their memo before every
  // memo is merged into the known pairs (>= 0; 0: automatic, ~8.1 M: <= 256 MB a
  // thread). Memory and time only: the result does not depend on it.
  long long descent_memo_pairs = 0;
  // Candidate mode, the reference for tests: every propagation round pairs all the
  // minima again, not only those with a minimum new since the previous round, and keeps
  // the repeats of a pair until the round's end (the same result, more look-ups and
  // memory).
  bool propagate_every_pair = false;
  // The budget of near-duplicate takes (many takes of one walk; a benchmark set's
  // resampled copies): a window keeps its minima with at most this many takes of each
  // family of near-duplicates, those holding its cheapest minima there (docs/graph.md,
  // "session 16"); a minimum stays when either of its windows keeps it. Families:
  // clips of which at least half the windows of each have a first-pass neighbour in
  // the other (the second neighbour pass's). On copy sets the minima otherwise grow as
  // frames x copies (every window has one with every copy of itself), and the search
  // with them. -1: kDefaultTakesPerFamily in candidate mode, none in dense mode;
  // 0: none; >= 1: in either mode (dense mode then runs the first neighbour pass for
  // the families, so that the two modes can be compared like with like).
  int takes_per_family = -1;
  // Same-clip pairs with |a - b| below this many frames are trivial (never minima,
  // still neighbours); >= 0, or -1: window_frames.
  int exclude_diagonal_frames = -1;
  // Side of the down-sampled distance image returned (TransitionFinderResult::image),
  // pixels (>= 0); 0: none.
  int image_size = kDefaultImageSize;
  int num_threads = 2;  // worker threads (>= 1); results do not depend on it
  // Automatic mode only (threshold == nullopt): also return every transition below
  // AutoThresholdCap (TransitionFinderResult::below_cap), so that a second threshold
  // stage can choose again among them (ApplySecondThreshold). The result is otherwise
  // the first stage's.
  bool keep_below_cap = false;
  // A transition costlier than kAutoThresholdMax gets a blend window up to this many
  // times k (blend_window.h, Transition::window), and the automatic collection cap
  // rises with it (AutoThresholdCap). 1: every window k (BuildParams bounds it).
  double max_blend_scale = 1;
};

// TransitionFinderParams::takes_per_family's candidate-mode default.
inline constexpr int kDefaultTakesPerFamily = 2;

// What a second automatic threshold stage chooses among (keep_below_cap): a transition
// is in at threshold t when its minimum_cost < t.
// Only the transitions a stage takes get the reference cost and alignment
// (ReferenceWindowDistance, Transition::cost and align): those with minimum_cost <
// costed_below; ApplySecondThreshold adds the others it takes, from `reference`. The
// rest keep cost 0 and the identity alignment (the trial graphs of the second stage
// read neither). On cmu/ 22 k are taken, of up to 2 for each of 82,906 minima.
struct BelowCapTransitions {
  std::vector<Transition> transitions;  // minimum cost < cap, contact rule applied, sorted like candidates
  std::vector<float> minimum_cost;      // per transition: the cost of its local minimum
  std::vector<float> minima_cost;       // every canonical minimum below the cap (for minima_below_threshold)
  std::vector<float> dropped_cost;      // the minima the contact rule dropped (for dropped_by_contacts)
  std::vector<float> no_room_cost;      // the minima too near a clip end for their blend (for dropped_no_blend_room)
  double length = 0;                    // the pose cloud's characteristic length (threshold_used_units)
  double cap = 0;                       // the collection cap: AutoThresholdCap of the finder's params
  double costed_below = 0;              // transitions with minimum_cost below this have their reference
  std::vector<std::pair<int, int>> windows;  // per transition: its matched window starts (from, to), global frames
  std::shared_ptr<const PoseCloud> reference;  // the finder's pose cloud, for the reference of the others
  int window_frames = 0;                // k of the reference
  int num_threads = 1;                  // the finder's, for the reference
};

// How candidate-mode features were normalised, so the same mapping can be reproduced:
// feature = (raw - offset) * scale per raw dimension, then FLANN searches
// feature * projection (the principal components holding >= 99 % of the variance, at
// most 40 of them). P: the pose cloud's points.
struct FeatureNormalisation {
  std::vector<float> offset, scale;  // per raw dimension (6 P)
  std::vector<float> projection;     // 6 P x projected_dims, column-major (eigenvectors, largest first)
  int projected_dims = 0;            // at most 40 (0: not candidate mode)
  double projected_energy = 0;       // share of the feature variance kept, 0..1
};

// What FindTransitions found. Counts of minima are canonical (a < b: one per pair of
// directions); candidates counts transitions (up to two per minimum).
struct TransitionFinderResult {
  std::vector<Transition> candidates;  // sorted by (from_clip, from_frame, to_clip, to_frame)
  double threshold_used = 0;           // relative (unit-free), the fixed or the resolved automatic one
  double threshold_used_units = 0;     // the same as an RMS point distance, file units
  std::string threshold_mode;          // "fixed" or "auto: <rule and what it resolved to>"
  long long pairs_evaluated = 0;       // matrix entries computed (dense: half the matrix plus tile halos)
  double seconds = 0;                  // wall time of the search, s
  std::string mode_used;               // "dense" / "candidates"
  int local_minima = 0;                // canonical minima before the threshold and the contact rule
  int minima_below_threshold = 0;      // of those, below the threshold
  int dropped_by_contacts = 0;         // of those, dropped by the contact rule
  // Of those below the threshold, too near a clip end for the blend their cost asks
  // for (blend_window.h ExtendWindow): no transition made.
  int dropped_no_blend_room = 0;
  FeatureNormalisation feature_normalisation;  // candidate mode only (empty in dense mode)
  DistanceImage image;                 // params.image_size pixels a side; empty when 0
  std::optional<BelowCapTransitions> below_cap;  // automatic mode with keep_below_cap only
};

// The second stage of the automatic threshold: `result` (of FindTransitions or
// SelectTransitions with keep_below_cap, automatic mode) chosen again from its
// below_cap at second.threshold, clamped to [the first stage's threshold_used,
// below_cap->cap]; candidates, threshold_used(_units), minima_below_threshold,
// dropped_by_contacts and dropped_no_blend_room follow it, threshold_mode gets "; " + second.description, and
// below_cap is released. A result without below_cap is left as it is. The candidates
// it adds get their reference cost and alignment here (in parallel); one whose
// reference fails (it cannot for windows the finder found) gets a NaN cost, and the
// first such error is returned (the result is then not to be used).
[[nodiscard]] Status ApplySecondThreshold(TransitionFinderResult* result, const AutoThreshold& second);

// ---- The search in two halves, for sharded builds (mograph build --shard / --merge).
// FindTransitions = FindTransitionMinima (the distance matrix and its local minima:
// nearly all of the time) + SelectTransitions (threshold, contact rule, reference
// costs and alignments). The minima of shards 0..count-1 of one database and params,
// given together to SelectTransitions, give exactly FindTransitions' result
// (image included, seconds excepted).

// A canonical local minimum of the symmetric matrix: window starts a < b, whose cost
// is below the collection cap (the fixed threshold, or AutoThresholdCap when automatic).
struct TransitionMinimum {
  int a = 0, b = 0;
  float d = 0;  // D(a, b), body lengths^2 (float kernel, DistanceKernel)
};

// Dense mode: tiles of 128 rows (window starts a), tile t belonging to shard t mod
// count, so every shard gets about 1/count of the triangle. Candidate mode has only
// shard 0/1 (its neighbour search needs every window).
struct MinimaShard {
  int index = 0, count = 1;
};

struct TransitionMinima {
  MinimaShard shard;
  int num_frames = 0;                  // of the database (checked when merging)
  std::string mode_used;               // "dense" / "candidates"
  std::vector<TransitionMinimum> minima;  // sorted by (a, b)
  long long pairs_evaluated = 0;
  FeatureNormalisation feature_normalisation;  // candidate mode only
  DistanceImage image;                 // costs (RMS distance / body length), min-pooled, upper triangle; may be empty
};

// Errors: as FindTransitions; kInvalidArgument for a shard outside 0 <= index < count,
// or a sharded candidate-mode search.
Result<TransitionMinima> FindTransitionMinima(const MotionDatabase& db, const TransitionFinderParams& params,
                                              const MinimaShard& shard, const std::function<void(double)>& progress = nullptr,
                                              const std::atomic<bool>* cancel = nullptr);

// The shards must be 0..count-1 of one count, each once, of a database with the same
// number of frames and one mode (kInvalidArgument naming the shard otherwise);
// callers check that they come from the same inputs and params (build_part.h).
Result<TransitionFinderResult> SelectTransitions(const MotionDatabase& db, const TransitionFinderParams& params,
                                                 std::vector<TransitionMinima> shards,
                                                 const std::function<void(double)>& progress = nullptr);

// progress(fraction in [0, 1]) is called from the calling thread only; may be null.
// cancel (may be null) is polled between tiles -> kCancelled.
// Errors: kInvalidArgument for bad params (k < 1, contact mask of the wrong size,
// threshold <= 0 ...), kFailedPrecondition for an unfinalized database.
Result<TransitionFinderResult> FindTransitions(const MotionDatabase& db, const TransitionFinderParams& params,
                                               const std::function<void(double)>& progress = nullptr,
                                               const std::atomic<bool>* cancel = nullptr);

// The automatic threshold. Inputs: the relative costs of all non-trivial local
// minima up to kAutoThresholdMax (any order) and the number of frames N. Rule:
//   t = clamp(c_m, kAutoThresholdMin, kAutoThresholdMax), c_m = the m-th smallest
//   minimum cost, m = ceil(kAutoTransitionsPerFrame * N)
// (c_m = kAutoThresholdMax when there are fewer minima), then moved clear of the
// minimum costs next to it (ThresholdClearOfCosts; a clamped t moves across no cost
// outwards, so no cost below kAutoThresholdMin is refused and none above
// kAutoThresholdMax is kept, though the value may sit just outside the clamps).
// Nothing in it depends on units or joints; why these levels: docs/graph.md.
inline constexpr double kAutoThresholdMin = 0.02;
// Ties, in D's unit (body lengths^2). Float values of D closer than kFloatTieD are
// compared in double instead (the float kernel's rounding: docs/graph.md); double
// values closer than kExactTieD are equal.
inline constexpr float kFloatTieD = 1e-6f;
inline constexpr double kExactTieD = 1e-12;
// An automatic threshold t is never left right next to a minimum cost, where that
// rounding would decide which side the cost falls. ThresholdClearOfCosts keeps t when it
// is more than kFloatTieD (in D = cost^2) from the costs on both sides. Otherwise it
// moves t into the nearest gap between consecutive distinct costs at least
// 2 kFloatTieD wide (in D), kFloatTieD above its lower cost, or, when there is none, into
// the middle of the widest gap. Gaps tried: t's own, then outwards from it, from `first`
// to `last` places around it (kThresholdGapWindow in all), taking no cost more than
// kThresholdMaxShift (relative) from t to the other side. levels: distinct minimum
// costs, ascending; the gap above the last ends at `ceiling`, the one below the first
// starts at 0. So the set kept ({c < t'}) is the one of t, give or take costs next to t.
inline constexpr int kThresholdGapWindow = 16;
inline constexpr double kThresholdMaxShift = 0.01;
double ThresholdClearOfCosts(const std::vector<float>& levels, double t, int first, int last, double ceiling);
inline constexpr double kAutoThresholdMax = 0.06;
// The automatic threshold's second stage may rise to this: kAutoThresholdMax over the
// base window, scaled to the longest blend (blend_window.h MaxBlendedCost).
double AutoThresholdCap(int window_frames, double max_blend_scale);
inline constexpr double kAutoTransitionsPerFrame = 0.1;
AutoThreshold ResolveAutoThreshold(std::vector<float> minima_costs, int num_frames);

// Candidate-mode features of every valid window (PoseCloud::WindowInside), one row
// each (row-major, FLANN reads it in place): with m = a + (k - 1) / 2 the window's
// middle frame and F_m the floor frame of database.travel at m (floor position
// subtracted, rotated by -heading), per point p
//   sqrt(w_p) / L * F_m(x_p(m))                                 (pose, 3 values)
//   sqrt(w_p) / L * c_v * F_m-rotation(x_p(a+k-1) - x_p(a))      (velocity over the window, 3)
// c_v = sqrt((k + 1) / (12 (k - 1))) (0 for k = 1): for poses that differ linearly in
// time, the squared feature distance then approximates the squared relative window
// cost. `windows` receives the window start of each row.
struct WindowFeatures {
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> data;
  std::vector<int> windows;
  FeatureNormalisation normalisation;
};
Result<WindowFeatures> BuildWindowFeatures(const MotionDatabase& db, const PoseCloud& cloud, int window_frames);

}  // namespace mg::graph
