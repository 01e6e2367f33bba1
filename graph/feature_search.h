// Exact nearest-feature search over a FeatureDatabase's candidate frames, with
// Holden's (Motion-Matching demo) two-level AABB blocks.
//
// The candidates' normalised rows (feature_database.h, z = (raw - mean) / scale)
// are stored contiguously in global frame order. Consecutive runs of
// kSmallBlock rows get an axis-aligned bounding box (per dimension min / max),
// runs of kLargeBlock rows another. For a query q and per-dimension weights
// w_d^2 (from the per-group FeatureWeights) the cost of row r is
//   C(r) = sum_d w_d^2 (r_d - q_d)^2      (float, dimensions in order)
// and a box's lower bound is the same sum with |r_d - q_d| replaced by the
// distance from q_d to [lo_d, hi_d]. A block whose bound is >= the best cost
// found so far is skipped; inside a row the sum stops once it reaches the best.
// Every float operation is monotone, so a skipped row's cost is >= the bound >=
// the best, and the result is exactly the brute-force one: the first candidate
// (lowest global frame) of smallest C (NearestBruteForce, the plain reference).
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

  FeatureIndex() = default;
  explicit FeatureIndex(const FeatureDatabase& features);

  int size() const { return static_cast<int>(frames_.size()); }
  // Per-dimension squared weights of per-group weights.
  static std::array<float, kFeatureDims> SquaredWeights(const FeatureWeights& weights);

  // q: a normalised query (kFeatureDims floats).
  FeatureMatch Nearest(const float* q, const std::array<float, kFeatureDims>& w2) const;
  FeatureMatch NearestBruteForce(const float* q, const std::array<float, kFeatureDims>& w2) const;
  // C of one candidate row index (0..size()-1) / the global frame of a row.
  const float* row(int i) const { return rows_.data() + static_cast<size_t>(i) * kFeatureDims; }
  int frame(int i) const { return frames_[i]; }

 private:
  std::vector<float> rows_;      // candidates x kFeatureDims, normalised
  std::vector<int> frames_;      // global frame of each row, ascending
  std::vector<float> small_lo_, small_hi_, large_lo_, large_hi_;  // blocks x kFeatureDims
};

// The cost C of a normalised row against a query (reference arithmetic).
float FeatureCost(const float* row, const float* q, const std::array<float, kFeatureDims>& w2);

// What motion matching keeps per graph: the features and their index.
struct MatchingTables {
  FeatureDatabase features;
  FeatureIndex index;
};

}  // namespace mg::graph
