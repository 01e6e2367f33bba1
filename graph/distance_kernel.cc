#include "graph/distance_kernel.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace mg::graph {
namespace {

using ConstArrayMap = Eigen::Map<const Eigen::ArrayXf>;
using ArrayMap = Eigen::Map<Eigen::ArrayXf>;
using MatrixMap = Eigen::Map<DistanceKernel::RowMatrix>;

// A row-major R x C view into a workspace buffer, growing it when needed.
MatrixMap View(DistanceKernel::RowMatrix& storage, int rows, int cols) {
  if (storage.size() < static_cast<Eigen::Index>(rows) * cols) storage.resize(rows, cols);
  return MatrixMap(storage.data(), rows, cols);
}

}  // namespace

Result<DistanceKernel> DistanceKernel::Create(const PoseCloud& cloud, int window_frames) {
  if (window_frames < 1)
    return MakeError(ErrorCode::kInvalidArgument,
                     "distance kernel: expected window_frames >= 1, got " + std::to_string(window_frames));
  if (cloud.num_frames < 1 || cloud.num_points() < 1)
    return MakeError(ErrorCode::kInvalidArgument, "distance kernel: the pose cloud is empty");
  DistanceKernel kern;
  const int n = cloud.num_frames, np = cloud.num_points(), k = window_frames;
  kern.n_ = n;
  kern.k_ = k;
  kern.np_ = np;
  kern.length_ = cloud.characteristic_length;
  kern.hq_ = RowMatrix::Zero(n + k - 1, 2 * np);
  kern.hb_ = RowMatrix::Zero(n + k - 1, 2 * np);
  kern.vq_ = RowMatrix::Zero(n + k - 1, np);
  std::vector<double> cx(n), cz(n), cy(n), u2(n), v2(n);
  const std::vector<double>& w = cloud.points.weight;
  // Coordinates in body lengths from here on: the float products then see the same
  // numbers whatever the file's unit, so a clip in cm and the same clip in inches give
  // the same distances (and the same transitions), not merely close ones.
  const double inv_length = cloud.characteristic_length > 0 ? 1.0 / cloud.characteristic_length : 1.0;
  std::vector<double> frame(3 * static_cast<size_t>(np));
  for (int f = 0; f < n; ++f) {
    double sx = 0, sy = 0, sz = 0;
    for (int p = 0; p < np; ++p) {
      const double* in = cloud.point(f, p);
      double* q = frame.data() + 3 * p;
      for (int c = 0; c < 3; ++c) q[c] = in[c] * inv_length;
      sx += w[p] * q[0];
      sy += w[p] * q[1];
      sz += w[p] * q[2];
    }
    cx[f] = sx;
    cy[f] = sy;
    cz[f] = sz;
    double su = 0, sv = 0;
    for (int p = 0; p < np; ++p) {
      const double* q = frame.data() + 3 * p;
      const double ux = q[0] - sx, uz = q[2] - sz, v = q[1] - sy, sw = std::sqrt(w[p]);
      kern.hq_(f, p) = static_cast<float>(sw * ux);
      kern.hq_(f, np + p) = static_cast<float>(sw * uz);
      kern.hb_(f, p) = static_cast<float>(sw * uz);
      kern.hb_(f, np + p) = static_cast<float>(-sw * ux);
      kern.vq_(f, p) = static_cast<float>(sw * v);
      su += w[p] * (ux * ux + uz * uz);
      sv += w[p] * v * v;
    }
    u2[f] = su;
    v2[f] = sv;
  }
  kern.wd_ = RowMatrix::Zero(n, 2 * k);
  kern.wdb_ = RowMatrix::Zero(n, 2 * k);
  kern.we_ = RowMatrix::Zero(n, k);
  kern.hs_.assign(n, 0.0f);
  kern.vs_.assign(n, 0.0f);
  kern.mh_.assign(n, 0.0f);
  kern.penalty_.assign(n, std::numeric_limits<float>::infinity());
  kern.valid_.assign(n, 0);
  for (int a = 0; a + k <= n; ++a) {
    if (!cloud.WindowInside(a, k)) continue;
    double mx = 0, mz = 0, my = 0;
    for (int t = 0; t < k; ++t) {
      mx += cx[a + t];
      mz += cz[a + t];
      my += cy[a + t];
    }
    mx /= k;
    mz /= k;
    my /= k;
    double h = 0, v = 0;
    for (int t = 0; t < k; ++t) {
      const double dx = cx[a + t] - mx, dz = cz[a + t] - mz, e = cy[a + t] - my;
      kern.wd_(a, t) = static_cast<float>(dx);
      kern.wd_(a, k + t) = static_cast<float>(dz);
      kern.wdb_(a, t) = static_cast<float>(dz);
      kern.wdb_(a, k + t) = static_cast<float>(-dx);
      kern.we_(a, t) = static_cast<float>(e);
      h += u2[a + t] + dx * dx + dz * dz;
      v += v2[a + t] + e * e;
    }
    kern.hs_[a] = static_cast<float>(h / k);
    kern.vs_[a] = static_cast<float>(v / k);
    kern.mh_[a] = static_cast<float>(my);
    kern.penalty_[a] = 0.0f;
    kern.valid_[a] = 1;
  }
  return kern;
}

