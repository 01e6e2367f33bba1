// Candidate transitions of a motion graph (Kovar, Gleicher, Pighin 2002): local
// minima of the aligned window distance below a threshold.
//
// The matrix. Rows and columns are window starts (global frames, see
// window_distance.h): entry (a, b) = D(window a, window b). Transition A_i -> B_j
// (transition.h) is entry (a = i, b = j - k + 1). D is symmetric (D(a, b) = D(b, a)
// with the inverse alignment), so one local minimum (a, b) of the matrix yields the
// two transitions a -> b (from_frame i = a, to_frame j = b + k - 1) and b -> a
// (i = b, j = a + k - 1), each kept when its frames exist (i + k <= frames(A),
// j + 1 < frames(B): B must go on after the blend). Both directions are therefore
// always evaluated; only half of the matrix is computed.
// Entries are undefined (+inf) when a window crosses a clip boundary.
//
// Local minimum: a defined entry, below the threshold, not trivial, and no larger than
// any of its 8 neighbours in the same clip pair; equal ones go to the first in
// row-major order, so a plateau yields one minimum. The comparison is that of the
// exact D: the float kernel's values decide where they differ by more than its
// rounding (kFloatTieD), the double closed form (window_distance.h) where they do not.
// So the same motion in another layout, unit or up axis, whose float values carry
// other rounding, gives the same minima.
// Trivial: a and b in the same clip with |a - b| < exclude_diagonal_frames, i.e.
// the transition would skip (forward or back) fewer frames than that. Trivial
// entries still serve as neighbours, so the sides of the zero-cost diagonal valley
// never become minima.
//
// Contacts (Lee et al. 2002, require_contact_match with a contact_mask): a local
// minimum is dropped unless the contact states agree where the windows are
// blended: mask[a] == mask[b] and mask[a + k - 1] == mask[b + k - 1] (the first
// and last blended frames, i.e. both ends of the transition).
//
// Threshold (relative cost = sqrt(D) / Skeleton::CharacteristicLength(), an RMS
// point distance relative to the body size: unit-free, independent of the joint
// count). Fixed: params.threshold (default kDefaultRelativeThreshold when a
// caller wants a fixed one). Automatic (nullopt): see ResolveAutoThreshold.
//
// Modes. kDense evaluates every pair with the tiled GEMM kernel
// (distance_kernel.h): memory O(N x tile), never N x N; tiles run on
// num_threads threads and results are merged in tile order (identical for any
// thread count). kCandidates (large databases): FLANN k-nearest neighbours of
// heading- and position-invariant window features (see BuildWindowFeatures,
// projected on their principal components; one deterministic k-d tree that reads
// the row-major float matrix in place), the knn nearest non-trivial windows of
// every window, the exact distance (float kernel) on those pairs only, then local
// minima: every evaluated
// pair below the cap that is no larger than its *evaluated* neighbours starts a
// steepest descent on the exact distance (evaluating the 8 neighbours of each
// step), which ends in a true local minimum of the full matrix by the definition
// above. Then matches are propagated: when minima (x, y) and (x2, z) have x and x2 up
// to 3 frames apart in one clip, the pair (y + x2 - x, z) is evaluated and descended
// from too (windows that match one window likely match each other; with many takes of
// one motion, a window's k nearest are its own copies and most transitions are only
// reached this way), for up to 3 rounds. So candidate mode reports a subset of the
// dense minima (recall measured in tests/graph/transition_finder_test.cc and the
// benchmark).
//
// Each returned Transition carries the cost and align of the double-precision
// reference (ReferenceWindowDistance), not the float kernel's value.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/result.h"
#include "graph/build_params.h"
#include "graph/distance_image.h"
#include "graph/motion_database.h"
#include "graph/pose_cloud.h"
#include "graph/transition.h"

