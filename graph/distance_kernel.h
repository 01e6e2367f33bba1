// DistanceKernel: the fast path for the aligned window distance D(a, b) of
// window_distance.h, for whole blocks of window pairs at once (GEMMs), in float.
//
// Derivation (same notation as window_distance.h; frames f = a + t, g = b + t).
// Centre every frame on its own weighted mean: horizontal c_f = sum_p w_p h_fp,
// height ybar_f = sum_p w_p y_fp, and u_fp = h_fp - c_f, v_fp = y_fp - ybar_f.
// Inside a window the frame centres drift: d_t = c_{a+t} - cbar_a (cbar_a = mean of
// c over the window), e_t = ybar_{a+t} - m_a (m_a = mean height). Because
// sum_p w_p u_fp = 0 and sum_p w_p = 1, every cross term vanishes and
//   A' = 1/k [ sum_t S1(a+t, b+t) + sum_t d_t . d'_t ]
//   B' = 1/k [ sum_t S2(a+t, b+t) + sum_t d_t x d'_t ]      (x z' - z x')
//   H_a = 1/k sum_t (U_{a+t} + |d_t|^2),  U_f = sum_p w_p |u_fp|^2
//   vertical = V_a + V_b - 2/k [ sum_t S3(a+t, b+t) + sum_t e_t e'_t ] + (m_a - m_b)^2
//   V_a = 1/k sum_t (W_{a+t} + e_t^2),  W_f = sum_p w_p v_fp^2
//   D = H_a + H_b - 2 sqrt(A'^2 + B'^2) + vertical
// with the frame-pair products (GEMMs over all frames f, g; q = sqrt(w) u):
//   S1(f, g) = sum_p w_p u_fp . u_gp  = [q_x q_z]_f . [q_x q_z]_g     (inner dim 2P)
//   S2(f, g) = sum_p w_p (u_x u_z' - u_z u_x') = [q_x q_z]_f . [q_z -q_x]_g  (2P)
//   S3(f, g) = sum_p w_p v_fp v_gp                                      (P)
// and the window-pair products sum_t d.d', d x d', e e' (GEMMs over window starts,
// inner dims 2k, 2k, k). The window sums of S are sums along diagonals.
//
// Precision. Every float quantity is a coordinate in body lengths relative to its own
// frame or window (never "metres from the origin", never in the file's unit), so nothing cancels except
// the final H_a + H_b - 2 sqrt(...), which is inherent. The per-frame and per-window
// centring is done in double. Measured against ReferenceWindowDistance on real CMU
// clips: see tests/graph/distance_kernel_test.cc (relative cost error ~1e-4 or
// better; the absolute error of D is ~1e-6 of the window's second moments).
//
// Memory: the precomputed matrices are O(N (P + k)); ComputeBlock needs a workspace
// of O(rows x column_block), independent of N.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/result.h"
#include "graph/pose_cloud.h"

namespace mg::graph {

// Which code ComputeBlock runs. kEigen: Eigen's GEMMs and array expressions, the
// reference. kAvx2: AVX2 code (x86-64-v3, chosen at run time; FMA is not used) that
// performs for every entry exactly the float operations Eigen 3.4's SSE code performs,
// in the same order: Eigen's per-entry summation order of its GEMM blocks (its cache
// blocking, micro-kernel remainders), and its sqrt (the rsqrt estimate and a Newton
// step where its array loop runs in packets, the exact sqrt in the scalar head and tail
// of each row), so the output is bit-for-bit Eigen's (tests/graph/distance_kernel_test.cc)
// and the graph does not depend on which path ran; about 2x faster. Only built where
// the library's Eigen is that SSE code (x86-64 without AVX or FMA: the portable
// x86-64-v2 build, not MOGRAPH_NATIVE). kAvx512: the same with the GEMMs 16 columns
// wide (AVX-512F/VL, chosen at run time), the same bits. kAuto: the widest supported.
enum class DistanceBlockPath { kAuto, kEigen, kAvx2, kAvx512 };

class DistanceKernel {
 public:
  using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  // Scratch buffers of one thread; reused across calls, grown on demand.
  struct Workspace {
    RowMatrix s1, s2, s3;   // frame-pair products of one column block
    RowMatrix t1, t2, t3;   // window-pair products of one column block
    Eigen::ArrayXf acc1, acc2, acc3;
    std::vector<float> pack;  // kAvx2 / kAvx512: the column side of one product, in panels of 8 / 16
  };