void DistanceKernel::GemmOnly(int r0, int r1, int c0, int c1, Workspace* ws) const {
  const int rows = r1 - r0;
  if (rows <= 0 || c1 <= c0) return;
  const int frame_rows = rows + k_ - 1;
  for (int cb0 = c0; cb0 < c1; cb0 += kColumnBlock) {
    const int cw = std::min(kColumnBlock, c1 - cb0);
    const int frame_cols = cw + k_ - 1;
    View(ws->s1, frame_rows, frame_cols).noalias() =
        hq_.middleRows(r0, frame_rows) * hq_.middleRows(cb0, frame_cols).transpose();
    View(ws->s2, frame_rows, frame_cols).noalias() =
        hq_.middleRows(r0, frame_rows) * hb_.middleRows(cb0, frame_cols).transpose();
    View(ws->s3, frame_rows, frame_cols).noalias() =
        vq_.middleRows(r0, frame_rows) * vq_.middleRows(cb0, frame_cols).transpose();
    View(ws->t1, rows, cw).noalias() = wd_.middleRows(r0, rows) * wd_.middleRows(cb0, cw).transpose();
    View(ws->t2, rows, cw).noalias() = wd_.middleRows(r0, rows) * wdb_.middleRows(cb0, cw).transpose();
    View(ws->t3, rows, cw).noalias() = we_.middleRows(r0, rows) * we_.middleRows(cb0, cw).transpose();
  }
}

