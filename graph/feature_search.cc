#include "graph/feature_search.h"

#include <algorithm>
#include <memory>

namespace mg::graph {
namespace {

using Ix = FeatureIndex;
constexpr int kL = Ix::kLanes, kS = Ix::kStride;
static_assert(kS % kL == 0 && kS >= kFeatureDims);

// Stored dimension p holds feature dimension kPerm[p] (p < kFeatureDims): the
// trajectory first, then the travel velocity, the feet's velocities and positions
// (group extents from feature_database.h's GroupInfo).
const std::array<int, kFeatureDims> kPerm = [] {
  std::array<int, kFeatureDims> p{};
  int k = 0;
  for (int g : {kTrajectoryPosition, kTrajectoryFacing, kTravelVelocity, kFootVelocity, kFootPosition})
    for (int d = GroupInfo(g).begin; d < GroupInfo(g).begin + GroupInfo(g).size; ++d) p[k++] = d;
  return p;
}();

inline float Total(const float* s) {
  float t = 0;
  for (int l = 0; l < kL; ++l) t += s[l];
  return t;
}

// C of a stored row, stopping after a chunk once the partial total reaches `best`
// (the partial total is then returned; it is <= the full C and >= best).
inline float RowCost(const float* __restrict r, const float* __restrict q, const float* __restrict w2, float best) {
  float s[kL] = {};
  for (int c = 0; c < kS; c += kL) {
    for (int l = 0; l < kL; ++l) {
      const float t = r[c + l] - q[c + l];
      s[l] += w2[c + l] * (t * t);
    }
    if (c + kL < kS) {
      const float tot = Total(s);
      if (tot >= best) return tot;
    }
  }
  return Total(s);
}

// Lower bound of C over a box, same lanes and early stop.
inline float BoxBound(const float* __restrict lo, const float* __restrict hi, const float* __restrict q,
                      const float* __restrict w2, float best) {
  float s[kL] = {};
  for (int c = 0; c < kS; c += kL) {
    for (int l = 0; l < kL; ++l) {
      const float t = std::max(0.f, std::max(lo[c + l] - q[c + l], q[c + l] - hi[c + l]));
      s[l] += w2[c + l] * (t * t);
    }
    const float tot = Total(s);
    if (tot >= best) return tot;
  }
  return Total(s);
}

void Bounds(const std::vector<float>& rows, int begin, int end, float* lo, float* hi) {
  for (int d = 0; d < kS; ++d) {
    lo[d] = std::numeric_limits<float>::infinity();
    hi[d] = -std::numeric_limits<float>::infinity();
  }
  for (int i = begin; i < end; ++i) {
    const float* r = rows.data() + static_cast<size_t>(i) * kS;
    for (int d = 0; d < kS; ++d) {
      lo[d] = std::min(lo[d], r[d]);
      hi[d] = std::max(hi[d], r[d]);
    }
  }
}

}  // namespace

float FeatureCost(const float* row, const float* q, const std::array<float, kFeatureDims>& w2) {
  float c = 0;
  for (int d = 0; d < kFeatureDims; ++d) {
    const float t = row[d] - q[d];
    c += w2[d] * (t * t);
  }
  return c;
}

std::array<float, kFeatureDims> FeatureIndex::SquaredWeights(const FeatureWeights& weights) {
  std::array<float, kFeatureDims> w2{};
  for (int d = 0; d < kFeatureDims; ++d) {
    const double w = weights.w[GroupOfDim(d)];
    w2[d] = static_cast<float>(w * w);
  }
  return w2;
}

FeatureIndex::FeatureIndex(const FeatureDatabase& fd) {
  for (int g = 0; g < fd.num_frames; ++g)
    if (fd.candidate[g]) frames_.push_back(g);
  const int n = size();
  rows_.assign(static_cast<size_t>(n) * kS, 0.f);
  float z[kFeatureDims];
  for (int i = 0; i < n; ++i) {
    fd.Normalize(fd.row(frames_[i]), z);
    for (int p = 0; p < kFeatureDims; ++p) rows_[static_cast<size_t>(i) * kS + p] = z[kPerm[p]];
  }
  const int ns = (n + kSmallBlock - 1) / kSmallBlock, nl = (n + kLargeBlock - 1) / kLargeBlock;
  small_lo_.resize(static_cast<size_t>(ns) * kS);
  small_hi_.resize(small_lo_.size());
  large_lo_.resize(static_cast<size_t>(nl) * kS);
  large_hi_.resize(large_lo_.size());
  for (int b = 0; b < ns; ++b)
    Bounds(rows_, b * kSmallBlock, std::min(n, (b + 1) * kSmallBlock), &small_lo_[b * kS], &small_hi_[b * kS]);
  for (int b = 0; b < nl; ++b)
    Bounds(rows_, b * kLargeBlock, std::min(n, (b + 1) * kLargeBlock), &large_lo_[b * kS], &large_hi_[b * kS]);
}

FeatureIndex::Prepared FeatureIndex::Prepare(const float* q, const std::array<float, kFeatureDims>& w2) const {
  Prepared p;
  std::fill(p.q, p.q + kS, 0.f);
  std::fill(p.w2, p.w2 + kS, 0.f);
  for (int d = 0; d < kFeatureDims; ++d) {
    p.q[d] = q[kPerm[d]];
    p.w2[d] = w2[kPerm[d]];
  }
  return p;
}

void FeatureIndex::CopyRow(int i, float* out) const {
  for (int p = 0; p < kFeatureDims; ++p) out[kPerm[p]] = rows_[static_cast<size_t>(i) * kS + p];
}

float FeatureIndex::Cost(int i, const float* q, const std::array<float, kFeatureDims>& w2) const {
  const Prepared p = Prepare(q, w2);
  return RowCost(rows_.data() + static_cast<size_t>(i) * kS, p.q, p.w2, std::numeric_limits<float>::infinity());
}

FeatureMatch FeatureIndex::NearestBruteForce(const float* q, const std::array<float, kFeatureDims>& w2, float bound) const {
  const Prepared p = Prepare(q, w2);
  FeatureMatch best;
  best.cost = bound;
  for (int i = 0; i < size(); ++i) {
    const float c = RowCost(rows_.data() + static_cast<size_t>(i) * kS, p.q, p.w2, std::numeric_limits<float>::infinity());
    if (c < best.cost) {
      best.cost = c;
      best.frame = frames_[i];
    }
  }
  if (best.frame < 0) best.cost = std::numeric_limits<float>::infinity();
  return best;
}

FeatureMatch FeatureIndex::Nearest(const float* qin, const std::array<float, kFeatureDims>& w2in, float bound) const {
  const Prepared p = Prepare(qin, w2in);
  const float* q = p.q;
  const float* w2 = p.w2;
  const int n = size();
  float best = bound;
  int best_i = -1;
  static_assert(kLargeBlock % kSmallBlock == 0);
  constexpr int kPer = kLargeBlock / kSmallBlock;
  const int nl = (n + kLargeBlock - 1) / kLargeBlock, ns = (n + kSmallBlock - 1) / kSmallBlock;
  for (int L = 0; L < nl; ++L) {
    if (BoxBound(&large_lo_[L * kS], &large_hi_[L * kS], q, w2, best) >= best) continue;
    const int s_end = std::min(ns, (L + 1) * kPer);
    for (int s = L * kPer; s < s_end; ++s) {
      if (BoxBound(&small_lo_[s * kS], &small_hi_[s * kS], q, w2, best) >= best) continue;
      const int i_end = std::min(n, (s + 1) * kSmallBlock);
      for (int i = s * kSmallBlock; i < i_end; ++i) {
        const float c = RowCost(rows_.data() + static_cast<size_t>(i) * kS, q, w2, best);
        if (c < best) {
          best = c;
          best_i = i;
        }
      }
    }
  }
  FeatureMatch m;
  if (best_i >= 0) {
    m.frame = frames_[best_i];
    m.cost = best;
  }
  return m;
}

}  // namespace mg::graph

namespace mg::graph {

const MatchingTables* MotionGraph::matching(std::string* error) const {
  std::call_once(matching_once_, [this] {
    auto fd = BuildFeatureDatabase(*database_);
    if (!fd.ok()) {
      matching_error_ = fd.error().message;
      return;
    }
    auto t = std::make_unique<MatchingTables>();
    t->features = std::move(fd).value();
    t->index = FeatureIndex(t->features);
    matching_ = std::move(t);
  });
  if (!matching_ && error) *error = matching_error_;
  return matching_.get();
}

void MotionGraph::InstallMatching(std::unique_ptr<const MatchingTables> tables) const {
  std::call_once(matching_once_, [&] { matching_ = std::move(tables); });
}

}  // namespace mg::graph
