#include "graph/feature_search.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>

#include <Eigen/Eigenvalues>
#if defined(__x86_64__)
#include <immintrin.h>
#endif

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

// C of a stored row: the reference arithmetic (lane l sums the stored dimensions
// l, l + kL, ... in order, then the lanes are added in order).
inline float RowCost(const float* __restrict r, const float* __restrict q, const float* __restrict w2) {
  float s[kL] = {};
  for (int c = 0; c < kS; c += kL) {
    for (int l = 0; l < kL; ++l) {
      const float t = r[c + l] - q[c + l];
      s[l] += w2[c + l] * (t * t);
    }
  }
  return Total(s);
}

constexpr int kD = kFeatureDims, kP = Ix::kPack;
static_assert(Ix::kBoxRows % kP == 0);
// After how many rotated dimensions a pack or a box checks whether it can stop.
constexpr int kChecks[] = {3, 6, 9, 12, 16, 20, kD};

// The pruning threshold: a rotated partial sum K >= T proves C >= best.
//   Rounding: the rotated rows and the query are y = R z + e with |e| <= u |y|
//   (u = 2^-24, float storage; the double rotation adds ~1e-15 |z|), R is
//   orthonormal to ~1e-13, and every float sum of non-negative products here
//   (the kernel's, the boxes', the reference C's) is within gamma = 1e-5 of its
//   real value (<= 31 roundings of relative u each: 1.9e-6), plus an absolute
//   a = 2^-120 for subnormal terms (whose rounding is absolute, <= 2^-149 each).
//   With m_g the per-group weights the kernel uses (<= the dimensions' own) and
//   S the real weighted distance of z_r and q (the stored floats):
//     sqrt((K - a) / (1 + gamma)) <= |M^1/2 (y_r - y_q)| <= (1 + gamma) sqrt(S) + E,
//     E = sqrt(max m_g) 2^-21 (|y_r|max + |q|)   (8u: generous),
//   and C >= (1 - gamma) S - a. So C >= best once
//     K >= T = (1 + gamma) ((1 + gamma) sqrt((best + a) / (1 - gamma)) + E)^2 + a,
//   computed in double and rounded up to a float.
float PruneThreshold(float best, double e) {
  constexpr double g = 1e-5, a = 0x1p-120;
  const double r = (1 + g) * std::sqrt((static_cast<double>(best) + a) / (1 - g)) + e;
  const double t = (1 + g) * r * r + a;
  float f = static_cast<float>(t);
  if (static_cast<double>(f) < t) f = std::nextafter(f, std::numeric_limits<float>::infinity());
  return f;
}

// The pack kernel: for packs [0, np) of `lo` (kP rows each, dimension-major),
// mask[k] = the lanes of pack k whose whole rotated sum against query y, weights m,
// stays below t (0 when the pack stopped early), sum[k * kP + l] their sums. A
// pack stops at a check once every lane has reached t. With kBox, a pack holds kP
// boxes (lo and hi, same layout) and a lane's sum is its box's lower bound: the
// distance from y to [lo, hi] per dimension. One version per instruction set,
// chosen once at run time (the arithmetic only prunes: any version gives the same
// answer).
template <bool kBox>
void ScanPortable(const float* lo, const float* hi, int np, const float* y, const float* m, float t, int* mask,
                  float* sum) {
  for (int k = 0; k < np; ++k, lo += kD * kP, hi += kD * kP) {
    float acc[kP] = {};
    int d = 0, below = 1;
    for (const int stop : kChecks) {
      for (; d < stop; ++d)
        for (int l = 0; l < kP; ++l) {
          const float v = kBox ? std::max(0.f, std::max(lo[d * kP + l] - y[d], y[d] - hi[d * kP + l]))
                               : lo[d * kP + l] - y[d];
          acc[l] += m[d] * (v * v);
        }
      below = 0;
      for (int l = 0; l < kP; ++l) below |= (acc[l] < t) << l;
      if (!below) break;
    }
    mask[k] = below;
    for (int l = 0; l < kP; ++l) sum[k * kP + l] = acc[l];
  }
}

