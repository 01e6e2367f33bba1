// Exact nearest-feature search over a FeatureDatabase's candidate frames, with
// Holden's (Motion-Matching demo) two-level AABB blocks.
//
// The candidates' normalised rows (feature_database.h, z = (raw - mean) / scale)
// are stored contiguously in global frame order, their dimensions permuted so
// the trajectory comes first (the groups that tell frames apart most, so the
// early exits below come soonest) and padded to kStride floats. Consecutive runs of
// kSmallBlock rows get an axis-aligned bounding box (per dimension min / max),
// runs of kLargeBlock rows another. For a query q and per-dimension weights
// w_d^2 (from the per-group FeatureWeights) the cost of row r is
//   C(r) = sum_d w_d^2 (r_d - q_d)^2      (float, dimensions in order)
// summed in kLanes partial sums (lane l takes the stored dimensions l, l + 8,
// ...; the lanes are then added in order), so the loop vectorises without
// reordering any float addition. A box's lower bound is the same sum with
// |r_d - q_d| replaced by the distance from q_d to [lo_d, hi_d]. A block whose
// bound is >= the best cost found so far is skipped; inside a row the sum stops
// after a chunk of 8 dimensions once it reaches the best. Every float operation
// is monotone in its non-negative terms, so a skipped row's cost is >= the
// bound >= the best, and the result is exactly the brute-force one: the first
// candidate (lowest global frame) of smallest C (NearestBruteForce, the plain
// loop over all rows with the same cost arithmetic).
#pragma once

#include <array>
#include <limits>
#include <vector>

#include "graph/feature_database.h"
#include "graph/motion_graph.h"

namespace mg::graph {

struct FeatureMatch {
  int frame = -1;                                     // global frame, -1 when there is no candidate
  float cost = std::numeric_limits<float>::infinity(); // C of that frame
};

class FeatureIndex {
 public:
  static constexpr int kSmallBlock = 16;
  static constexpr int kLargeBlock = 64;
  static constexpr int kLanes = 8;
  static constexpr int kStride = 32;   // stored floats per row (kFeatureDims padded)

  FeatureIndex() = default;
  explicit FeatureIndex(const FeatureDatabase& features);

  int size() const { return static_cast<int>(frames_.size()); }
  // Per-dimension squared weights of per-group weights.
  static std::array<float, kFeatureDims> SquaredWeights(const FeatureWeights& weights);

  // q: a normalised query (kFeatureDims floats, feature_database.h order).
  // Only candidates with C < bound are considered (frame -1 when none is).
  FeatureMatch Nearest(const float* q, const std::array<float, kFeatureDims>& w2,
                       float bound = std::numeric_limits<float>::infinity()) const;
  FeatureMatch NearestBruteForce(const float* q, const std::array<float, kFeatureDims>& w2,
                                 float bound = std::numeric_limits<float>::infinity()) const;
  // The normalised row of candidate i (0..size()-1) in feature_database.h order / its global frame.
  void CopyRow(int i, float* out) const;
  int frame(int i) const { return frames_[i]; }
  // C of candidate i, the index's arithmetic.
  float Cost(int i, const float* q, const std::array<float, kFeatureDims>& w2) const;

 private:
  struct Prepared {  // a query and its weights, permuted and padded like the rows
    alignas(32) float q[kStride];
    alignas(32) float w2[kStride];
  };
  Prepared Prepare(const float* q, const std::array<float, kFeatureDims>& w2) const;
  std::vector<float> rows_;      // candidates x kStride, normalised, permuted, zero padded
  std::vector<int> frames_;      // global frame of each row, ascending
  std::vector<float> small_lo_, small_hi_, large_lo_, large_hi_;  // blocks x kStride
};

// The cost C of a normalised row against a query, plain sequential sum (the
// controller's cost of carrying on; may differ from the index's in the last bits).
float FeatureCost(const float* row, const float* q, const std::array<float, kFeatureDims>& w2);

// What motion matching keeps per graph: the features and their index.
struct MatchingTables {
  FeatureDatabase features;
  FeatureIndex index;
};

}  // namespace mg::graph
