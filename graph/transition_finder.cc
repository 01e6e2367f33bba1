#include "graph/transition_finder.h"

#include <Eigen/Eigenvalues>
#include <flann/flann.hpp>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cmath>
#include <iterator>
#include <limits>
#include <new>
#include <type_traits>
#include <unordered_map>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/format.h"
#include "graph/blend_window.h"
#include "graph/distance_kernel.h"
#include "graph/parallel.h"
#include "graph/relative_threshold.h"
#include "graph/window_distance.h"

namespace mg::graph {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr int kTileRows = 128;  // measured: 128 rows ~7 % faster than 64 (less halo), 256 no better

using Minimum = TransitionMinimum;

// Everything both modes share.
struct Context {
  const MotionDatabase* db = nullptr;
  const TransitionFinderParams* params = nullptr;
  PoseCloud cloud;
  int n = 0, k = 1, exclude = 1;
  double length = 1;
  float cap_d = kInf;  // collect minima with D below this (squared, body lengths: DistanceKernel)

  bool Trivial(int a, int b) const {
    return cloud.frame_clip[a] == cloud.frame_clip[b] && std::abs(a - b) < exclude;
  }
  // Neighbour (a2, b2) of (a, b) belongs to the same clip pair and the matrix.
  bool SameBlock(int a, int b, int a2, int b2) const {
    return a2 >= 0 && b2 >= 0 && a2 < n && b2 < n && cloud.frame_clip[a2] == cloud.frame_clip[a] &&
           cloud.frame_clip[b2] == cloud.frame_clip[b];
  }
  // D(a, b) in double (the closed form), in the kernel's unit (body lengths^2).
  double Exact(int a, int b) const {
    auto e = ClosedFormWindowDistance(cloud, a, b, k);
    return e.ok() ? e.value() / (length * length) : kInf;
  }
  // Whether neighbour (a2, b2) of float value v beats entry (a, b) of float value d (the
  // header's order): by the float values when they differ by more than kFloatTieD, else
  // by the double closed form (*exact_d caches D(a, b) there, NaN until needed), equal
  // ones (within kExactTieD) by position: the neighbour wins when it comes first.
  bool Beats(int a, int b, float d, int a2, int b2, float v, double* exact_d) const {
    if (v < d - kFloatTieD) return true;
    if (!(v <= d + kFloatTieD)) return false;  // clearly larger, or undefined (+inf)
    if (std::isnan(*exact_d)) *exact_d = Exact(a, b);
    const double e = Exact(a2, b2);
    if (std::abs(e - *exact_d) <= kExactTieD) return a2 < a || (a2 == a && b2 < b);
    return e < *exact_d;
  }
  // The local-minimum test of the header; value(a2, b2) gives a neighbour's float D.
  template <class Value>
  bool IsLocalMin(int a, int b, float d, const Value& value) const {
    double exact_d = std::numeric_limits<double>::quiet_NaN();
    for (int da = -1; da <= 1; ++da)
      for (int dbb = -1; dbb <= 1; ++dbb) {
        if (da == 0 && dbb == 0) continue;
        const int a2 = a + da, b2 = b + dbb;
        if (!SameBlock(a, b, a2, b2)) continue;
        if (Beats(a, b, d, a2, b2, value(a2, b2), &exact_d)) return false;
      }
    return true;
  }
};

// ---------------------------------------------------------------- dense mode

struct DenseWorker {
  DistanceKernel::Workspace ws;
  std::vector<float> buffer;
  std::vector<float> image;  // squared distances, min-pooled
};

struct ImageMap {
  int side = 0;
  std::vector<int> pixel;        // pixel of each global frame
  std::vector<int> first_frame;  // first frame of each pixel, size side + 1
};

ImageMap MakeImageMap(int n, int image_size) {
  ImageMap m;
  if (image_size <= 0 || n <= 0) return m;
  m.side = std::min(image_size, n);
  m.pixel.resize(n);
  m.first_frame.assign(m.side + 1, n);
  for (int g = n - 1; g >= 0; --g) {
    m.pixel[g] = static_cast<int>(static_cast<long long>(g) * m.side / n);
    m.first_frame[m.pixel[g]] = g;
  }
  return m;
}

// Whether none of p[0..15] is below cap (NaN and +inf are not), branch-free so that it
// vectorises.
bool NoneBelow16(const float* p, float cap) {
  int below = 0;
  for (int i = 0; i < 16; ++i) below |= p[i] < cap;
  return below == 0;
}

// Bit i set when entry p[i] (i < 16) may be a local minimum by its row alone: below
// cap and no neighbour p[i - 1], p[i + 1] clearly smaller (by kFloatTieD, as Beats
// compares). Reads p[-1] .. p[16]; branch-free. It ignores clip boundaries, which is
// exact for windows of k >= 2 frames: the window before a clip's first is not valid
// (+inf), and a clip's last window start is not valid itself.
uint32_t RowCandidates16(const float* p, float cap) {
#if defined(__SSE2__)
  const __m128 c = _mm_set1_ps(cap), tie = _mm_set1_ps(kFloatTieD);
  uint32_t bits = 0;
  for (int q = 0; q < 16; q += 4) {
    const __m128 d = _mm_loadu_ps(p + q), lower = _mm_sub_ps(d, tie);
    const __m128 left = _mm_cmplt_ps(_mm_loadu_ps(p + q - 1), lower);
    const __m128 right = _mm_cmplt_ps(_mm_loadu_ps(p + q + 1), lower);
    const __m128 keep = _mm_andnot_ps(_mm_or_ps(left, right), _mm_cmplt_ps(d, c));
    bits |= static_cast<uint32_t>(_mm_movemask_ps(keep)) << q;
  }
  return bits;
#else
  uint32_t bits = 0;
  for (int i = 0; i < 16; ++i) {
    const float lower = p[i] - kFloatTieD;
    bits |= static_cast<uint32_t>(p[i] < cap && !(p[i - 1] < lower) && !(p[i + 1] < lower)) << i;
  }
  return bits;
#endif
}

// One tile: canonical rows [r0, r1), i.e. entries (a, b) with a in the tile and b > a.
void RunDenseTile(const Context& ctx, const DistanceKernel& kernel, const ImageMap& im, int r0, int r1,
                  DenseWorker* w, std::vector<Minimum>* out, long long* pairs) {
  const int n = ctx.n;
  const int rows_lo = std::max(r0 - 1, 0), rows_hi = std::min(r1 + 1, n);
  const int cols_lo = r0;
  const std::ptrdiff_t stride = n - cols_lo;
  w->buffer.resize(static_cast<size_t>(rows_hi - rows_lo) * stride);
  kernel.ComputeBlock(rows_lo, rows_hi, cols_lo, n, w->buffer.data(), stride, &w->ws);
  *pairs += static_cast<long long>(rows_hi - rows_lo) * stride;
  const float* buf = w->buffer.data();
  auto value = [&](int a2, int b2) { return buf[(a2 - rows_lo) * stride + (b2 - cols_lo)]; };
  for (int a = r0; a < r1; ++a) {
    if (!kernel.valid(a)) continue;
    const float* row = buf + (a - rows_lo) * stride - cols_lo;
    if (im.side > 0) {
      float* img_row = w->image.data() + static_cast<size_t>(im.pixel[a]) * im.side;
      for (int q = im.pixel[a]; q < im.side; ++q) {
        const int lo = std::max(a, im.first_frame[q]), hi = im.first_frame[q + 1];
        if (hi <= lo) continue;
        const float mn = Eigen::Map<const Eigen::ArrayXf>(row + lo, hi - lo).minCoeff();
        img_row[q] = std::min(img_row[q], mn);
      }
    }
    const int* clip = ctx.cloud.frame_clip.data();
    int b = a + 1;
    // Most of the matrix lies above the cap, and of the rest most entries have a
    // smaller row neighbour: 16 entries at a time, the survivors to the full test.
    if (ctx.k >= 2)
      for (; b + 17 <= n; b += 16)
        for (uint32_t bits = RowCandidates16(row + b, ctx.cap_d); bits != 0; bits &= bits - 1) {
          const int e = b + __builtin_ctz(bits);
          if (!ctx.Trivial(a, e) && ctx.IsLocalMin(a, e, row[e], value)) out->push_back({a, e, row[e]});
        }
    for (; b < n; ++b) {
      // Most of the matrix lies above the cap: skip such runs 16 entries at a time.
      if (b + 16 <= n && NoneBelow16(row + b, ctx.cap_d)) {
        b += 15;
        continue;
      }
      const float d = row[b];
      if (!(d < ctx.cap_d)) continue;
      // Cheap same-row rejection (a neighbour clearly smaller) before the full test.
      if (clip[b - 1] == clip[b] && row[b - 1] < d - kFloatTieD) continue;
      if (b + 1 < n && clip[b + 1] == clip[b] && row[b + 1] < d - kFloatTieD) continue;
      if (ctx.Trivial(a, b)) continue;
      if (ctx.IsLocalMin(a, b, d, value)) out->push_back({a, b, d});
    }
  }
}

Status RunDense(const Context& ctx, const DistanceKernel& kernel, const MinimaShard& shard,
                const std::function<void(double)>& progress, const std::atomic<bool>* cancel,
                std::vector<Minimum>* minima, DistanceImage* image, long long* pairs_evaluated) {
  const int n = ctx.n;
  // This shard's tiles: t = shard.index, index + count, ... (interleaved, so every
  // shard gets about the same share of the triangle).
  const int all_tiles = (n + kTileRows - 1) / kTileRows;
  const int num_tiles = all_tiles > shard.index ? (all_tiles - shard.index + shard.count - 1) / shard.count : 0;
  auto tile_of = [&](int i) { return shard.index + i * shard.count; };
  const ImageMap im = MakeImageMap(n, ctx.params->image_size);
  std::vector<std::vector<Minimum>> tile_minima(num_tiles);
  const int num_threads = std::max(1, std::min(ctx.params->num_threads, std::max(num_tiles, 1)));
  std::vector<DenseWorker> workers(num_threads);
  for (auto& w : workers) w.image.assign(static_cast<size_t>(im.side) * im.side, kInf);
  std::vector<long long> worker_pairs(num_threads, 0);
  std::atomic<long long> work_done{0};
  std::atomic<bool> stopped{false};
  double total_work = 0;
  for (int i = 0; i < num_tiles; ++i)
    for (int a = tile_of(i) * kTileRows, e = std::min(n, a + kTileRows); a < e; ++a) total_work += n - a;
  total_work = std::max(total_work, 1.0);
  ParallelFor(num_threads, num_tiles, 1, [&](const ParallelChunk& chunk) {
    for (size_t t = chunk.begin; t < chunk.end; ++t) {
      if (cancel && cancel->load()) stopped = true;
      if (stopped.load()) return;
      const int r0 = tile_of(static_cast<int>(t)) * kTileRows, r1 = std::min(n, r0 + kTileRows);
      RunDenseTile(ctx, kernel, im, r0, r1, &workers[chunk.slot], &tile_minima[t], &worker_pairs[chunk.slot]);
      long long work = 0;
      for (int a = r0; a < r1; ++a) work += n - a;
      work_done += work;
      if (chunk.on_caller && progress) progress(std::min(1.0, static_cast<double>(work_done.load()) / total_work));
    }
  });
  if (stopped.load()) return MakeError(ErrorCode::kCancelled, "transitions: cancelled");
  for (auto& tm : tile_minima) minima->insert(minima->end(), tm.begin(), tm.end());
  for (long long p : worker_pairs) *pairs_evaluated += p;
  if (im.side > 0) {
    image->width = image->height = im.side;
    image->frames_per_pixel = static_cast<double>(n) / im.side;
    image->values.assign(static_cast<size_t>(im.side) * im.side, kInf);
    for (const auto& w : workers)
      for (size_t i = 0; i < w.image.size(); ++i) image->values[i] = std::min(image->values[i], w.image[i]);
  }
  return Status::Ok();
}

// ---------------------------------------------------------------- candidate mode

uint64_t Key(int a, int b, int n) { return static_cast<uint64_t>(a) * static_cast<uint64_t>(n) + b; }

// An array of trivially copyable T on malloc / realloc, grown to exactly the size asked:
// glibc grows a large block with mremap, without a copy and without the old and the new
// block resident at once, where std::vector's reserve copies (the known pairs below were
// twice their size at every merge). New elements are not initialised.
template <class T>
class GrowableArray {
 public:
  static_assert(std::is_trivially_copyable_v<T>, "GrowableArray moves bytes");
  GrowableArray() = default;
  GrowableArray(const GrowableArray&) = delete;
  GrowableArray& operator=(const GrowableArray&) = delete;
  ~GrowableArray() { std::free(data_); }
  void resize(size_t n) {
    if (n > capacity_) {
      void* p = std::realloc(data_, n * sizeof(T));
      if (!p) throw std::bad_alloc();
      data_ = static_cast<T*>(p);
      capacity_ = n;
    }
    size_ = n;
  }
  size_t size() const { return size_; }
  T* data() { return data_; }
  const T* data() const { return data_; }
  T& operator[](size_t i) { return data_[i]; }
  const T& operator[](size_t i) const { return data_[i]; }