#if defined(__x86_64__)
static_assert(kP == 8);
// x86-64 baseline: SSE, a pack in two registers.
template <bool kBox>
void ScanSse(const float* lo, const float* hi, int np, const float* y, const float* m, float t, int* mask,
             float* sum) {
  const __m128 tt = _mm_set1_ps(t), zero = _mm_setzero_ps();
  for (int k = 0; k < np; ++k, lo += kD * kP, hi += kD * kP) {
    __m128 a0 = zero, a1 = zero;
    int d = 0, below = 0;
    for (const int stop : kChecks) {
      for (; d < stop; ++d) {
        const __m128 yd = _mm_set1_ps(y[d]), md = _mm_set1_ps(m[d]);
        __m128 v0 = _mm_sub_ps(_mm_loadu_ps(lo + d * kP), yd), v1 = _mm_sub_ps(_mm_loadu_ps(lo + d * kP + 4), yd);
        if constexpr (kBox) {
          v0 = _mm_max_ps(zero, _mm_max_ps(v0, _mm_sub_ps(yd, _mm_loadu_ps(hi + d * kP))));
          v1 = _mm_max_ps(zero, _mm_max_ps(v1, _mm_sub_ps(yd, _mm_loadu_ps(hi + d * kP + 4))));
        }
        a0 = _mm_add_ps(a0, _mm_mul_ps(md, _mm_mul_ps(v0, v0)));
        a1 = _mm_add_ps(a1, _mm_mul_ps(md, _mm_mul_ps(v1, v1)));
      }
      below = _mm_movemask_ps(_mm_cmplt_ps(a0, tt)) | _mm_movemask_ps(_mm_cmplt_ps(a1, tt)) << 4;
      if (!below) break;
    }
    mask[k] = below;
    _mm_storeu_ps(sum + k * kP, a0);
    _mm_storeu_ps(sum + k * kP + 4, a1);
  }
}

// AVX2 + FMA (x86-64-v3), a pack in one register.
template <bool kBox>
__attribute__((target("avx2,fma"))) void ScanAvx2(const float* lo, const float* hi, int np, const float* y,
                                                  const float* m, float t, int* mask, float* sum) {
  const __m256 tt = _mm256_set1_ps(t), zero = _mm256_setzero_ps();
  for (int k = 0; k < np; ++k, lo += kD * kP, hi += kD * kP) {
    __m256 a = zero;
    int d = 0, below = 0;
    for (const int stop : kChecks) {
      for (; d < stop; ++d) {
        const __m256 yd = _mm256_set1_ps(y[d]);
        __m256 v = _mm256_sub_ps(_mm256_loadu_ps(lo + d * kP), yd);
        if constexpr (kBox) v = _mm256_max_ps(zero, _mm256_max_ps(v, _mm256_sub_ps(yd, _mm256_loadu_ps(hi + d * kP))));
        a = _mm256_fmadd_ps(_mm256_set1_ps(m[d]), _mm256_mul_ps(v, v), a);
      }
      below = _mm256_movemask_ps(_mm256_cmp_ps(a, tt, _CMP_LT_OQ));
      if (!below) break;
    }
    mask[k] = below;
    _mm256_storeu_ps(sum + k * kP, a);
  }
}
#endif

