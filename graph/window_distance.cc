#include "graph/window_distance.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace mg::graph {
namespace {

Status CheckWindows(const PoseCloud& cloud, int a, int b, int k) {
  if (k < 1) return MakeError(ErrorCode::kInvalidArgument, "window distance: expected k >= 1, got " + std::to_string(k));
  for (int s : {a, b})
    if (!cloud.WindowInside(s, k))
      return MakeError(ErrorCode::kInvalidArgument,
                       "window distance: the window of " + std::to_string(k) + " frames starting at global frame " +
                           std::to_string(s) + " does not lie inside one clip (" + std::to_string(cloud.num_frames) +
                           " frames)");
  return Status::Ok();
}

struct Moments {
  double mean_a[2] = {0, 0}, mean_b[2] = {0, 0};  // weighted mean (x, z) of each window
  double A = 0, B = 0;                            // A', B' of the file comment
  double H_a = 0, H_b = 0;                        // centred horizontal second moments
  double vertical = 0;                            // sum w (y - y')^2
};

// w_p / k per point, divided once per window pair instead of once per frame and point
// (the same quotients, so the same sums).
class WeightsOverK {
 public:
  WeightsOverK(const std::vector<double>& w, int k) {
    const size_t np = w.size();
    if (np > kInline) large_.resize(np);
    double* out = np > kInline ? large_.data() : inline_;
    for (size_t p = 0; p < np; ++p) out[p] = w[p] / k;
    data_ = out;
  }
  WeightsOverK(const WeightsOverK&) = delete;  // data_ may point into the object itself
  WeightsOverK& operator=(const WeightsOverK&) = delete;
  double operator[](int p) const { return data_[p]; }

 private:
  static constexpr size_t kInline = 64;
  double inline_[kInline];
  std::vector<double> large_;
  const double* data_ = nullptr;
};

// Windows as point arrays: frame t, point p at a + 3 (t np + p).
Moments ComputeMoments(const double* a, const double* b, const std::vector<double>& w, int k) {
  Moments m;
  const int np = static_cast<int>(w.size());
  const WeightsOverK wk(w, k);
  for (int t = 0; t < k; ++t)
    for (int p = 0; p < np; ++p) {
      const double* pa = a + 3 * (static_cast<size_t>(t) * np + p);
      const double* pb = b + 3 * (static_cast<size_t>(t) * np + p);
      const double wt = wk[p];
      m.mean_a[0] += wt * pa[0];
      m.mean_a[1] += wt * pa[2];
      m.mean_b[0] += wt * pb[0];
      m.mean_b[1] += wt * pb[2];
    }
  for (int t = 0; t < k; ++t)
    for (int p = 0; p < np; ++p) {
      const double* pa = a + 3 * (static_cast<size_t>(t) * np + p);
      const double* pb = b + 3 * (static_cast<size_t>(t) * np + p);
      const double wt = wk[p];
      const double xa = pa[0] - m.mean_a[0], za = pa[2] - m.mean_a[1];
      const double xb = pb[0] - m.mean_b[0], zb = pb[2] - m.mean_b[1];
      m.A += wt * (xa * xb + za * zb);
      m.B += wt * (xa * zb - za * xb);
      m.H_a += wt * (xa * xa + za * za);
      m.H_b += wt * (xb * xb + zb * zb);
      const double dy = pa[1] - pb[1];
      m.vertical += wt * dy * dy;
    }
  return m;
}

Moments ComputeMoments(const PoseCloud& cloud, int a, int b, int k) {
  return ComputeMoments(cloud.point(a, 0), cloud.point(b, 0), cloud.points.weight, k);
}

}  // namespace

Result<WindowMatch> ReferenceWindowDistance(const PoseCloud& cloud, int a, int b, int k) {
  MG_RETURN_IF_ERROR(CheckWindows(cloud, a, b, k));
  const Moments m = ComputeMoments(cloud, a, b, k);
  WindowMatch out;
  // atan2 resolves the quadrant; A' = B' = 0 (degenerate, e.g. all points on the
  // vertical axis) gives theta = 0, which is as good as any angle then.
  out.align.theta = std::atan2(m.B, m.A);
  core::FloorTransform rot{out.align.theta, 0, 0};
  const Eigen::Vector2d moved = core::Apply(rot, Eigen::Vector2d(m.mean_b[0], m.mean_b[1]));
  out.align.tx = m.mean_a[0] - moved.x();
  out.align.tz = m.mean_a[1] - moved.y();
  const int np = cloud.num_points();
  const WeightsOverK wk(cloud.points.weight, k);
  // core::Apply(out.align, point b) with its cos and sin taken once for the window
  // pair, not once per point (core::ApplyWith: the same values, so the same sum;
  // window_distance_test checks it against core::Apply).
  const double c = std::cos(out.align.theta), s = std::sin(out.align.theta);
  double sum = 0;
  for (int t = 0; t < k; ++t)
    for (int p = 0; p < np; ++p) {
      const double* pa = cloud.point(a + t, p);
      const double* pb = cloud.point(b + t, p);
      const Eigen::Vector3d q = core::ApplyWith(out.align, c, s, Eigen::Vector3d(pb[0], pb[1], pb[2]));
      sum += wk[p] * (Eigen::Vector3d(pa[0], pa[1], pa[2]) - q).squaredNorm();
    }
  out.distance_sq = sum;
  out.cost = std::sqrt(sum) / cloud.characteristic_length;
  return out;
}

Result<double> ClosedFormWindowDistance(const PoseCloud& cloud, int a, int b, int k) {
  MG_RETURN_IF_ERROR(CheckWindows(cloud, a, b, k));
  return ClosedFormWindowDistance(cloud.point(a, 0), cloud.point(b, 0), cloud.points.weight, k);
}

double ClosedFormWindowDistance(const double* a, const double* b, const std::vector<double>& weights, int k) {
  const Moments m = ComputeMoments(a, b, weights, k);
  return std::max(0.0, m.H_a + m.H_b - 2 * std::hypot(m.A, m.B) + m.vertical);
}

}  // namespace mg::graph