  // Whether this build and CPU can run `path` (kAuto and kEigen always).
  static bool Supported(DistanceBlockPath path);
  // The path kAuto runs.
  static DistanceBlockPath AutoPath();

  // Precomputes the centred per-frame and per-window data. Fails (kInvalidArgument)
  // on k < 1 or an empty cloud.
  static Result<DistanceKernel> Create(const PoseCloud& cloud, int window_frames);

  int num_frames() const { return n_; }
  int window_frames() const { return k_; }
  int num_points() const { return np_; }
  double characteristic_length() const { return length_; }
  // Window starting at global frame a lies inside one clip.
  bool valid(int a) const { return a >= 0 && a < n_ && valid_[a] != 0; }

  // D(a, b) (body lengths^2: coordinates are divided by the cloud's characteristic
  // length before anything is rounded to float) for a in [r0, r1), b in [c0, c1), written to
  // out[(a - r0) * stride + (b - c0)]; +inf where either window is not valid().
  // 0 <= r0 <= r1 <= num_frames(), same for columns. Thread-safe for distinct
  // workspaces.
  // `path` as above (an unsupported one runs kEigen).
  void ComputeBlock(int r0, int r1, int c0, int c1, float* out, std::ptrdiff_t stride, Workspace* ws,
                    DistanceBlockPath path = DistanceBlockPath::kAuto) const;

  // The same maths for one pair (dot products, no GEMM): for sparse pairs
  // (candidate mode). +inf when either window is not valid().
  float PairDistance(int a, int b) const;

  // Packs the column side of every product once for the kAvx512 path (panels of 16
  // frames or windows, on up to num_threads threads; ~the size of the precomputed
  // matrices): ComputeBlock then skips its own packing for column blocks starting at a
  // multiple of 16 (the finder's tiles). Without it, or on other paths, nothing changes;
  // the floats are the same either way. Not thread-safe with ComputeBlock.
  void PackColumns(int num_threads);

  // Only the six matrix products ComputeBlock performs for this block (same shapes,
  // same precision), nothing else: the benchmark's GEMM baseline.
  void GemmOnly(int r0, int r1, int c0, int c1, Workspace* ws) const;

  // Column block width used by ComputeBlock (frames).
  static constexpr int kColumnBlock = 512;

 private:
  void ComputeBlockEigen(int r0, int r1, int c0, int c1, float* out, std::ptrdiff_t stride, Workspace* ws) const;
  void ComputeBlockSimd(int r0, int r1, int c0, int c1, float* out, std::ptrdiff_t stride, Workspace* ws,
                        bool avx512) const;

  int n_ = 0, k_ = 1, np_ = 0;
  double length_ = 1;
  // Frame data, (n + k - 1) rows: the last k - 1 rows are zero padding so that
  // blocks ending at n need no special case.
  RowMatrix hq_;   // [sqrt(w) u_x | sqrt(w) u_z]     2P
  RowMatrix hb_;   // [sqrt(w) u_z | -sqrt(w) u_x]    2P
  RowMatrix vq_;   // sqrt(w) v                       P
  // Window data, n rows (zero for invalid windows).
  RowMatrix wd_;   // [d_x | d_z]   2k
  RowMatrix wdb_;  // [d_z | -d_x]  2k
  RowMatrix we_;   // e             k
  // PackColumns' panels of hq_ .. we_ (empty until then).
  struct ColumnPanels {
    std::vector<float> hq, hb, vq, wd, wdb, we;
  };
  ColumnPanels panels16_;
  std::vector<float> hs_, vs_, mh_, penalty_;  // H_a, V_a, m_a; penalty 0 or +inf per window
  std::vector<uint8_t> valid_;
};

}  // namespace mg::graph
