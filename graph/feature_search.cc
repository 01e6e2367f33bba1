#include "graph/feature_search.h"

#include <algorithm>
#include <memory>

namespace mg::graph {
namespace {

void Bounds(const std::vector<float>& rows, int begin, int end, float* lo, float* hi) {
  for (int d = 0; d < kFeatureDims; ++d) {
    lo[d] = std::numeric_limits<float>::infinity();
    hi[d] = -std::numeric_limits<float>::infinity();
  }
  for (int i = begin; i < end; ++i) {
    const float* r = rows.data() + static_cast<size_t>(i) * kFeatureDims;
    for (int d = 0; d < kFeatureDims; ++d) {
      lo[d] = std::min(lo[d], r[d]);
      hi[d] = std::max(hi[d], r[d]);
    }
  }
}

// Lower bound of C over a box, stopping once it reaches `best`.
inline float BoxBound(const float* lo, const float* hi, const float* q, const float* w2, float best) {
  float c = 0;
  for (int d = 0; d < kFeatureDims; ++d) {
    const float t = std::max(0.f, std::max(lo[d] - q[d], q[d] - hi[d]));
    c += w2[d] * (t * t);
    if (c >= best) break;
  }
  return c;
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
  rows_.resize(static_cast<size_t>(n) * kFeatureDims);
  for (int i = 0; i < n; ++i) fd.Normalize(fd.row(frames_[i]), rows_.data() + static_cast<size_t>(i) * kFeatureDims);
  const int ns = (n + kSmallBlock - 1) / kSmallBlock, nl = (n + kLargeBlock - 1) / kLargeBlock;
  small_lo_.resize(static_cast<size_t>(ns) * kFeatureDims);
  small_hi_.resize(small_lo_.size());
  large_lo_.resize(static_cast<size_t>(nl) * kFeatureDims);
  large_hi_.resize(large_lo_.size());
  for (int b = 0; b < ns; ++b)
    Bounds(rows_, b * kSmallBlock, std::min(n, (b + 1) * kSmallBlock), &small_lo_[b * kFeatureDims],
           &small_hi_[b * kFeatureDims]);
  for (int b = 0; b < nl; ++b)
    Bounds(rows_, b * kLargeBlock, std::min(n, (b + 1) * kLargeBlock), &large_lo_[b * kFeatureDims],
           &large_hi_[b * kFeatureDims]);
}

FeatureMatch FeatureIndex::NearestBruteForce(const float* q, const std::array<float, kFeatureDims>& w2) const {
  FeatureMatch best;
  for (int i = 0; i < size(); ++i) {
    const float c = FeatureCost(row(i), q, w2);
    if (c < best.cost) {
      best.cost = c;
      best.frame = frames_[i];
    }
  }
  return best;
}

FeatureMatch FeatureIndex::Nearest(const float* q, const std::array<float, kFeatureDims>& w2arr) const {
  const float* w2 = w2arr.data();
  const int n = size();
  float best = std::numeric_limits<float>::infinity();
  int best_i = -1;
  static_assert(kLargeBlock % kSmallBlock == 0);
  constexpr int kPer = kLargeBlock / kSmallBlock;
  const int nl = (n + kLargeBlock - 1) / kLargeBlock;
  for (int L = 0; L < nl; ++L) {
    if (BoxBound(&large_lo_[L * kFeatureDims], &large_hi_[L * kFeatureDims], q, w2, best) >= best) continue;
    const int s_end = std::min((n + kSmallBlock - 1) / kSmallBlock, (L + 1) * kPer);
    for (int s = L * kPer; s < s_end; ++s) {
      if (BoxBound(&small_lo_[s * kFeatureDims], &small_hi_[s * kFeatureDims], q, w2, best) >= best) continue;
      const int i_end = std::min(n, (s + 1) * kSmallBlock);
      for (int i = s * kSmallBlock; i < i_end; ++i) {
        const float* r = row(i);
        float c = 0;
        int d = 0;
        for (; d < kFeatureDims; ++d) {
          const float t = r[d] - q[d];
          c += w2[d] * (t * t);
          if (c >= best) break;
        }
        if (d == kFeatureDims && c < best) {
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
