// Exact nearest-feature search over a FeatureDatabase's candidate frames.
//
// Reference arithmetic. The candidates' normalised rows (feature_database.h,
// z = (raw - mean) / scale) are stored contiguously in global frame order, their
// dimensions permuted (trajectory first) and padded to kStride floats. For a query q
// and per-dimension weights w_d^2 (from the per-group FeatureWeights) the cost of
// row r is
//   C(r) = sum_d w_d^2 (r_d - q_d)^2      (float, dimensions in order)
// summed in kLanes partial sums (lane l takes the stored dimensions l, l + 8, ...;
// the lanes are then added in order). The answer is the first candidate (lowest
// global frame) of smallest C below the bound: NearestBruteForce, the plain loop
// over all rows with this arithmetic, defines it.
//
// Fast path (Nearest). At build time each feature group's normalised dimensions
// get an orthonormal PCA rotation (eigenvectors of the group's covariance over
// the candidates, double precision). Per-group weights commute with a rotation
// inside the group, so the weighted distance is the same in the rotated space;
// the 27 rotated dimensions are ordered by default weight^2 x variance, largest
// first, so a partial sum over the first few carries most of the distance. The
// rotated rows are stored in packs of kPack rows, dimension-major (structure of
// arrays: one dimension of 8 rows is one SIMD vector), with an axis-aligned box
// per kBoxRows rows. A query is rotated the same way; a box or a pack whose
// partial sums all reach the pruning threshold T(best) is skipped (a pack is
// checked every few dimensions), and every row that survives the whole rotated
// sum gets its reference cost C, which alone decides the answer. T is the best
// reference cost so far inflated by a proven margin for float rounding (the
// rotation, the rounding of rotated rows and queries, the summation orders:
// PruneThreshold in feature_search.cc), so a skipped row's C is >= best and the
// result equals NearestBruteForce's bit for bit, frame and cost. Weights that are
// not constant within a group use each group's smallest (a lower bound); a query
// or weights not finite, or negative weights, take the brute force.
#pragma once

#include <array>
#include <limits>
#include <memory>
#include <vector>

#include "graph/feature_database.h"
#include "graph/motion_graph.h"

namespace mg::graph {

struct FeatureMatch {
  int frame = -1;                                     // global frame, -1 when there is no candidate
  float cost = std::numeric_limits<float>::infinity(); // C of that frame
};

// The instruction set of Nearest's pack kernel (feature_search.cc). Every kernel
// gives the same answer (the kernel only prunes); kAuto takes the widest the CPU
// runs (kAvx2 with FMA, else kSse on x86-64, else kPortable); an unsupported one
// is replaced by kAuto's choice.
enum class SearchKernel { kAuto, kPortable, kSse, kAvx2 };

class FeatureIndex {
 public:
  static constexpr int kLanes = 8;
  static constexpr int kStride = 32;   // stored floats per row (kFeatureDims padded)
  static constexpr int kPack = 8;      // rows per structure-of-arrays pack (rotated space)
  static constexpr int kBoxRows = 16;  // rows per bounding box (rotated space)

  FeatureIndex() = default;
  explicit FeatureIndex(const FeatureDatabase& features, SearchKernel kernel = SearchKernel::kAuto);
  // Whether this build and CPU run `kernel` (kAuto and kPortable always).
  static bool Supported(SearchKernel kernel);
  SearchKernel kernel() const { return kernel_; }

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
  void Rotate(const float* z, float* y) const;  // feature_database.h order -> rotated order
  using ScanFn = void (*)(const float* lo, const float* hi, int packs, const float* y, const float* m, float t,
                          int* mask, float* sum);
  SearchKernel kernel_ = SearchKernel::kPortable;
  ScanFn scan_rows_ = nullptr, scan_boxes_ = nullptr;
  std::vector<float> rows_;      // candidates x kStride, normalised, permuted, zero padded
  std::vector<int> frames_;      // global frame of each row, ascending
  // Rotated space: rotated dimension o = sum_d rot_[o][d] z_d over the dimensions d of
  // group rot_group_[o] (feature_database.h order); o ordered by default weight^2 x variance.
  std::array<std::array<double, kFeatureDims>, kFeatureDims> rot_{};
  std::array<int, kFeatureDims> rot_group_{};
  std::vector<float> packs_;     // packs x kFeatureDims x kPack (dimension-major), zero padded
  std::vector<float> box_lo_, box_hi_;  // packs of kPack boxes x kFeatureDims x kPack (dimension-major)
  double max_norm_ = 0;          // largest Euclidean norm of a rotated row (for the margin)
};

// The cost C of a normalised row against a query, plain sequential sum (the
// controller's cost of carrying on; may differ from the index's in the last bits).
float FeatureCost(const float* row, const float* q, const std::array<float, kFeatureDims>& w2);

// What motion matching keeps per graph (in its serving bundle, serving_graph.h):
// the features and their index.
struct MatchingTables {
  FeatureDatabase features;
  FeatureIndex index;
};

// The tables of a database: its features (BuildFeatureDatabase, whose errors
// these are: kFailedPrecondition when it cannot be matched) and their index.
Result<std::shared_ptr<const MatchingTables>> BuildMatchingTables(const MotionDatabase& db);
// The tables of given features (a graph file's stored ones): their index built.
std::shared_ptr<const MatchingTables> MatchingTablesOf(FeatureDatabase features);

}  // namespace mg::graph