 private:
  T* data_ = nullptr;
  size_t size_ = 0, capacity_ = 0;
};

// Exact distances of a sparse set of pairs (symmetric, canonical a < b), by row: the
// columns of row a (4 bytes each, sorted) and their values at [row_start_[a],
// row_start_[a + 1]), 8 bytes a pair, found by a binary search inside the row (the
// 3 h set has ~10^8-10^9 of them, which a node-based hash map held in ~40 bytes each
// and reached with a cache miss per look-up). Read-only while descents run on several
// threads; what they evaluate on the way (DescentMemo) is added in between.
class SparseDistances {
 public:
  // keys: sorted, unique canonical keys (Key(a, b, n), a < b); values: D of each.
  SparseDistances(int n, const std::vector<uint64_t>& keys, const std::vector<float>& values)
      : n_(n), row_start_(static_cast<size_t>(n) + 1, 0) {
    Add(keys.size(), [&](size_t i) { return keys[i]; }, [&](size_t i) { return values[i]; });
  }
  // The known value of (a, b) (either order), or null.
  const float* Find(int a, int b) const {
    if (a > b) std::swap(a, b);
    if (a < 0 || a >= n_) return nullptr;
    const uint32_t* first = cols_.data() + row_start_[a];
    const uint32_t* last = cols_.data() + row_start_[a + 1];
    const uint32_t* it = std::lower_bound(first, last, static_cast<uint32_t>(b));
    return it != last && *it == static_cast<uint32_t>(b) ? &values_[static_cast<size_t>(it - cols_.data())] : nullptr;
  }
  // Known value or NaN.
  float Peek(int a, int b) const {
    const float* v = Find(a, b);
    return v ? *v : std::numeric_limits<float>::quiet_NaN();
  }
  size_t size() const { return cols_.size(); }
  // Pair i (0 <= i < size(), in (a, b) order) is (RowOf(i), ColumnOf(i)), a < b.
  int RowOf(size_t i) const {
    return static_cast<int>(std::upper_bound(row_start_.begin(), row_start_.end(), i) - row_start_.begin()) - 1;
  }
  int ColumnOf(size_t i) const { return static_cast<int>(cols_[i]); }
  // f(a, b, D) for every known pair (a < b).
  template <class F>
  void ForEach(const F& f) const {
    for (int a = 0; a < n_; ++a)
      for (size_t i = row_start_[a]; i < row_start_[a + 1]; ++i) f(a, static_cast<int>(cols_[i]), values_[i]);
  }
  // Adds `count` pairs, key_at(j) (sorted, unique, none known yet) with value_at(j):
  // merged in place from the back into arrays grown to exactly the new size.
  template <class KeyAt, class ValueAt>
  void Add(size_t count, const KeyAt& key_at, const ValueAt& value_at) {
    if (count == 0) return;
    const uint64_t n = static_cast<uint64_t>(n_);
    size_t i = cols_.size(), j = count, o = cols_.size() + count;
    cols_.resize(o);
    values_.resize(o);
    int row = n_ - 1;  // the row of old pair i - 1
    while (j > 0) {
      const uint64_t key = key_at(j - 1);
      const int a = static_cast<int>(key / n);
      const uint32_t b = static_cast<uint32_t>(key % n);
      if (i > 0)
        while (row_start_[row] > i - 1) --row;
      if (i > 0 && (row > a || (row == a && cols_[i - 1] > b))) {
        --i;
        --o;
        cols_[o] = cols_[i];
        values_[o] = values_[i];
      } else {
        --j;
        --o;
        cols_[o] = b;
        values_[o] = value_at(j);
      }
    }
    // Row a starts later by the pairs added to the rows before it.
    size_t before = 0;
    for (int a = 0; a <= n_; ++a) {
      while (before < count && key_at(before) / n < static_cast<uint64_t>(a)) ++before;
      row_start_[a] += before;
    }
  }

 private:
  int n_;
  std::vector<size_t> row_start_;  // pairs of row a: [row_start_[a], row_start_[a + 1])
  GrowableArray<uint32_t> cols_;
  GrowableArray<float> values_;
};

// The pairs one thread's descents evaluate beyond the known ones (`known`, read-only
// meanwhile): an open-addressing hash table (16 bytes a slot, at most half full),
// emptied into the known pairs (TakeAll) whenever it holds `Full()` pairs. Which value
// a pair gets does not depend on who evaluated it, so descents give the same minima on
// any number of threads and with any memo size.
class DescentMemo {
 public:
  DescentMemo(const DistanceKernel& kernel, const SparseDistances& known, int n)
      : kernel_(kernel), known_(known), n_(n) {}
  float Get(int a, int b) {
    if (a > b) std::swap(a, b);
    if (const float* v = known_.Find(a, b)) return *v;
    const uint64_t key = Key(a, b, n_);
    if (2 * (count_ + 1) > slots_.size()) Grow();
    size_t i = Slot(key);
    while (slots_[i].key != kEmpty) {
      if (slots_[i].key == key) return slots_[i].d;
      i = (i + 1) & (slots_.size() - 1);
    }
    const float d = kernel_.PairDistance(a, b);
    slots_[i] = {key, d};
    ++count_;
    return d;
  }
  size_t size() const { return count_; }
  // Appends every pair evaluated (key, D) to *out and empties the memo (its table kept
  // for the next descents; freed with the memo).
  void TakeAll(std::vector<std::pair<uint64_t, float>>* out) {
    for (Entry& e : slots_)
      if (e.key != kEmpty) {
        out->emplace_back(e.key, e.d);
        e.key = kEmpty;
      }
    count_ = 0;
  }