bool CpuHasAvx2() {
#if defined(__x86_64__)
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  return false;
#endif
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

bool FeatureIndex::Supported(SearchKernel k) {
#if defined(__x86_64__)
  if (k == SearchKernel::kSse) return true;
#endif
  if (k == SearchKernel::kAvx2) return CpuHasAvx2();
  return k == SearchKernel::kAuto || k == SearchKernel::kPortable;
}

FeatureIndex::FeatureIndex(const FeatureDatabase& fd, SearchKernel kernel) {
  if (kernel == SearchKernel::kAuto || !Supported(kernel)) {
    kernel = SearchKernel::kPortable;
    if (Supported(SearchKernel::kSse)) kernel = SearchKernel::kSse;
    if (Supported(SearchKernel::kAvx2)) kernel = SearchKernel::kAvx2;
  }
  kernel_ = kernel;
  scan_rows_ = ScanPortable<false>;
  scan_boxes_ = ScanPortable<true>;
#if defined(__x86_64__)
  if (kernel == SearchKernel::kSse) {
    scan_rows_ = ScanSse<false>;
    scan_boxes_ = ScanSse<true>;
  } else if (kernel == SearchKernel::kAvx2) {
    scan_rows_ = ScanAvx2<false>;
    scan_boxes_ = ScanAvx2<true>;
  }
#endif
  for (int g = 0; g < fd.num_frames; ++g)
    if (fd.candidate[g]) frames_.push_back(g);
  const int n = size();
  rows_.assign(static_cast<size_t>(n) * kS, 0.f);
  std::vector<float> zs(static_cast<size_t>(n) * kD);  // normalised rows, feature_database.h order
  for (int i = 0; i < n; ++i) {
    float* z = &zs[static_cast<size_t>(i) * kD];
    fd.Normalize(fd.row(frames_[i]), z);
    for (int p = 0; p < kFeatureDims; ++p) rows_[static_cast<size_t>(i) * kS + p] = z[kPerm[p]];
  }
  if (n == 0) return;
  // Per-group PCA of the normalised rows (double precision).
  struct Axis {
    double score;
    int group, k;
  };
  std::vector<Axis> axes;
  std::array<Eigen::MatrixXd, kNumFeatureGroups> vecs;
  for (int g = 0; g < kNumFeatureGroups; ++g) {
    const int b0 = GroupInfo(g).begin, sz = GroupInfo(g).size;
    Eigen::VectorXd mean = Eigen::VectorXd::Zero(sz);
    Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(sz, sz);
    Eigen::VectorXd x(sz);
    for (int i = 0; i < n; ++i) {
      for (int d = 0; d < sz; ++d) x[d] = zs[static_cast<size_t>(i) * kD + b0 + d];
      mean += x;
      cov.noalias() += x * x.transpose();
    }
    mean /= n;
    cov = cov / n - mean * mean.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(cov);
    vecs[g] = es.eigenvectors();
    const double w = fd.default_weights.w[g];
    for (int k = 0; k < sz; ++k) axes.push_back({w * w * std::max(0.0, es.eigenvalues()[k]), g, k});
  }
  std::stable_sort(axes.begin(), axes.end(), [](const Axis& a, const Axis& b) { return a.score > b.score; });
  for (int o = 0; o < kD; ++o) {
    const int g = axes[o].group;
    rot_group_[o] = g;
    for (int d = 0; d < GroupInfo(g).size; ++d) rot_[o][GroupInfo(g).begin + d] = vecs[g](d, axes[o].k);
  }
  const int np = (n + kP - 1) / kP, nb = (n + kBoxRows - 1) / kBoxRows;
  packs_.assign(static_cast<size_t>(np) * kD * kP, 0.f);
  const int nbp = (nb + kP - 1) / kP;  // packs of boxes; padding boxes are empty (lo > hi: bound inf)
  box_lo_.assign(static_cast<size_t>(nbp) * kD * kP, std::numeric_limits<float>::infinity());
  box_hi_.assign(box_lo_.size(), -std::numeric_limits<float>::infinity());
  float y[kD];
  for (int i = 0; i < n; ++i) {
    Rotate(&zs[static_cast<size_t>(i) * kD], y);
    double norm2 = 0;
    for (int o = 0; o < kD; ++o) {
      packs_[(static_cast<size_t>(i / kP) * kD + o) * kP + i % kP] = y[o];
      const int b = i / kBoxRows;
      float& lo = box_lo_[(static_cast<size_t>(b / kP) * kD + o) * kP + b % kP];
      float& hi = box_hi_[(static_cast<size_t>(b / kP) * kD + o) * kP + b % kP];
      lo = std::min(lo, y[o]);
      hi = std::max(hi, y[o]);
      norm2 += static_cast<double>(y[o]) * y[o];
    }
    max_norm_ = std::max(max_norm_, std::sqrt(norm2) * (1 + 1e-6));
  }
}

void FeatureIndex::Rotate(const float* z, float* y) const {
  for (int o = 0; o < kD; ++o) {
    const FeatureGroupInfo& gi = GroupInfo(rot_group_[o]);
    double s = 0;
    for (int d = gi.begin; d < gi.begin + gi.size; ++d) s += rot_[o][d] * z[d];
    y[o] = static_cast<float>(s);
  }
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
  return RowCost(rows_.data() + static_cast<size_t>(i) * kS, p.q, p.w2);
}

FeatureMatch FeatureIndex::NearestBruteForce(const float* q, const std::array<float, kFeatureDims>& w2, float bound) const {
  const Prepared p = Prepare(q, w2);
  FeatureMatch best;
  best.cost = bound;
  for (int i = 0; i < size(); ++i) {
    const float c = RowCost(rows_.data() + static_cast<size_t>(i) * kS, p.q, p.w2);
    if (c < best.cost) {
      best.cost = c;
      best.frame = frames_[i];
    }
  }
  if (best.frame < 0) best.cost = std::numeric_limits<float>::infinity();
  return best;
}

FeatureMatch FeatureIndex::Nearest(const float* q, const std::array<float, kFeatureDims>& w2, float bound) const {
  // Per rotated dimension, the group's smallest weight; non-finite input: the reference.
  double qn2 = 0, mmax = 0;
  std::array<float, kNumFeatureGroups> mg{};
  for (int g = 0; g < kNumFeatureGroups; ++g) {
    mg[g] = std::numeric_limits<float>::infinity();
    for (int d = GroupInfo(g).begin; d < GroupInfo(g).begin + GroupInfo(g).size; ++d) mg[g] = std::min(mg[g], w2[d]);
    mmax = std::max(mmax, static_cast<double>(mg[g]));
  }
  for (int d = 0; d < kFeatureDims; ++d) {
    if (!std::isfinite(q[d]) || !std::isfinite(w2[d]) || w2[d] < 0) return NearestBruteForce(q, w2, bound);
    qn2 += static_cast<double>(q[d]) * q[d];
  }
  const Prepared p = Prepare(q, w2);
  alignas(32) float y[kD], m[kD];
  Rotate(q, y);
  for (int o = 0; o < kD; ++o) m[o] = mg[rot_group_[o]];
  const double e = std::sqrt(mmax) * std::ldexp(1.0, -21) * (max_norm_ + std::sqrt(qn2));
  const int n = size();
  float best = bound, t = PruneThreshold(best, e);
  int best_i = -1;
  constexpr int kPacksPerBox = kBoxRows / kP;
  int bmask, mask[kPacksPerBox];
  float bsum[kP], sum[kBoxRows];
  const int np = (n + kP - 1) / kP, nbp = static_cast<int>(box_lo_.size() / (kD * kP));
  for (int bp = 0; bp < nbp; ++bp) {
    const size_t off = static_cast<size_t>(bp) * kD * kP;
    scan_boxes_(&box_lo_[off], &box_hi_[off], 1, y, m, t, &bmask, bsum);
    for (; bmask; bmask &= bmask - 1) {
      const int bl = __builtin_ctz(bmask);
      if (!(bsum[bl] < t)) continue;  // the threshold dropped since
      const int p0 = (bp * kP + bl) * kPacksPerBox, cnt = std::min(np, p0 + kPacksPerBox) - p0;
      const float* packs = &packs_[static_cast<size_t>(p0) * kD * kP];
      scan_rows_(packs, packs, cnt, y, m, t, mask, sum);
      for (int k = 0; k < cnt; ++k) {
        for (int bits = mask[k]; bits; bits &= bits - 1) {
          const int l = __builtin_ctz(bits), i = (p0 + k) * kP + l;
          // A survivor (the threshold may have dropped since the scan): its reference cost decides.
          if (i >= n || !(sum[k * kP + l] < t)) continue;
          const float c = RowCost(rows_.data() + static_cast<size_t>(i) * kS, p.q, p.w2);
          if (c < best) {
            best = c;
            best_i = i;
            t = PruneThreshold(best, e);
          }
        }
      }
    }
  }
  FeatureMatch r;
  if (best_i >= 0) {
    r.frame = frames_[best_i];
    r.cost = best;
  }
  return r;
}

}  // namespace mg::graph

namespace mg::graph {

Result<std::shared_ptr<const MatchingTables>> BuildMatchingTables(const MotionDatabase& db) {
  auto fd = BuildFeatureDatabase(db);
  if (!fd.ok()) return fd.error();
  return MatchingTablesOf(std::move(fd).value());
}

std::shared_ptr<const MatchingTables> MatchingTablesOf(FeatureDatabase features) {
  auto t = std::make_shared<MatchingTables>();
  t->features = std::move(features);
  t->index = FeatureIndex(t->features);
  return t;
}

}  // namespace mg::graph