namespace mg::graph {

// A sensible fixed threshold: RMS point distance of 3.5 % of the body size
// (about 6 cm for a 1.75 m body).
inline constexpr double kDefaultRelativeThreshold = 0.035;

struct AutoThreshold {
  double threshold = 0;
  std::string description;  // "auto: ..." with the numbers
};

struct TransitionFinderParams {
  int window_frames = 10;              // k, ~1/3 s at the working rate (caller converts seconds)
  std::optional<double> threshold;     // relative cost (see above); nullopt = automatic
  bool require_contact_match = true;   // Lee et al. 2002: same foot-contact state where the windows are blended
  std::vector<uint8_t> contact_mask;   // per global frame, bit f = foot f in contact (empty = no check)
  enum class Mode { kAuto, kDense, kCandidates } mode = Mode::kAuto;
  int dense_limit_frames = kDefaultDenseLimitFrames;  // kAuto uses dense below this many frames, FLANN candidates above
  int knn = kDefaultKnn;               // FLANN neighbours per window in candidate mode (trivial ones not counted)
  int exclude_diagonal_frames = -1;    // same-clip pairs with |a - b| < this are trivial (a = i, b = j - k + 1); -1 = window_frames
  int image_size = kDefaultImageSize;  // down-sampled distance image side (0 = none)
  int num_threads = 2;                 // worker threads (>= 1); results do not depend on it
  // Automatic mode only (threshold == nullopt): also return every transition below
  // AutoThresholdCap (TransitionFinderResult::below_cap), so that a second threshold
  // stage can choose again among them (ApplySecondThreshold). The result is otherwise
  // the first stage's.
  bool keep_below_cap = false;
  // Blend windows from cost (blend_window.h, BuildParams::max_blend_scale): a
  // transition costlier than kAutoThresholdMax gets a longer window (Transition::window);
  // the automatic collection cap is kAutoThresholdMax scaled to the longest blend
  // (AutoThresholdCap). 1 = every window k.
  double max_blend_scale = 1;
};

// What a second automatic threshold stage chooses among (keep_below_cap): a transition
// is in at threshold t when its minimum_cost < t.
struct BelowCapTransitions {
  std::vector<Transition> transitions;  // minimum cost < cap, contact rule applied, sorted like candidates
  std::vector<float> minimum_cost;      // per transition: the cost of its local minimum
  std::vector<float> minima_cost;       // every canonical minimum below the cap (for minima_below_threshold)
  std::vector<float> dropped_cost;      // the minima the contact rule dropped (for dropped_by_contacts)
  std::vector<float> no_room_cost;      // the minima too near a clip end for their blend (for dropped_no_blend_room)
  double length = 0;                    // the pose cloud's characteristic length (threshold_used_units)
  double cap = 0;                       // the collection cap: AutoThresholdCap of the finder's params
};

// How candidate-mode features were normalised (stored so the same mapping can be
// reproduced): feature = (raw - offset) * scale, per dimension; FLANN then searches
// feature * projection (principal components holding >= 99 % of the variance,
// at most 40 of them).
struct FeatureNormalisation {
  std::vector<float> offset, scale;  // per raw dimension (6 P)
  std::vector<float> projection;     // 6 P x projected_dims, column-major
  int projected_dims = 0;
  double projected_energy = 0;       // share of the feature variance kept
};

struct TransitionFinderResult {
  std::vector<Transition> candidates;  // sorted by (from_clip, from_frame, to_clip, to_frame)
  double threshold_used = 0;           // relative (unit-free)
  double threshold_used_units = 0;     // the same as an RMS distance in file units
  std::string threshold_mode;          // "fixed" or "auto: <rule and what it resolved to>"
  long long pairs_evaluated = 0;       // matrix entries computed (dense: half the matrix plus tile halos)
  double seconds = 0;
  std::string mode_used;               // "dense" / "candidates"
  int local_minima = 0;                // canonical minima (a < b) before threshold and contact filter
  int minima_below_threshold = 0;      // of those, below the threshold
  int dropped_by_contacts = 0;         // canonical minima dropped by the contact rule
  int dropped_no_blend_room = 0;       // canonical minima below the threshold too near a clip end for the
                                       // blend their cost asks for (blend_window.h ExtendWindow)
  FeatureNormalisation feature_normalisation;  // candidate mode only
  DistanceImage image;
  std::optional<BelowCapTransitions> below_cap;  // automatic mode with keep_below_cap only
};

// The second stage of the automatic threshold: `result` (of FindTransitions or
// SelectTransitions with keep_below_cap, automatic mode) chosen again from its
// below_cap at second.threshold, clamped to [the first stage's threshold_used,
// below_cap->cap]; candidates, threshold_used(_units), minima_below_threshold,
// dropped_by_contacts and dropped_no_blend_room follow it, threshold_mode gets "; " + second.description, and
// below_cap is released. A result without below_cap is left as it is.
void ApplySecondThreshold(TransitionFinderResult* result, const AutoThreshold& second);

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
// kAutoThresholdMax is kept, though the value may sit just outside the clamps). In words: aim at one
// minimum - i.e. two transitions - per 1/kAutoTransitionsPerFrame frames, but never
// refuse a transition whose cost is below the "certainly invisible" level and never
// accept one above the "visibly bad" level. Nothing in it depends on units or joints.
inline constexpr double kAutoThresholdMin = 0.02;
// Ties (body lengths^2, the unit of D). The float kernel's D carries rounding of about
// 1e-7 of the windows' second moments: up to 7.7e-8 apart on the minima of cmu/ read in
// another layout, unit or up axis (bench/layout_bench's kinds). Float values closer
// than kFloatTieD are compared in double instead; double values closer than
// kExactTieD are equal (exact ties of generated data, under double rounding).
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