 private:
  static constexpr uint64_t kEmpty = ~uint64_t{0};
  struct Entry {
    uint64_t key = kEmpty;
    float d = 0;
  };
  size_t Slot(uint64_t key) const { return static_cast<size_t>((key * 0x9E3779B97F4A7C15ull) >> shift_); }
  void Grow() {
    std::vector<Entry> old = std::move(slots_);
    const size_t size = old.empty() ? size_t{1} << 12 : 2 * old.size();
    shift_ = 64 - static_cast<int>(std::log2(static_cast<double>(size)));
    slots_.assign(size, Entry{});
    for (const Entry& e : old) {
      if (e.key == kEmpty) continue;
      size_t i = Slot(e.key);
      while (slots_[i].key != kEmpty) i = (i + 1) & (size - 1);
      slots_[i] = e;
    }
  }
  const DistanceKernel& kernel_;
  const SparseDistances& known_;
  int n_;
  std::vector<Entry> slots_;
  size_t count_ = 0;
  int shift_ = 64;
};

// Principal components of the (centred) window features: the k-d trees of FLANN
// work far better in the ~20 dimensions that hold nearly all of the variance than
// in the raw 6 P. The exact distance is taken afterwards anyway, so this only
// changes which pairs are looked at.
constexpr double kPcaEnergy = 0.99;
constexpr int kPcaMaxDims = 40;
// One k-d tree (FLANN's KDTreeSingleIndex: deterministic, unlike its randomised
// forest, which shuffles with std::random_device), approximate search with
// eps = 2 (a branch is skipped unless it could hold a point within 1/(1+eps) of
// the current k-th distance), stopped after KnnSearchSteps steps (BoundedKnnResult).
// Measured on the full cmu/ set (18.6k windows, 37 dims), before the bound: recall of
// the dense transitions 97.2 %, the same as the exact search (eps = 0) at a third of
// its time.
constexpr int kFlannLeafSize = 10;
constexpr float kFlannEps = 2.0f;

// The steps one k-NN query may take (BoundedKnnResult), automatically 2 for every
// neighbour asked: 298 for knn 128. The exact search (eps = 2) took 622, 1,193 and 1,288
// steps a query (the mean) on the 10 min, 1 h and 3 h sets, and its time a query grew
// with the tree (docs/graph.md, session 18); bounded, the pass costs the same a query at
// any size. <= 0: no bound.
constexpr long long kKnnStepsPerNeighbour = 2;
long long KnnSearchSteps(const TransitionFinderParams& p, int want) {
  if (p.knn_search_steps != 0) return p.knn_search_steps;
  return kKnnStepsPerNeighbour * want;
}

// The families of near-duplicate takes (TakeFamilies) are counted on every
// kFamilySampleStride-th window of each clip (its first included), searched with
// kFamilySampleSteps times the bound: at the bound itself the families moved away from
// the exact search's (windows in representative takes: 11,916 against 11,547 on the 1 h
// set, 8,505 against 8,829 on cmu/); sampled, 11,363 and 8,829, for an eighth of the
// queries at up to 8x the steps.
constexpr int kFamilySampleStride = 8;
constexpr long long kFamilySampleSteps = 8;
bool FamilySample(const PoseCloud& cloud, int window) {
  return (window - cloud.clip_offset[cloud.frame_clip[window]]) % kFamilySampleStride == 0;
}

using FeatureMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

FeatureMatrix ReduceFeatures(const FeatureMatrix& data, FeatureNormalisation* norm) {
  const Eigen::Index rows = data.rows(), dims = data.cols();
  Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(dims, dims);
  for (Eigen::Index r0 = 0; r0 < rows; r0 += 4096) {
    const Eigen::Index nr = std::min<Eigen::Index>(4096, rows - r0);
    const Eigen::MatrixXd block = data.middleRows(r0, nr).cast<double>();
    cov.noalias() += block.transpose() * block;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(cov);
  const Eigen::VectorXd& values = eig.eigenvalues();  // ascending
  const double total = std::max(values.sum(), 1e-300);
  int keep = 0;
  double energy = 0;
  while (keep < dims && keep < kPcaMaxDims && energy < kPcaEnergy * total) energy += std::max(0.0, values(dims - 1 - keep++));
  keep = std::max(keep, 1);
  Eigen::MatrixXf basis(dims, keep);
  for (int c = 0; c < keep; ++c) basis.col(c) = eig.eigenvectors().col(dims - 1 - c).cast<float>();
  norm->projection.assign(basis.data(), basis.data() + basis.size());
  norm->projected_dims = keep;
  norm->projected_energy = energy / total;
  FeatureMatrix out = data * basis;
  return out;
}

// Sorts *keys and drops the repeats.
void SortUnique(std::vector<uint64_t>* keys) {
  std::sort(keys->begin(), keys->end());
  keys->erase(std::unique(keys->begin(), keys->end()), keys->end());
}

// Appends key to *out; when *out fills its capacity it is made unique first (sorted), and
// its capacity doubles only when that freed less than half of it: one pair comes from many
// matches (a run of minima along a diagonal gives the same pair), and on the 3 h set one
// round's pairs with their repeats held ~3.5 GB; a window is often its k-NN's k-NN.
void AppendKey(std::vector<uint64_t>* out, uint64_t key) {
  if (out->size() == out->capacity() && out->size() >= 4096) {
    SortUnique(out);
    if (2 * out->size() > out->capacity()) out->reserve(2 * out->capacity());
  }
  out->push_back(key);
}

// FLANN's k nearest (its sorted list, KNNSimpleResultSet), counting the search's steps:
// KDTreeSingleIndex asks the list's worst distance once at every leaf it enters and once
// before every branch it might backtrack into. After max_steps (> 0) of them the list
// answers -1, below every distance: no leaf adds a point and no branch is entered, so the
// search unwinds and keeps what it found. The steps are in the tree's own (depth-first)
// order, so the result is deterministic; max_steps <= 0: no bound.
class BoundedKnnResult : public flann::KNNSimpleResultSet<float> {
 public:
  explicit BoundedKnnResult(size_t k) : flann::KNNSimpleResultSet<float>(k) {}
  // Empties the list for the next query, which may take max_steps.
  void Restart(long long max_steps) {
    clear();
    max_steps_ = max_steps;
    steps_ = 0;
  }
  float worstDist() const override {
    if (max_steps_ > 0 && steps_ >= max_steps_) return -1.0f;
    ++steps_;
    return flann::KNNSimpleResultSet<float>::worstDist();
  }

 private:
  long long max_steps_ = 0;
  mutable long long steps_ = 0;
};

// One neighbour search of candidate mode: for every window (queries[r] = features
// row r, window start windows[r]) its knn nearest non-trivial windows among `indexed`
// (window starts, a subset of `windows` in the same order), skipping those whose clip is
// in the window's own family when `family` is given (family[clip] = its
// representative); a query takes at most KnnSearchSteps steps in the tree, so that its
// cost does not grow with the database. Appends the canonical keys of the pairs to *keys
// (unique within each thread's share); when `hits` is given, counts per thread, for every
// family sample window (FamilySample) of clip X and every other clip Y among its
// neighbours, hits[(X, Y)] += 1. Rows are searched in chunks; a query's neighbours do not
// depend on its chunk, so the keys (once sorted) do not depend on the thread count.
Status CandidatePass(const Context& ctx, const FeatureMatrix& queries, const std::vector<int>& windows,
                     const std::vector<int>& indexed, const std::vector<int>* family,
                     const std::function<void(double)>& progress, double progress_from, double progress_to,
                     const std::atomic<bool>* cancel, std::vector<uint64_t>* keys,
                     std::vector<std::unordered_map<uint64_t, int>>* hits) {
  const int rows = static_cast<int>(windows.size()), dims = static_cast<int>(queries.cols());
  const int n = ctx.n, num_clips = ctx.cloud.num_clips();
  const int num_indexed = static_cast<int>(indexed.size());
  if (num_indexed < 1) return Status::Ok();
  // The indexed rows' features (all of them in pass 1: no copy).
  FeatureMatrix subset;
  const float* data = queries.data();
  if (num_indexed != rows) {
    subset.resize(num_indexed, dims);
    size_t r = 0;
    for (int i = 0; i < num_indexed; ++i) {
      while (windows[r] != indexed[i]) ++r;
      subset.row(i) = queries.row(static_cast<Eigen::Index>(r));
    }
    data = subset.data();
  }
  // The trivial ones (same clip, near the diagonal; in pass 2 the window's own family)
  // are the closest of all and do not count, so ask for enough extra.
  const int want = std::max(1, std::min(num_indexed - 1, ctx.params->knn + 2 * ctx.exclude + 1));
  flann::Matrix<float> dataset(const_cast<float*>(data), num_indexed, dims);
  flann::KDTreeSingleIndex<flann::L2<float>> index(dataset,
                                                    flann::KDTreeSingleIndexParams(kFlannLeafSize, /*reorder=*/false));
  index.buildIndex();
  const long long max_steps = KnnSearchSteps(*ctx.params, want);
  const flann::SearchParams search(flann::FLANN_CHECKS_UNLIMITED, kFlannEps);
  constexpr int kChunkRows = 4096;
  const int num_chunks = (rows + kChunkRows - 1) / kChunkRows;
  const int num_threads = std::max(1, std::min(ctx.params->num_threads, num_chunks));
  std::vector<std::vector<uint64_t>> thread_keys(num_threads);
  std::atomic<int> chunks_done{0};
  std::atomic<bool> stopped{false};
  ParallelFor(num_threads, num_chunks, 1, [&](const ParallelChunk& chunk) {
    const int id = chunk.slot;
    BoundedKnnResult result(static_cast<size_t>(want));
    std::vector<size_t> nn_index(want);
    std::vector<float> nn_dist(want);
    std::vector<int> clips;  // distinct other clips among one window's neighbours
    for (size_t c = chunk.begin; c < chunk.end; ++c) {
      if (cancel && cancel->load()) stopped = true;
      if (stopped.load()) return;
      const int lo = static_cast<int>(c) * kChunkRows;
      const int hi = std::min(rows, lo + kChunkRows);
      for (int r = lo; r < hi; ++r) {
        const int a = windows[r];
        const int ca = ctx.cloud.frame_clip[a];
        const bool sample = hits && FamilySample(ctx.cloud, a);  // counted for the families
        result.Restart(sample && max_steps > 0 ? kFamilySampleSteps * max_steps : max_steps);
        index.findNeighbors(result, queries.data() + static_cast<size_t>(r) * dims, search);
        const int found = static_cast<int>(std::min(result.size(), static_cast<size_t>(want)));
        result.copy(nn_index.data(), nn_dist.data(), static_cast<size_t>(found));
        int kept = 0;
        clips.clear();
        for (int j = 0; j < found && kept < ctx.params->knn; ++j) {
          const size_t nb = nn_index[j];
          if (nb >= static_cast<size_t>(num_indexed)) continue;
          const int b = indexed[nb];
          if (b == a || ctx.Trivial(a, b)) continue;
          const int cb = ctx.cloud.frame_clip[b];
          if (family && (*family)[cb] == (*family)[ca]) continue;
          ++kept;
          AppendKey(&thread_keys[id], Key(std::min(a, b), std::max(a, b), n));
          if (sample && cb != ca && std::find(clips.begin(), clips.end(), cb) == clips.end()) clips.push_back(cb);
        }
        for (int cb : clips) ++(*hits)[id][static_cast<uint64_t>(ca) * num_clips + cb];
      }
      const int done = chunks_done.fetch_add(1) + 1;
      if (chunk.on_caller && progress) progress(progress_from + (progress_to - progress_from) * done / num_chunks);
    }
  });
  if (stopped.load()) return MakeError(ErrorCode::kCancelled, "transitions: cancelled");
  // Each thread's keys made unique (a pair is often its two windows' mutual neighbour),
  // then appended one thread at a time, each freed before the next is copied.
  for (auto& tk : thread_keys) {
    SortUnique(&tk);
    if (keys->empty()) keys->swap(tk);
    else keys->insert(keys->end(), tk.begin(), tk.end());
    std::vector<uint64_t>().swap(tk);
  }
  return Status::Ok();
}

// `result`'s candidates, counts and threshold in units at threshold t, from `pool`.
void SelectBelow(const BelowCapTransitions& pool, double t, TransitionFinderResult* result) {
  result->threshold_used = t;
  result->candidates.clear();
  for (size_t i = 0; i < pool.transitions.size(); ++i)
    if (pool.minimum_cost[i] < t) result->candidates.push_back(pool.transitions[i]);
  result->minima_below_threshold = 0;
  for (float c : pool.minima_cost) result->minima_below_threshold += c < t;
  result->dropped_by_contacts = 0;
  for (float c : pool.dropped_cost) result->dropped_by_contacts += c < t;
  result->dropped_no_blend_room = 0;
  for (float c : pool.no_room_cost) result->dropped_no_blend_room += c < t;
  result->threshold_used_units = t * pool.length;
}

// An error of a step the finder calls (features, pose cloud, distance kernel) as the
// finder's own: "transitions: <its message>", as the finder's errors all read.
Error FinderError(const Error& e) { return MakeError(e.code, "transitions: " + e.message); }

// Families of near-duplicate takes (many takes of one walk; the benchmark set's
// resampled copies), from the pass-1 hits (hits[X * clips + Y] = windows of clip X with
// a neighbour in clip Y, X != Y; clip_windows: feature rows per clip; both counting the
// family sample windows only, FamilySample): clips X and Y are near-duplicates when at
// least half of the windows of each have a pass-1 neighbour in the other. Then a window's k nearest are mostly copies of itself in the
// other takes of its family, and cross-family transitions are never evaluated
// (measured: SCC share 12 % at 10 h against 50 % at 10 min). Per clip, its family's
// lowest clip index; empty when no two clips are near-duplicates.
std::vector<int> TakeFamilies(const std::unordered_map<uint64_t, int>& hits, const std::vector<int>& clip_windows) {
  const int num_clips = static_cast<int>(clip_windows.size());
  std::vector<int> family(num_clips);
  for (int c = 0; c < num_clips; ++c) family[c] = c;
  auto root = [&](int c) {
    while (family[c] != c) c = family[c] = family[family[c]];
    return c;
  };
  int merged = 0;
  for (const auto& [pair, count] : hits) {
    const int x = static_cast<int>(pair / static_cast<uint64_t>(num_clips)), y = static_cast<int>(pair % num_clips);
    if (x >= y || 2 * count < clip_windows[x]) continue;
    auto back = hits.find(static_cast<uint64_t>(y) * num_clips + x);
    if (back == hits.end() || 2 * back->second < clip_windows[y]) continue;
    const int rx = root(x), ry = root(y);
    if (rx == ry) continue;
    family[std::max(rx, ry)] = std::min(rx, ry);  // the root stays the lowest clip index
    ++merged;
  }
  if (merged == 0) return {};
  for (int c = 0; c < num_clips; ++c) family[c] = root(c);
  return family;
}

// TransitionFinderParams::takes_per_family resolved for the mode: 0 = no budget.
int TakesPerFamily(const TransitionFinderParams& p, bool dense) {
  if (p.takes_per_family >= 0) return p.takes_per_family;
  return dense ? 0 : kDefaultTakesPerFamily;
}

// The take budget (TransitionFinderParams::takes_per_family) on `minima` (sorted by
// (a, b)), families as TakeFamilies gives them: keep[i] = 1 when minimum i stays.
// Window w sees each minimum it is an end of, grouped by the family of the clip at the
// other end; in each family the takes are ranked by w's cheapest minimum into them
// (equal ones: the lower clip first) and the minima into the first `takes` are kept
// by w; a minimum stays when either of its windows keeps it. What a window keeps
// depends only on its own minima (in parallel, the same for any thread count), and the
// budget applied again keeps everything (each window's first takes keep their minima).
std::vector<uint8_t> TakeBudget(const Context& ctx, const std::vector<int>& family, int takes,
                                const std::vector<Minimum>& minima) {
  const int n = ctx.n;
  const std::vector<int>& clip = ctx.cloud.frame_clip;
  const size_t m = minima.size();
  // Window w's minima: as a at [a_start[w], a_start[w + 1]) of `minima`, as b at
  // [b_start[w], b_start[w + 1]) of by_b (a counting sort by b).
  std::vector<uint32_t> a_start(static_cast<size_t>(n) + 1, 0), b_start(static_cast<size_t>(n) + 1, 0);
  for (const Minimum& x : minima) {
    ++a_start[x.a + 1];
    ++b_start[x.b + 1];
  }
  for (int w = 0; w < n; ++w) {
    a_start[w + 1] += a_start[w];
    b_start[w + 1] += b_start[w];
  }
  std::vector<uint32_t> by_b(m);
  {
    std::vector<uint32_t> next(b_start.begin(), b_start.end() - 1);
    for (size_t i = 0; i < m; ++i) by_b[next[minima[i].b]++] = static_cast<uint32_t>(i);
  }
  // Written by window a and by window b respectively: no two threads write one byte.
  std::vector<uint8_t> kept_by_a(m, 0), kept_by_b(m, 0);
  struct End {
    int family, clip;  // of the other end
    float d;
    uint32_t i;
    bool as_b;  // w is the minimum's b
    bool operator<(const End& o) const {
      if (family != o.family) return family < o.family;
      if (clip != o.clip) return clip < o.clip;
      return d != o.d ? d < o.d : i < o.i;
    }
  };
  struct Take {
    float d;     // w's cheapest minimum into it (float kernel)
    uint32_t i;  // that minimum
    int clip;
    size_t begin, end;  // its ends, sorted
    double exact = std::numeric_limits<double>::quiet_NaN();  // D of minimum i in double, when needed
  };
  // Whether take x ranks before take y: as Context::Beats orders entries, by the float
  // values unless they are within kFloatTieD, then by the double closed form, equal ones
  // (within kExactTieD) by clip. So both modes, whose float kernels round differently,
  // rank copies of one take alike.
  auto before = [&](Take& x, Take& y) {
    if (x.d < y.d - kFloatTieD) return true;
    if (x.d > y.d + kFloatTieD) return false;
    if (std::isnan(x.exact)) x.exact = ctx.Exact(minima[x.i].a, minima[x.i].b);
    if (std::isnan(y.exact)) y.exact = ctx.Exact(minima[y.i].a, minima[y.i].b);
    if (std::abs(x.exact - y.exact) <= kExactTieD) return x.clip < y.clip;
    return x.exact < y.exact;
  };
  const int num_threads = std::max(1, ctx.params->num_threads);
  std::vector<std::vector<End>> ends_of(num_threads);
  std::vector<std::vector<Take>> takes_of(num_threads);
  ParallelFor(num_threads, static_cast<size_t>(n), 4096, [&](const ParallelChunk& chunk) {
    std::vector<End>& ends = ends_of[chunk.slot];
    std::vector<Take>& tk = takes_of[chunk.slot];
    for (size_t w = chunk.begin; w < chunk.end; ++w) {
      ends.clear();
      for (uint32_t i = a_start[w]; i < a_start[w + 1]; ++i) {
        const int c = clip[minima[i].b];
        ends.push_back({family[c], c, minima[i].d, i, false});
      }
      for (uint32_t j = b_start[w]; j < b_start[w + 1]; ++j) {
        const uint32_t i = by_b[j];
        const int c = clip[minima[i].a];
        ends.push_back({family[c], c, minima[i].d, i, true});
      }
      std::sort(ends.begin(), ends.end());
      for (size_t g = 0; g < ends.size();) {  // one family of the other end: [g, h)
        size_t h = g;
        tk.clear();
        while (h < ends.size() && ends[h].family == ends[g].family) {
          const size_t t0 = h;
          while (h < ends.size() && ends[h].family == ends[g].family && ends[h].clip == ends[t0].clip) ++h;
          tk.push_back({ends[t0].d, ends[t0].i, ends[t0].clip, t0, h});
        }
        // The first `takes` by `before`, each the first of the rest in clip order that no
        // later one ranks before (a scan: `before` need not be transitive near ties).
        const size_t keep = std::min(tk.size(), static_cast<size_t>(takes));
        if (keep < tk.size())
          for (size_t t = 0; t < keep; ++t) {
            size_t best = t;
            for (size_t u = t + 1; u < tk.size(); ++u)
              if (before(tk[u], tk[best])) best = u;
            std::rotate(tk.begin() + static_cast<std::ptrdiff_t>(t), tk.begin() + static_cast<std::ptrdiff_t>(best),
                        tk.begin() + static_cast<std::ptrdiff_t>(best) + 1);
          }
        for (size_t t = 0; t < keep; ++t)
          for (size_t e = tk[t].begin; e < tk[t].end; ++e) (ends[e].as_b ? kept_by_b : kept_by_a)[ends[e].i] = 1;
        g = h;
      }
    }
  });
  for (size_t i = 0; i < m; ++i) kept_by_a[i] |= kept_by_b[i];
  return kept_by_a;
}

// The entries of *v whose keep[i] is set, in order.
template <class T>
void KeepOnly(const std::vector<uint8_t>& keep, std::vector<T>* v) {
  size_t o = 0;
  for (size_t i = 0; i < v->size(); ++i)
    if (keep[i]) (*v)[o++] = (*v)[i];
  v->resize(o);
}

// Steepest descent on the exact distance from (a, b) (cost d) until a true local
// minimum: that minimum when it is below the cap and not trivial, else nullopt (the
// descent slid into the diagonal valley).
std::optional<Minimum> Descend(const Context& ctx, DescentMemo& dist, int a, int b, float d) {
  for (int step = 0; step < 10000; ++step) {
    // The neighbour that beats this entry (Context::Beats), the smallest one (the
    // first in row-major order among equals); none beats a local minimum.
    int best_a = a, best_b = b;
    float best = kInf;
    double exact_d = std::numeric_limits<double>::quiet_NaN();
    for (int da = -1; da <= 1; ++da)
      for (int dbb = -1; dbb <= 1; ++dbb) {
        const int a2 = a + da, b2 = b + dbb;
        if ((da == 0 && dbb == 0) || !ctx.SameBlock(a, b, a2, b2)) continue;
        const float v = dist.Get(a2, b2);
        if (!ctx.Beats(a, b, d, a2, b2, v, &exact_d)) continue;
        if (v < best || (v == best && (a2 < best_a || (a2 == best_a && b2 < best_b)))) {
          best = v;
          best_a = a2;
          best_b = b2;
        }
      }
    if (best_a == a && best_b == b) {  // a local minimum
      if (d < ctx.cap_d && !ctx.Trivial(a, b)) return Minimum{a, b, d};
      return std::nullopt;
    }
    a = best_a;
    b = best_b;
    d = best;
    if (a > b) std::swap(a, b);  // symmetric: continue in the canonical half
    if (a == b || ctx.Trivial(a, b)) return std::nullopt;  // slid into the diagonal valley: no transition here
  }
  return std::nullopt;
}

// A known pair that starts a descent, and its value.
struct DescentStart {
  int a = 0, b = 0;
  float d = 0;
};

// Of the pairs seed_at(i), i < count (canonical (a, b), all known), those that start a
// descent: below seed_below_d (D, at most the cap) and a minimum among the pairs known
// now (unknown neighbours count as +inf). Chosen before any descent runs, so that the
// pairs the descents add meanwhile (SparseMinima) do not change which seeds start one.
// In parallel; the order of the result varies, which does not matter (SparseMinima
// sorts what the descents find).
template <class SeedAt>
std::vector<DescentStart> DescentStarts(const Context& ctx, const SparseDistances& dist, size_t count,
                                        const SeedAt& seed_at, float seed_below_d) {
  const int num_threads = std::max(1, ctx.params->num_threads);
  std::vector<std::vector<DescentStart>> thread_starts(num_threads);
  ParallelFor(num_threads, count, 4096, [&](const ParallelChunk& chunk) {
    auto peek = [&](int a2, int b2) {
      const float* v = dist.Find(a2, b2);
      return v ? *v : kInf;
    };
    for (size_t i = chunk.begin; i < chunk.end; ++i) {
      const auto [a0, b0] = seed_at(i);
      const float* v0 = dist.Find(a0, b0);
      if (!v0 || !(*v0 < seed_below_d)) continue;
      if (ctx.IsLocalMin(a0, b0, *v0, peek)) thread_starts[chunk.slot].push_back({a0, b0, *v0});
    }
  });
  std::vector<DescentStart> out;
  size_t total = 0;
  for (const auto& t : thread_starts) total += t.size();
  out.reserve(total);
  for (auto& t : thread_starts) {
    out.insert(out.end(), t.begin(), t.end());
    std::vector<DescentStart>().swap(t);
  }
  return out;
}

// Every pair the memos hold, added to the known ones; the memos emptied (two threads
// may have evaluated a pair, to the same value).
void MergeMemos(std::vector<DescentMemo>& memos, SparseDistances& dist) {
  size_t total = 0;
  for (const DescentMemo& memo : memos) total += memo.size();
  if (total == 0) return;
  std::vector<std::pair<uint64_t, float>> evaluated;
  evaluated.reserve(total);
  for (DescentMemo& memo : memos) memo.TakeAll(&evaluated);
  std::sort(evaluated.begin(), evaluated.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  evaluated.erase(std::unique(evaluated.begin(), evaluated.end(),
                              [](const auto& x, const auto& y) { return x.first == y.first; }),
                  evaluated.end());
  dist.Add(
      evaluated.size(), [&](size_t j) { return evaluated[j].first; }, [&](size_t j) { return evaluated[j].second; });
}

// A thread's memo holds this many pairs (16-byte slots, half full at most: its table
// up to 2^24 slots, 256 MB) before all memos are merged into the known pairs (params'
// descent_memo_pairs when set). Measured on the 3 h set: unbounded, the memos of one
// propagation round grew to ~6 GB before their merge.
constexpr long long kDescentMemoPairs = (1ll << 23) - (1ll << 18);

// The local minima reached by Descend from `starts` (DescentStarts), sorted by (a, b),
// each once. The descents run in parallel, each thread with its own memo of the pairs
// it evaluates; when one memo holds descent_memo_pairs, the threads stop taking new
// descents and all memos are merged into `dist` (MergeMemos), then the descents go on.
// A descent's path does not depend on which pairs are known or in a memo (every pair has
// one value), and `starts` were chosen before, so what is found, and `dist` afterwards,
// depend neither on the thread count nor on the memo size.
Result<std::vector<Minimum>> SparseMinima(const Context& ctx, const DistanceKernel& kernel, SparseDistances& dist,
                                          const std::vector<DescentStart>& starts, const std::atomic<bool>* cancel) {
  const int num_threads = std::max(1, ctx.params->num_threads);
  const long long cap = ctx.params->descent_memo_pairs > 0 ? ctx.params->descent_memo_pairs : kDescentMemoPairs;
  // Descents are handed out in chunks; a memo passes its cap by at most one chunk's pairs.
  const size_t grain = static_cast<size_t>(std::clamp<long long>(cap / 256, 1, 256));
  std::vector<DescentMemo> memos;
  memos.reserve(num_threads);
  for (int t = 0; t < num_threads; ++t) memos.emplace_back(kernel, dist, ctx.n);
  std::vector<std::vector<Minimum>> thread_found(num_threads);
  std::atomic<size_t> next{0};
  std::atomic<bool> stopped{false};
  while (next.load() < starts.size()) {
    std::atomic<bool> full{false};
    // One item per thread, each taking chunks until the starts run out or a memo is full:
    // every chunk taken is finished, so the starts [0, next) are done when it returns.
    ParallelFor(num_threads, static_cast<size_t>(num_threads), 1, [&](const ParallelChunk& chunk) {
      DescentMemo& memo = memos[chunk.slot];
      while (!full.load() && !stopped.load()) {
        if (cancel && cancel->load()) {
          stopped = true;
          return;
        }
        const size_t lo = next.fetch_add(grain);
        if (lo >= starts.size()) return;
        for (size_t i = lo, hi = std::min(starts.size(), lo + grain); i < hi; ++i) {
          const DescentStart& s = starts[i];
          if (const auto m = Descend(ctx, memo, s.a, s.b, s.d)) thread_found[chunk.slot].push_back(*m);
        }
        if (static_cast<long long>(memo.size()) >= cap) full = true;
      }
    });
    if (stopped.load()) return MakeError(ErrorCode::kCancelled, "transitions: cancelled");
    MergeMemos(memos, dist);
  }
  std::vector<Minimum> found;
  for (auto& tf : thread_found) {
    found.insert(found.end(), tf.begin(), tf.end());
    std::vector<Minimum>().swap(tf);
  }
  std::sort(found.begin(), found.end(), [](const Minimum& x, const Minimum& y) {
    return x.a != y.a ? x.a < y.a : x.b < y.b;
  });
  found.erase(std::unique(found.begin(), found.end(),
                          [](const Minimum& x, const Minimum& y) { return x.a == y.a && x.b == y.b; }),
              found.end());
  return found;
}

// Matches are transitive: when window x matches window y (a local minimum (x, y)) and a
// window x2 of the same clip a little later matches z (minimum (x2, z)), then y's
// window shifted by x2 - x likely matches z. So each found minimum pairs with those
// whose first window lies up to `reach` frames after its own in the same clip (both
// orientations of every minimum), giving the pair (y + x2 - x, z): with many takes of one
// motion, a window's k nearest in feature space are its copies, and the transitions
// between copies of two different motions are reached this way from the ones found.
// Only minima below level_d (D) propagate, and only pairs of matches of which at least
// one comes from a minimum with fresh[i] set (the others gave their pair in an earlier
// round, which evaluated it: it is known now). The pairs not known yet are evaluated and
// added to `dist`, block by block of kPropagationBlock matches (each block's pairs, with
// their repeats, held at once: on the 3 h set one round's were ~3.5 GB, 7.1 GB peak);
// a block's pairs known from an earlier block are skipped, so the pairs added, and their
// values, are those of one block. Returns their canonical keys (sorted, unique).
constexpr size_t kPropagationBlock = size_t{1} << 22;

std::vector<uint64_t> PropagatedPairs(const Context& ctx, const DistanceKernel& kernel,
                                      const std::vector<Minimum>& minima, const std::vector<uint8_t>& fresh,
                                      SparseDistances& dist, int reach, float level_d) {
  const int n = ctx.n;
  const std::vector<int>& clip = ctx.cloud.frame_clip;
  struct Match {
    int x, y;    // window x matches window y
    bool fresh;  // from a minimum new since the previous round
    bool operator<(const Match& o) const { return x != o.x ? x < o.x : y < o.y; }
  };
  std::vector<Match> match;
  match.reserve(2 * minima.size());
  for (size_t i = 0; i < minima.size(); ++i) {
    const Minimum& m = minima[i];
    if (!(m.d < level_d)) continue;
    match.push_back({m.a, m.b, fresh[i] != 0});
    match.push_back({m.b, m.a, fresh[i] != 0});
  }
  std::sort(match.begin(), match.end());
  const int num_threads = std::max(1, ctx.params->num_threads);
  const bool reference = ctx.params->propagate_every_pair;  // repeats kept until the block's end
  std::vector<uint64_t> all;
  for (size_t block = 0; block < match.size(); block += kPropagationBlock) {
    const size_t block_end = std::min(match.size(), block + kPropagationBlock);
    // In parallel over the block's matches (Peek only reads), then merged: the result does
    // not depend on the thread count.
    std::vector<std::vector<uint64_t>> thread_out(num_threads);
    ParallelFor(num_threads, block_end - block, 4096, [&](const ParallelChunk& chunk) {
      std::vector<uint64_t>& out = thread_out[chunk.slot];
      for (size_t i = block + chunk.begin; i < block + chunk.end; ++i) {
        const auto [x, y, fresh_i] = match[i];
        for (size_t j = i + 1; j < match.size() && match[j].x <= x + reach; ++j) {
          const auto [x2, z, fresh_j] = match[j];
          if (clip[x2] != clip[x]) break;
          if (!fresh_i && !fresh_j) continue;
          const int y2 = y + (x2 - x);
          if (y2 >= n || clip[y2] != clip[y] || !ctx.cloud.WindowInside(y2, ctx.k) || y2 == z || ctx.Trivial(y2, z))
            continue;
          const int a = std::min(y2, z), b = std::max(y2, z);
          if (!std::isnan(dist.Peek(a, b))) continue;
          if (reference) out.push_back(Key(a, b, n));
          else AppendKey(&out, Key(a, b, n));
        }
      }
    });
    // Each thread's pairs unique first (one pair comes from many matches), then all of them.
    size_t total = 0;
    for (auto& t : thread_out) {
      SortUnique(&t);
      total += t.size();
    }
    std::vector<uint64_t> more;
    more.reserve(total);
    for (auto& t : thread_out) {
      more.insert(more.end(), t.begin(), t.end());
      std::vector<uint64_t>().swap(t);
    }
    SortUnique(&more);
    std::vector<float> values(more.size());
    ParallelFor(num_threads, more.size(), 4096, [&](const ParallelChunk& chunk) {
      for (size_t i = chunk.begin; i < chunk.end; ++i)
        values[i] = kernel.PairDistance(static_cast<int>(more[i] / n), static_cast<int>(more[i] % n));
    });
    dist.Add(more.size(), [&](size_t j) { return more[j]; }, [&](size_t j) { return values[j]; });
    all.insert(all.end(), more.begin(), more.end());
  }
  std::sort(all.begin(), all.end());  // the blocks' pairs are disjoint
  return all;
}

// Propagation (PropagatedPairs) after the first descents: rounds of new pairs, their
// exact distances and the descents from them, until a round finds no new minimum or
// after kPropagationRounds. Measured on the 1 h benchmark set (6 takes of every cmu/
// clip, threshold 0.0511): recall of the dense transitions 57.5 % -> 99.1 % with 3 rounds
// (minima 201,504 -> 348,850 -> 361,910 -> 362,638). Rounds after the first pair only
// matches of which one is new (PropagatedPairs): the same pairs, fewer look-ups.
constexpr int kPropagationRounds = 3;
constexpr int kPropagationReach = 3;

// With a take budget (takes > 0, families as TakeFamilies gives them) every round's
// union is budgeted (TakeBudget) before the next round pairs it: the matches a window
// propagates are then bounded by what the motions hold, not by their copies.
Status PropagateMinima(const Context& ctx, const DistanceKernel& kernel, SparseDistances& dist,
                       const std::vector<int>& family, int takes, const std::atomic<bool>* cancel,
                       std::vector<Minimum>* minima) {
  const int n = ctx.n;
  auto by_position = [](const Minimum& x, const Minimum& y) { return x.a != y.a ? x.a < y.a : x.b < y.b; };
  // A fixed threshold propagates every minimum (all are below it). The automatic one
  // collects minima up to AutoThresholdCap (0.12 at the default blend scale) for its
  // second stage, many times more than the first stage's kAutoThresholdMax (0.06) keeps:
  // propagating all of them reached 5.2 GB and had not finished after 8 min on the 1 h
  // set (0.98 GB, 100 s without the propagation), so there only minima below
  // kAutoThresholdMax propagate, and only the propagated pairs below it start descents.
  const float level_d = ctx.params->threshold
                            ? ctx.cap_d
                            : std::min(ctx.cap_d, static_cast<float>(kAutoThresholdMax * kAutoThresholdMax));
  std::vector<uint8_t> fresh(minima->size(), 1);  // per minimum: not paired in a round yet
  for (int round = 0; round < kPropagationRounds; ++round) {
    if (ctx.params->propagate_every_pair) std::fill(fresh.begin(), fresh.end(), 1);
    std::vector<uint64_t> more = PropagatedPairs(ctx, kernel, *minima, fresh, dist, kPropagationReach, level_d);
    if (more.empty()) break;
    const std::vector<DescentStart> starts = DescentStarts(
        ctx, dist, more.size(),
        [&](size_t i) { return std::pair<int, int>(static_cast<int>(more[i] / n), static_cast<int>(more[i] % n)); },
        level_d);
    std::vector<uint64_t>().swap(more);
    auto found = SparseMinima(ctx, kernel, dist, starts, cancel);
    if (!found.ok()) return found.error();
    // Both sorted by position: the union, marking the minima not known before this round.
    std::vector<Minimum> merged;
    merged.reserve(minima->size() + found->size());
    fresh.clear();
    for (size_t i = 0, j = 0; i < minima->size() || j < found->size();) {
      const bool old_first = j == found->size() || (i < minima->size() && !by_position((*found)[j], (*minima)[i]));
      if (old_first) {
        if (j < found->size() && !by_position((*minima)[i], (*found)[j])) ++j;  // found again
        merged.push_back((*minima)[i++]);
        fresh.push_back(0);
      } else {
        merged.push_back((*found)[j++]);
        fresh.push_back(1);
      }
    }
    if (takes > 0 && !family.empty()) {
      const std::vector<uint8_t> keep = TakeBudget(ctx, family, takes, merged);
      KeepOnly(keep, &merged);
      KeepOnly(keep, &fresh);
    }
    const bool grew = std::find(fresh.begin(), fresh.end(), 1) != fresh.end();  // a new minimum kept
    *minima = std::move(merged);
    if (!grew) break;
  }
  return Status::Ok();
}

// The distance image of the evaluated pairs (min-pooled; unevaluated pixels kInf).
void DrawSparseImage(int n, int image_size, const SparseDistances& dist, DistanceImage* image) {
  const ImageMap im = MakeImageMap(n, image_size);
  if (im.side <= 0) return;
  image->width = image->height = im.side;
  image->frames_per_pixel = static_cast<double>(n) / im.side;
  image->values.assign(static_cast<size_t>(im.side) * im.side, kInf);
  dist.ForEach([&](int a, int b, float d) {
    float& v1 = image->values[static_cast<size_t>(im.pixel[a]) * im.side + im.pixel[b]];
    v1 = std::min(v1, d);
  });
}

// Pass 1 of the neighbour search (every window's knn nearest, CandidatePass), its
// candidate keys appended to *keys, and the families of near-duplicate takes its hits
// give (TakeFamilies: per clip its family's lowest clip, empty when there are none).
Status FirstPass(const Context& ctx, const FeatureMatrix& reduced, const std::vector<int>& windows,
                 const std::function<void(double)>& progress, const std::atomic<bool>* cancel,
                 std::vector<uint64_t>* keys, std::vector<int>* family) {
  const int num_clips = ctx.cloud.num_clips();
  std::vector<int> clip_windows(num_clips, 0);  // feature rows per clip counted for the families
  for (int a : windows)
    if (FamilySample(ctx.cloud, a)) ++clip_windows[ctx.cloud.frame_clip[a]];
  // hits[(X, Y)] = those windows of clip X with a pass-1 neighbour in clip Y (X != Y).
  std::vector<std::unordered_map<uint64_t, int>> thread_hits(std::max(1, ctx.params->num_threads));
  MG_RETURN_IF_ERROR(
      CandidatePass(ctx, reduced, windows, windows, nullptr, progress, 0.05, 0.25, cancel, keys, &thread_hits));
  std::unordered_map<uint64_t, int> hits;
  for (auto& th : thread_hits) {
    for (const auto& [pair, count] : th) hits[pair] += count;
    std::unordered_map<uint64_t, int>().swap(th);
  }
  *family = TakeFamilies(hits, clip_windows);
  return Status::Ok();
}

// The families of candidate mode's first pass, for a take budget in dense mode (the
// same features and search: both modes budget with the same families).
Result<std::vector<int>> FirstPassFamilies(const Context& ctx) {
  auto features = BuildWindowFeatures(*ctx.db, ctx.cloud, ctx.k);
  if (!features.ok()) return FinderError(features.error());
  std::vector<int> family;
  if (features->data.rows() < 2) return family;
  FeatureNormalisation norm;
  const FeatureMatrix reduced = ReduceFeatures(features->data, &norm);
  features->data.resize(0, 0);
  std::vector<uint64_t> keys;
  MG_RETURN_IF_ERROR(FirstPass(ctx, reduced, features->windows, nullptr, nullptr, &keys, &family));
  return family;
}

Status RunCandidates(const Context& ctx, const DistanceKernel& kernel, const std::function<void(double)>& progress,
                     const std::atomic<bool>* cancel, std::vector<Minimum>* minima, DistanceImage* image,
                     long long* pairs_evaluated, FeatureNormalisation* normalisation) {
  const int n = ctx.n;
  auto features_or = BuildWindowFeatures(*ctx.db, ctx.cloud, ctx.k);
  if (!features_or.ok()) return FinderError(features_or.error());
  WindowFeatures& features = features_or.value();
  const int rows = static_cast<int>(features.data.rows());
  if (rows < 2) return Status::Ok();
  FeatureMatrix reduced = ReduceFeatures(features.data, &features.normalisation);
  features.data.resize(0, 0);  // 6 P floats a window; only the projection is searched
  *normalisation = features.normalisation;
  if (progress) progress(0.05);

  // Candidate pairs: the knn nearest non-trivial neighbours of every window (pass 1),
  // and, when some takes are near-duplicates of others, the knn nearest among one
  // representative take of every other family (pass 2, below).
  std::vector<uint64_t> keys;
  const std::vector<int>& clip_of = ctx.cloud.frame_clip;
  std::vector<int> family;
  MG_RETURN_IF_ERROR(FirstPass(ctx, reduced, features.windows, progress, cancel, &keys, &family));
  // Pass 2 searches the windows of one representative take per family (the lowest
  // clip index), skipping the window's own family.
  if (!family.empty()) {
    std::vector<int> rep_windows;
    for (int a : features.windows)
      if (family[clip_of[a]] == clip_of[a]) rep_windows.push_back(a);
    MG_RETURN_IF_ERROR(CandidatePass(ctx, reduced, features.windows, rep_windows, &family, progress, 0.25, 0.35, cancel,
                                     &keys, nullptr));
  }
  if (cancel && cancel->load()) return MakeError(ErrorCode::kCancelled, "transitions: cancelled");
  SortUnique(&keys);
  keys.shrink_to_fit();
  // Exact distances of the candidates, in parallel (each value is independent).
  std::vector<float> values(keys.size());
  ParallelFor(ctx.params->num_threads, keys.size(), 4096, [&](const ParallelChunk& chunk) {
    for (size_t i = chunk.begin; i < chunk.end; ++i)
      values[i] = kernel.PairDistance(static_cast<int>(keys[i] / n), static_cast<int>(keys[i] % n));
  });
  if (progress) progress(0.6);
  SparseDistances dist(n, keys, values);
  std::vector<uint64_t>().swap(keys);
  std::vector<float>().swap(values);

  // Every candidate pair is a seed.
  const std::vector<DescentStart> starts = DescentStarts(
      ctx, dist, dist.size(), [&](size_t i) { return std::pair<int, int>(dist.RowOf(i), dist.ColumnOf(i)); },
      ctx.cap_d);
  auto found = SparseMinima(ctx, kernel, dist, starts, cancel);
  if (!found.ok()) return found.error();
  *minima = std::move(found).value();
  const int takes = TakesPerFamily(*ctx.params, /*dense=*/false);
  if (takes > 0 && !family.empty()) KeepOnly(TakeBudget(ctx, family, takes, *minima), minima);
  if (progress) progress(0.75);
  MG_RETURN_IF_ERROR(PropagateMinima(ctx, kernel, dist, family, takes, cancel, minima));
  *pairs_evaluated = static_cast<long long>(dist.size());
  DrawSparseImage(n, ctx.params->image_size, dist, image);
  if (progress) progress(0.9);
  return Status::Ok();
}

Status ValidateParams(const MotionDatabase& db, const TransitionFinderParams& p) {
  auto bad = [](const std::string& m) { return MakeError(ErrorCode::kInvalidArgument, "transitions: " + m); };
  if (p.window_frames < 1) return bad("window_frames: expected >= 1, got " + std::to_string(p.window_frames));
  if (p.threshold)
    if (Status st = CheckRelativeThreshold(*p.threshold, "threshold"); !st.ok()) return bad(st.error().message);
  if (p.knn < 1) return bad("knn: expected >= 1, got " + std::to_string(p.knn));
  if (p.knn_search_steps < -1)
    return bad("knn_search_steps: expected -1 (no bound), 0 (automatic) or >= 1, got " +
               std::to_string(p.knn_search_steps));
  if (p.descent_memo_pairs < 0)
    return bad("descent_memo_pairs: expected >= 0, got " + std::to_string(p.descent_memo_pairs));
  if (p.takes_per_family < -1)
    return bad("takes_per_family: expected -1 (automatic) or >= 0, got " + std::to_string(p.takes_per_family));
  if (p.image_size < 0) return bad("image_size: expected >= 0, got " + std::to_string(p.image_size));
  if (p.num_threads < 1) return bad("num_threads: expected >= 1, got " + std::to_string(p.num_threads));
  if (p.dense_limit_frames < 0)
    return bad("dense_limit_frames: expected >= 0, got " + std::to_string(p.dense_limit_frames));
  if (p.exclude_diagonal_frames < -1)
    return bad("exclude_diagonal_frames: expected -1 (automatic) or >= 0, got " +
               std::to_string(p.exclude_diagonal_frames));
  if (db.clip_offset.size() != db.clips.size() + 1 || db.clips.empty())
    return MakeError(ErrorCode::kFailedPrecondition,
                     "transitions: the database is empty or not finalized (call MotionDatabase::Finalize first)");
  if (!p.contact_mask.empty() && static_cast<int>(p.contact_mask.size()) != db.num_frames())
    return bad("contact_mask: expected one entry per frame (" + std::to_string(db.num_frames()) + "), got " +
               std::to_string(p.contact_mask.size()));
  return Status::Ok();
}

bool TransitionLess(const Transition& x, const Transition& y) {
  if (x.from_clip != y.from_clip) return x.from_clip < y.from_clip;
  if (x.from_frame != y.from_frame) return x.from_frame < y.from_frame;
  if (x.to_clip != y.to_clip) return x.to_clip < y.to_clip;
  return x.to_frame < y.to_frame;
}

}  // namespace

double ThresholdClearOfCosts(const std::vector<float>& levels, double t, int first, int last, double ceiling) {
  const long n = static_cast<long>(levels.size());
  // Gap j lies between levels[j] (0 for j = -1) and levels[j + 1] (ceiling for j = n - 1).
  auto below = [&](long j) { return j >= 0 ? static_cast<double>(levels[j]) : 0.0; };
  auto above = [&](long j) { return j + 1 < n ? static_cast<double>(levels[j + 1]) : ceiling; };
  auto width = [&](long j) { return above(j) * above(j) - below(j) * below(j); };  // in D
  const long j0 = static_cast<long>(std::lower_bound(levels.begin(), levels.end(), t) - levels.begin()) - 1;
  // t stays where it is when it is clear of both costs of its gap.
  if ((j0 < 0 || t * t - below(j0) * below(j0) > kFloatTieD) &&
      (j0 + 1 >= n || above(j0) * above(j0) - t * t > kFloatTieD))
    return t;
  // The gaps allowed: j0 and outwards from it, up to `first` / `last` places and only
  // across costs within kThresholdMaxShift of t; the nearest wide enough one
  // (2 kFloatTieD: the threshold then has kFloatTieD on both sides), else the widest.
  std::vector<long> order{j0};
  const long up_end = std::min<long>(j0 + last, n - 1), down_end = std::max<long>(j0 + first, -1);
  bool up_ok = true, down_ok = true;
  for (long up = j0 + 1, down = j0 - 1;;) {
    up_ok = up_ok && up <= up_end && levels[up] <= (1 + kThresholdMaxShift) * t;
    down_ok = down_ok && down >= down_end && levels[down + 1] >= (1 - kThresholdMaxShift) * t;
    if (!up_ok && !down_ok) break;
    if (up_ok) order.push_back(up++);
    if (down_ok) order.push_back(down--);
  }
  long best = j0;
  for (long j : order) {
    if (width(j) >= 2 * kFloatTieD) {
      best = j;
      break;
    }
    if (width(j) > width(best)) best = j;
  }
  return std::sqrt(below(best) * below(best) + std::min(0.5 * width(best), static_cast<double>(kFloatTieD)));
}

double AutoThresholdCap(int window_frames, double max_blend_scale) {
  return MaxBlendedCost(window_frames, kAutoThresholdMax, max_blend_scale);
}

AutoThreshold ResolveAutoThreshold(std::vector<float> costs, int num_frames) {
  const long long m = static_cast<long long>(std::ceil(kAutoTransitionsPerFrame * std::max(num_frames, 0)));
  double cm = kAutoThresholdMax;
  bool enough = false;
  std::sort(costs.begin(), costs.end());
  if (m >= 1 && static_cast<long long>(costs.size()) >= m) {
    cm = costs[m - 1];
    enough = true;
  }
  const double t = std::clamp(cm, kAutoThresholdMin, kAutoThresholdMax);
  // The distinct costs below the cap.
  std::vector<float> levels(costs.begin(), std::lower_bound(costs.begin(), costs.end(), kAutoThresholdMax));
  levels.erase(std::unique(levels.begin(), levels.end()), levels.end());
  AutoThreshold out;
  // Clamped: only towards the inside of [min, max].
  const int first = t == kAutoThresholdMin ? 0 : -kThresholdGapWindow / 2;
  const int last = t == kAutoThresholdMax ? 0 : kThresholdGapWindow / 2;
  out.threshold = ThresholdClearOfCosts(levels, t, first, last, kAutoThresholdMax);
  out.description = "auto: cost of the " + std::to_string(m) + "-th best of " + std::to_string(costs.size()) +
                    " local minima (" + core::General(kAutoTransitionsPerFrame, 4) + " per frame) = " +
                    (enough ? core::General(cm, 4) : std::string("n/a")) + ", clamped to [" + core::General(kAutoThresholdMin, 4) + ", " +
                    core::General(kAutoThresholdMax, 4) + "] -> " + core::General(t, 4) + ", between minimum costs -> " +
                    core::General(out.threshold, 4);
  return out;
}

Result<WindowFeatures> BuildWindowFeatures(const MotionDatabase& db, const PoseCloud& cloud, int k) {
  if (k < 1) return MakeError(ErrorCode::kInvalidArgument, "features: expected window_frames >= 1, got " + std::to_string(k));
  if (static_cast<int>(db.floor.size()) != db.num_clips() || cloud.num_frames != db.num_frames())
    return MakeError(ErrorCode::kFailedPrecondition,
                     "features: the database is not finalized or does not match the pose cloud");
  WindowFeatures wf;
  for (int a = 0; a < cloud.num_frames; ++a)
    if (cloud.WindowInside(a, k)) wf.windows.push_back(a);
  const int np = cloud.num_points();
  const int dims = 6 * np;
  const double cv = k > 1 ? std::sqrt((k + 1.0) / (12.0 * (k - 1.0))) : 0.0;
  wf.data.resize(static_cast<Eigen::Index>(wf.windows.size()), dims);
  std::vector<double> raw(dims);
  std::vector<double> scale(dims);
  for (int p = 0; p < np; ++p)
    for (int c = 0; c < 3; ++c) {
      scale[3 * p + c] = std::sqrt(cloud.points.weight[p]) / cloud.characteristic_length;
      scale[3 * np + 3 * p + c] = scale[3 * p + c] * cv;
    }
  // Raw local coordinates (file units) of row r, in double. Computed twice (for the
  // mean, then for the rows) rather than stored: 6 P doubles a window were 1.5 GB at 10 h.
  auto raw_row = [&](size_t r, double* out) {
    const int a = wf.windows[r];
    const int m = a + (k - 1) / 2;
    const int c = cloud.frame_clip[m];
    const int local = m - cloud.clip_offset[c];
    const Eigen::Vector2d& fp = db.floor[c].position[local];
    const double h = db.floor[c].heading[local];
    const double ch = std::cos(h), sh = std::sin(h);
    // Ry(-heading): the character's forward direction becomes +Z.
    auto to_local = [&](double x, double z, double* lx, double* lz) {
      *lx = ch * x - sh * z;
      *lz = sh * x + ch * z;
    };
    for (int p = 0; p < np; ++p) {
      const double* q = cloud.point(m, p);
      to_local(q[0] - fp.x(), q[2] - fp.y(), &out[3 * p], &out[3 * p + 2]);
      out[3 * p + 1] = q[1];
      const double* q0 = cloud.point(a, p);
      const double* q1 = cloud.point(a + k - 1, p);
      to_local(q1[0] - q0[0], q1[2] - q0[2], &out[3 * np + 3 * p], &out[3 * np + 3 * p + 2]);
      out[3 * np + 3 * p + 1] = q1[1] - q0[1];
    }
  };
  std::vector<double> sum(dims, 0.0);
  for (size_t r = 0; r < wf.windows.size(); ++r) {
    raw_row(r, raw.data());
    for (int d = 0; d < dims; ++d) sum[d] += raw[d];
  }
  wf.normalisation.offset.resize(dims);
  wf.normalisation.scale.resize(dims);
  const double inv_rows = wf.windows.empty() ? 0.0 : 1.0 / static_cast<double>(wf.windows.size());
  for (int d = 0; d < dims; ++d) {
    wf.normalisation.offset[d] = static_cast<float>(sum[d] * inv_rows);
    wf.normalisation.scale[d] = static_cast<float>(scale[d]);
  }
  for (size_t r = 0; r < wf.windows.size(); ++r) {
    raw_row(r, raw.data());
    for (int d = 0; d < dims; ++d)
      wf.data(static_cast<Eigen::Index>(r), d) = static_cast<float>((raw[d] - sum[d] * inv_rows) * scale[d]);
  }
  return wf;
}

namespace {

// The context both halves share: pose cloud, sizes, the cap below which minima are kept.
Result<Context> MakeContext(const MotionDatabase& db, const TransitionFinderParams& params) {
  MG_RETURN_IF_ERROR(ValidateParams(db, params));
  Context ctx;
  ctx.db = &db;
  ctx.params = &params;
  auto cloud = BuildPoseCloud(db);
  if (!cloud.ok()) return FinderError(cloud.error());
  ctx.cloud = std::move(cloud.value());
  ctx.n = ctx.cloud.num_frames;
  ctx.k = params.window_frames;
  // The diagonal (a == b, zero cost) is always trivial.
  ctx.exclude = std::max(1, params.exclude_diagonal_frames < 0 ? params.window_frames : params.exclude_diagonal_frames);
  ctx.length = ctx.cloud.characteristic_length;
  const double cap_rel = params.threshold ? *params.threshold : AutoThresholdCap(params.window_frames, params.max_blend_scale);
  ctx.cap_d = static_cast<float>(cap_rel * cap_rel);
  return ctx;
}

bool UseDense(const Context& ctx, const TransitionFinderParams& params) {
  return params.mode == TransitionFinderParams::Mode::kDense ||
         (params.mode == TransitionFinderParams::Mode::kAuto && ctx.n <= params.dense_limit_frames);
}

Result<TransitionMinima> MinimaIn(const Context& ctx, const MinimaShard& shard,
                                  const std::function<void(double)>& progress, const std::atomic<bool>* cancel) {
  if (shard.count < 1 || shard.index < 0 || shard.index >= shard.count)
    return MakeError(ErrorCode::kInvalidArgument, "transitions: shard: expected 0 <= index < count, got " +
                                                      std::to_string(shard.index) + "/" + std::to_string(shard.count));
  auto kernel = DistanceKernel::Create(ctx.cloud, ctx.k);
  if (!kernel.ok()) return FinderError(kernel.error());
  TransitionMinima out;
  out.num_frames = ctx.n;
  out.shard = shard;
  const bool dense = UseDense(ctx, *ctx.params);
  out.mode_used = dense ? "dense" : "candidates";
  if (dense) {
    kernel->PackColumns(ctx.params->num_threads);
    MG_RETURN_IF_ERROR(RunDense(ctx, kernel.value(), shard, progress, cancel, &out.minima, &out.image,
                                &out.pairs_evaluated));
  } else {
    if (shard.count != 1)
      return MakeError(ErrorCode::kInvalidArgument,
                       "transitions: candidate mode (" + std::to_string(ctx.n) +
                           " frames) cannot be sharded: its neighbour search and descents need every window; "
                           "use the dense mode for a sharded build (--mode dense)");
    MG_RETURN_IF_ERROR(RunCandidates(ctx, kernel.value(), progress, cancel, &out.minima, &out.image,
                                     &out.pairs_evaluated, &out.feature_normalisation));
  }
  return out;
}

// The distance image of the minima search (squared distances, min-pooled, upper
// triangle) as relative costs, made symmetric.
void FinishImage(DistanceImage* image) {
  if (image->width <= 0) return;
  const int side = image->width;
  for (float& v : image->values) v = std::isfinite(v) ? static_cast<float>(std::sqrt(v)) : kInf;
  for (int r = 0; r < side; ++r)
    for (int c = r + 1; c < side; ++c) {
      float& x = image->values[static_cast<size_t>(r) * side + c];
      float& y = image->values[static_cast<size_t>(c) * side + r];
      x = y = std::min(x, y);
    }
}

// The transitions of the minima below select_below that the contact rule keeps, both
// directions, each with its blend window (cost and alignment still to come), and the
// costs of the minima the contact rule dropped.
struct Selection {
  std::vector<Transition> transitions;
  std::vector<float> minimum_cost;           // per transition: its minimum's cost
  std::vector<float> dropped_costs;          // minima dropped by the contact rule
  std::vector<float> no_room_costs;          // minima dropped for want of room for their blend
  std::vector<std::pair<int, int>> windows;  // (from, to) matched window starts of each transition
};

Selection SelectMinima(const Context& ctx, const std::vector<Minimum>& minima, const std::vector<float>& costs,
                       double select_below) {
  const TransitionFinderParams& params = *ctx.params;
  const int k = ctx.k;
  const bool check_contacts = params.require_contact_match && !params.contact_mask.empty();
  const PoseCloud& cloud = ctx.cloud;
  auto clip_frames = [&](int c) { return cloud.clip_offset[c + 1] - cloud.clip_offset[c]; };
  Selection out;
  for (size_t i = 0; i < minima.size(); ++i) {
    if (!(costs[i] < select_below)) continue;
    const int a = minima[i].a, b = minima[i].b;
    // The blend window (blend_window.h): the matched windows a.., b.. extended on both
    // clips at once; the ends leave one frame after the window for the arriving side.
    const int clip_a = cloud.frame_clip[a], clip_b = cloud.frame_clip[b];
    const int extra = BlendFrames(costs[i], k, kAutoThresholdMax, params.max_blend_scale) - k;
    const auto ext = ExtendWindow(extra, std::min(a - cloud.clip_offset[clip_a], b - cloud.clip_offset[clip_b]),
                                  std::min(cloud.clip_offset[clip_a + 1] - (a + k), cloud.clip_offset[clip_b + 1] - (b + k)) - 1);
    if (!ext) {  // no room for a blend long enough for this cost
      out.no_room_costs.push_back(costs[i]);
      continue;
    }
    const int wa = a - ext->before, wb = b - ext->before, window = k + ext->before + ext->after;
    if (check_contacts) {
      const auto& mask = params.contact_mask;
      if (mask[wa] != mask[wb] || mask[wa + window - 1] != mask[wb + window - 1]) {
        out.dropped_costs.push_back(costs[i]);
        continue;
      }
    }
    for (int dir = 0; dir < 2; ++dir) {
      const int from = dir == 0 ? a : b, to = dir == 0 ? b : a;        // matched window starts
      const int wfrom = dir == 0 ? wa : wb, wto = dir == 0 ? wb : wa;  // blend window starts
      const int from_clip = cloud.frame_clip[from], to_clip = cloud.frame_clip[to];
      const int i_local = wfrom - cloud.clip_offset[from_clip];
      const int j_local = wto - cloud.clip_offset[to_clip] + window - 1;
      if (i_local + window > clip_frames(from_clip) || j_local + 1 >= clip_frames(to_clip)) continue;
      Transition t;
      t.from_clip = from_clip;
      t.from_frame = i_local;
      t.to_clip = to_clip;
      t.to_frame = j_local;
      t.window = window;
      out.transitions.push_back(t);
      out.minimum_cost.push_back(costs[i]);
      out.windows.emplace_back(from, to);
    }
  }
  return out;
}

// Exact cost and alignment of the pool's transitions with from <= minimum_cost < below,
// from the reference (independent pairs: in parallel, stored by index); a failed one
// gets a NaN cost and the first error in order is the one returned.
Status ReferenceCosts(const PoseCloud& cloud, double from, double below, BelowCapTransitions* pool) {
  std::vector<size_t> todo;
  for (size_t s = 0; s < pool->transitions.size(); ++s)
    if (pool->minimum_cost[s] >= from && pool->minimum_cost[s] < below) todo.push_back(s);
  std::vector<Status> ref_status(todo.size());
  ParallelFor(pool->num_threads, todo.size(), 256, [&](const ParallelChunk& chunk) {
    for (size_t i = chunk.begin; i < chunk.end; ++i) {
      const size_t s = todo[i];
      auto ref = ReferenceWindowDistance(cloud, pool->windows[s].first, pool->windows[s].second, pool->window_frames);
      if (!ref.ok()) {
        ref_status[i] = ref.error();
        pool->transitions[s].cost = std::numeric_limits<float>::quiet_NaN();
        continue;
      }
      pool->transitions[s].cost = static_cast<float>(ref->cost);
      pool->transitions[s].align = ref->align;
    }
  });
  pool->costed_below = std::max(pool->costed_below, below);
  for (const Status& st : ref_status)
    if (!st.ok()) return FinderError(st.error());
  return Status::Ok();
}

// The selection sorted like the result (SelectBelow's filter keeps the order), with
// every minimum's cost: what the threshold chooses among.
BelowCapTransitions SortedPool(Selection sel, std::vector<float> costs, double length, double cap) {
  std::vector<size_t> order(sel.transitions.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](size_t x, size_t y) { return TransitionLess(sel.transitions[x], sel.transitions[y]); });
  std::vector<Transition> sorted;
  std::vector<float> sorted_cost;
  std::vector<std::pair<int, int>> sorted_windows;
  sorted.reserve(order.size());
  sorted_cost.reserve(order.size());
  sorted_windows.reserve(order.size());
  for (size_t i : order) {
    sorted.push_back(sel.transitions[i]);
    sorted_cost.push_back(sel.minimum_cost[i]);
    sorted_windows.push_back(sel.windows[i]);
  }
  BelowCapTransitions pool;
  pool.transitions = std::move(sorted);
  pool.minimum_cost = std::move(sorted_cost);
  pool.minima_cost = std::move(costs);
  pool.dropped_cost = std::move(sel.dropped_costs);
  pool.no_room_cost = std::move(sel.no_room_costs);
  pool.length = length;
  pool.cap = cap;
  pool.windows = std::move(sorted_windows);
  return pool;
}

// Moves the pose cloud out of ctx when it keeps the pool (keep_below_cap).
Result<TransitionFinderResult> Select(Context& ctx, TransitionMinima found,
                                      const std::function<void(double)>& progress) {
  const TransitionFinderParams& params = *ctx.params;
  TransitionFinderResult result;
  result.mode_used = found.mode_used;
  result.pairs_evaluated = found.pairs_evaluated;
  result.feature_normalisation = std::move(found.feature_normalisation);
  result.image = std::move(found.image);
  FinishImage(&result.image);
  // Candidate mode budgets its minima as it searches; dense mode only when asked.
  if (const int takes = TakesPerFamily(params, /*dense=*/true); found.mode_used == "dense" && takes > 0) {
    auto family = FirstPassFamilies(ctx);
    if (!family.ok()) return family.error();
    if (!family->empty()) KeepOnly(TakeBudget(ctx, *family, takes, found.minima), &found.minima);
  }
  const std::vector<Minimum>& minima = found.minima;

  // Threshold.
  std::vector<float> costs(minima.size());
  for (size_t i = 0; i < minima.size(); ++i) costs[i] = static_cast<float>(std::sqrt(minima[i].d));
  result.local_minima = static_cast<int>(minima.size());
  const bool keep = !params.threshold && params.keep_below_cap;
  if (params.threshold) {
    result.threshold_used = *params.threshold;
    result.threshold_mode = "fixed";
  } else {
    AutoThreshold at = ResolveAutoThreshold(costs, ctx.n);
    result.threshold_used = at.threshold;
    result.threshold_mode = std::move(at.description);
  }

  // Filter (contact rule), both directions, exact cost and alignment from the
  // reference. For a second auto stage (keep_below_cap), everything below the cap.
  const double cap = AutoThresholdCap(ctx.k, params.max_blend_scale);
  Selection sel = SelectMinima(ctx, minima, costs, keep ? std::max(result.threshold_used, cap) : result.threshold_used);
  BelowCapTransitions pool = SortedPool(std::move(sel), std::move(costs), ctx.length, cap);
  pool.window_frames = ctx.k;
  pool.num_threads = params.num_threads;
  // The reference for the transitions taken now; a second stage adds the rest it takes.
  MG_RETURN_IF_ERROR(ReferenceCosts(ctx.cloud, -std::numeric_limits<double>::infinity(),
                                    keep ? result.threshold_used : std::numeric_limits<double>::infinity(), &pool));
  SelectBelow(pool, result.threshold_used, &result);
  if (keep) {
    pool.reference = std::make_shared<const PoseCloud>(std::move(ctx.cloud));
    result.below_cap = std::move(pool);
  }
  if (progress) progress(1.0);
  return result;
}

}  // namespace

Status ApplySecondThreshold(TransitionFinderResult* result, const AutoThreshold& second) {
  if (!result->below_cap) return Status::Ok();
  const double first = result->threshold_used;
  result->threshold_mode += "; " + second.description;
  BelowCapTransitions& pool = *result->below_cap;
  const double t = std::clamp(second.threshold, first, std::max(first, pool.cap));
  const Status costed = pool.reference ? ReferenceCosts(*pool.reference, pool.costed_below, t, &pool) : Status::Ok();
  SelectBelow(pool, t, result);
  result->below_cap.reset();
  return costed;
}

Result<TransitionMinima> FindTransitionMinima(const MotionDatabase& db, const TransitionFinderParams& params,
                                              const MinimaShard& shard, const std::function<void(double)>& progress,
                                              const std::atomic<bool>* cancel) {
  auto ctx = MakeContext(db, params);
  if (!ctx.ok()) return ctx.error();
  return MinimaIn(ctx.value(), shard, progress, cancel);
}

Result<TransitionFinderResult> SelectTransitions(const MotionDatabase& db, const TransitionFinderParams& params,
                                                 std::vector<TransitionMinima> shards,
                                                 const std::function<void(double)>& progress) {
  auto ctx_or = MakeContext(db, params);
  if (!ctx_or.ok()) return ctx_or.error();
  Context& ctx = ctx_or.value();
  if (shards.empty()) return MakeError(ErrorCode::kInvalidArgument, "transitions: no minima shards");
  const int count = shards.front().shard.count;
  std::vector<int> seen(static_cast<size_t>(std::max(count, 1)), 0);
  for (const TransitionMinima& m : shards) {
    if (m.shard.count != count || m.shard.index < 0 || m.shard.index >= count)
      return MakeError(ErrorCode::kInvalidArgument, "transitions: shard " + std::to_string(m.shard.index) + "/" +
                                                        std::to_string(m.shard.count) + " is not one of " +
                                                        std::to_string(count));
    if (seen[m.shard.index]++)
      return MakeError(ErrorCode::kInvalidArgument,
                       "transitions: shard " + std::to_string(m.shard.index) + "/" + std::to_string(count) + " given twice");
    if (m.num_frames != ctx.n)
      return MakeError(ErrorCode::kInvalidArgument, "transitions: shard " + std::to_string(m.shard.index) + " has " +
                                                        std::to_string(m.num_frames) + " frames, expected " +
                                                        std::to_string(ctx.n));
    if (m.mode_used != shards.front().mode_used)
      return MakeError(ErrorCode::kInvalidArgument, "transitions: shards of different modes (" + m.mode_used +
                                                        ", " + shards.front().mode_used + ")");
  }
  for (int i = 0; i < count; ++i)
    if (!seen[i])
      return MakeError(ErrorCode::kInvalidArgument,
                       "transitions: shard " + std::to_string(i) + "/" + std::to_string(count) + " missing");
  // One shard's minima are sorted by (a, b); the union, sorted, is what one run finds.
  TransitionMinima all = std::move(shards.front());
  for (size_t s = 1; s < shards.size(); ++s) {
    all.minima.insert(all.minima.end(), shards[s].minima.begin(), shards[s].minima.end());
    all.pairs_evaluated += shards[s].pairs_evaluated;
    if (all.image.width == 0) all.image = std::move(shards[s].image);
    else if (shards[s].image.width == all.image.width)
      for (size_t i = 0; i < all.image.values.size(); ++i)
        all.image.values[i] = std::min(all.image.values[i], shards[s].image.values[i]);
  }
  if (shards.size() > 1)
    std::sort(all.minima.begin(), all.minima.end(),
              [](const Minimum& x, const Minimum& y) { return x.a != y.a ? x.a < y.a : x.b < y.b; });
  all.shard = {0, 1};
  return Select(ctx, std::move(all), progress);
}

Result<TransitionFinderResult> FindTransitions(const MotionDatabase& db, const TransitionFinderParams& params,
                                               const std::function<void(double)>& progress,
                                               const std::atomic<bool>* cancel) {
  const auto start = std::chrono::steady_clock::now();
  auto ctx = MakeContext(db, params);
  if (!ctx.ok()) return ctx.error();
  auto minima = MinimaIn(ctx.value(), MinimaShard{}, progress, cancel);
  if (!minima.ok()) return minima.error();
  auto result = Select(ctx.value(), std::move(minima).value(), progress);
  if (result.ok()) result->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace mg::graph