void DistanceKernel::ComputeBlock(int r0, int r1, int c0, int c1, float* out, std::ptrdiff_t stride,
                                  Workspace* ws) const {
  const int rows = r1 - r0;
  if (rows <= 0 || c1 <= c0) return;
  const int k = k_;
  const int frame_rows = rows + k - 1;
  const float inv_k = 1.0f / static_cast<float>(k);
  const float inf = std::numeric_limits<float>::infinity();
  if (ws->acc1.size() < kColumnBlock) {
    ws->acc1.resize(kColumnBlock);
    ws->acc2.resize(kColumnBlock);
    ws->acc3.resize(kColumnBlock);
  }
  for (int cb0 = c0; cb0 < c1; cb0 += kColumnBlock) {
    const int cw = std::min(kColumnBlock, c1 - cb0);
    const int frame_cols = cw + k - 1;
    MatrixMap s1 = View(ws->s1, frame_rows, frame_cols);
    MatrixMap s2 = View(ws->s2, frame_rows, frame_cols);
    MatrixMap s3 = View(ws->s3, frame_rows, frame_cols);
    MatrixMap t1 = View(ws->t1, rows, cw);
    MatrixMap t2 = View(ws->t2, rows, cw);
    MatrixMap t3 = View(ws->t3, rows, cw);
    s1.noalias() = hq_.middleRows(r0, frame_rows) * hq_.middleRows(cb0, frame_cols).transpose();
    s2.noalias() = hq_.middleRows(r0, frame_rows) * hb_.middleRows(cb0, frame_cols).transpose();
    s3.noalias() = vq_.middleRows(r0, frame_rows) * vq_.middleRows(cb0, frame_cols).transpose();
    t1.noalias() = wd_.middleRows(r0, rows) * wd_.middleRows(cb0, cw).transpose();
    t2.noalias() = wd_.middleRows(r0, rows) * wdb_.middleRows(cb0, cw).transpose();
    t3.noalias() = we_.middleRows(r0, rows) * we_.middleRows(cb0, cw).transpose();

    auto acc1 = ws->acc1.head(cw);
    auto acc2 = ws->acc2.head(cw);
    auto acc3 = ws->acc3.head(cw);
    const ConstArrayMap hs_b(hs_.data() + cb0, cw), vs_b(vs_.data() + cb0, cw), m_b(mh_.data() + cb0, cw),
        pen_b(penalty_.data() + cb0, cw);
    const std::ptrdiff_t diag = frame_cols + 1;  // step along a diagonal of s1..s3
    for (int i = 0; i < rows; ++i) {
      const int a = r0 + i;
      ArrayMap o(out + i * stride + (cb0 - c0), cw);
      if (!valid_[a]) {
        o.setConstant(inf);
        continue;
      }
      // Window sums along the diagonals: sum_t S(a + t, b + t).
      const float* p1 = s1.data() + static_cast<std::ptrdiff_t>(i) * frame_cols;
      const float* p2 = s2.data() + static_cast<std::ptrdiff_t>(i) * frame_cols;
      const float* p3 = s3.data() + static_cast<std::ptrdiff_t>(i) * frame_cols;
      const std::ptrdiff_t ti = static_cast<std::ptrdiff_t>(i) * cw;
      acc1 = ConstArrayMap(p1, cw) + ConstArrayMap(t1.data() + ti, cw);
      acc2 = ConstArrayMap(p2, cw) + ConstArrayMap(t2.data() + ti, cw);
      acc3 = ConstArrayMap(p3, cw) + ConstArrayMap(t3.data() + ti, cw);
      for (int t = 1; t < k; ++t) {
        acc1 += ConstArrayMap(p1 + t * diag, cw);
        acc2 += ConstArrayMap(p2 + t * diag, cw);
        acc3 += ConstArrayMap(p3 + t * diag, cw);
      }
      const float base_a = hs_[a] + vs_[a];
      const float m_a = mh_[a];
      o = ((base_a + hs_b + vs_b) - (2 * inv_k) * ((acc1.square() + acc2.square()).sqrt() + acc3) +
           (m_b - m_a).square())
              .max(0.0f) +
          pen_b;
    }
  }
}

float DistanceKernel::PairDistance(int a, int b) const {
  if (!valid(a) || !valid(b)) return std::numeric_limits<float>::infinity();
  float s1 = wd_.row(a).dot(wd_.row(b));
  float s2 = wd_.row(a).dot(wdb_.row(b));
  float s3 = we_.row(a).dot(we_.row(b));
  for (int t = 0; t < k_; ++t) {
    s1 += hq_.row(a + t).dot(hq_.row(b + t));
    s2 += hq_.row(a + t).dot(hb_.row(b + t));
    s3 += vq_.row(a + t).dot(vq_.row(b + t));
  }
  const float inv_k = 1.0f / static_cast<float>(k_);
  const float dm = mh_[a] - mh_[b];
  const float d = hs_[a] + hs_[b] + vs_[a] + vs_[b] - 2 * inv_k * (std::sqrt(s1 * s1 + s2 * s2) + s3) + dm * dm;
  return std::max(d, 0.0f);
}

}  // namespace mg::graph
