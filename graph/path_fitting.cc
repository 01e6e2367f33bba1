#include "graph/path_fitting.h"

#include <Eigen/Sparse>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "core/rotation.h"
#include "core/stitching.h"
#include "graph/motion_quality.h"
#include "graph/path_matching.h"
#include "graph/polyline.h"

namespace mg::graph {
namespace {

using Eigen::Vector2d;
constexpr double kDeg = std::numbers::pi / 180;

// t_f: the point of the path x_f is matched to (path_matching.h: the monotone
// matching the path measures use); *err gets the mean distance, *last_s the last
// frame's arc length.
std::vector<Vector2d> MatchPath(const std::vector<Vector2d>& x, const Polyline& pl, double bl, double* err,
                                double* last_s = nullptr) {
  PathMatch m = MatchPathMonotone(x, pl, bl);
  double sum = 0;
  for (double d : m.distance) sum += d;
  *err = x.empty() ? 0.0 : sum / x.size();
  if (last_s) *last_s = m.arc.empty() ? 0.0 : m.arc.back();
  return std::move(m.point);
}

// Running minimum over +-w, then a moving average over +-w.
std::vector<double> SmoothMin(const std::vector<double>& c, int w) {
  const int n = static_cast<int>(c.size());
  std::vector<double> m(n), out(n);
  for (int f = 0; f < n; ++f) {
    double v = 1;
    for (int k = std::max(0, f - w); k <= std::min(n - 1, f + w); ++k) v = std::min(v, c[k]);
    m[f] = v;
  }
  std::vector<double> pre(n + 1, 0);
  for (int f = 0; f < n; ++f) pre[f + 1] = pre[f] + m[f];
  for (int f = 0; f < n; ++f) {
    const int a = std::max(0, f - w), b = std::min(n - 1, f + w);
    out[f] = (pre[b + 1] - pre[a]) / (b - a + 1);
  }
  return out;
}

// Per frame, the factor by which d must shrink to keep the limits (1 = kept).
std::vector<double> LimitFactors(const std::vector<Vector2d>& x, const std::vector<Vector2d>& d, double eps,
                                 double max_offset, double max_step, double* worst) {
  const size_t n = x.size();
  std::vector<double> c(n, 1.0);
  *worst = 0;
  for (size_t f = 0; f < n; ++f) {
    const double o = d[f].norm() / max_offset;
    if (o > 1) c[f] = std::min(c[f], 1 / o);
    *worst = std::max(*worst, o);
    if (f + 1 < n) {
      const double step = (x[f + 1] - x[f]).norm();
      double allowed = eps * step;
      if (max_step > 0) allowed = std::min(allowed, std::max(0.0, max_step - step));
      const double dd = (d[f + 1] - d[f]).norm();
      const double r = allowed > 0 ? dd / allowed : (dd > 0 ? std::numeric_limits<double>::infinity() : 0.0);
      if (r > 1) {
        const double k = std::isfinite(r) ? 1 / r : 0.0;
        c[f] = std::min(c[f], k);
        c[f + 1] = std::min(c[f + 1], k);
      }
      *worst = std::max(*worst, r);
    }
  }
  return c;
}

constexpr double kPin = 1e8;  // the weight that holds a pinned frame (and a walk's end on the path's end)

bool ValidOptions(const PathFittingOptions& o) {
  return o.smooth_s > 0 && o.max_speed_change >= 0 && o.max_offset_bl > 0 && o.heading_window_s > 0 &&
         o.max_heading_deg >= 0 && o.max_turn_rate_deg_s >= 0 && o.iterations >= 1 && o.iterations <= 100 &&
         o.acceleration_slack >= 0 &&
         std::isfinite(o.smooth_s + o.max_speed_change + o.max_offset_bl + o.heading_window_s + o.max_heading_deg +
                       o.max_turn_rate_deg_s + o.max_step + o.acceleration_slack + o.acceleration_cap);
}

// I + mu D2^T D2 (D2: second differences over frames), with kPin on the diagonal of
// pinned frames and of the last one when the walk ends on the path's end.
Eigen::SparseMatrix<double> SmoothingMatrix(int n, double mu, const std::vector<char>& pin, bool to_end) {
  Eigen::SparseMatrix<double> A(n, n);
  std::vector<Eigen::Triplet<double>> tr;
  tr.reserve(9 * n);
  for (int f = 0; f < n; ++f) tr.emplace_back(f, f, pin[f] || (to_end && f == n - 1) ? kPin : 1.0);
  for (int f = 1; f + 1 < n; ++f) {
    const int idx[3] = {f - 1, f, f + 1};
    const double w[3] = {1, -2, 1};
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) tr.emplace_back(idx[a], idx[b], mu * w[a] * w[b]);
  }
  A.setFromTriplets(tr.begin(), tr.end());
  return A;
}

// The displacement map d (file units per frame): (I + mu D2^T D2) d = t - x per
// coordinate, t the walk's match on the path (first_match for the first iteration),
// re-matched to the displaced walk each iteration; 0 at pinned frames.
Result<std::vector<Vector2d>> Displacement(const std::vector<Vector2d>& x, const Polyline& pl, double bl, double mu,
                                           const std::vector<char>& pin, bool to_end, int iterations,
                                           std::vector<Vector2d> first_match) {
  const int n = static_cast<int>(x.size());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(SmoothingMatrix(n, mu, pin, to_end));
  if (solver.info() != Eigen::Success) return MakeError(ErrorCode::kInternal, "path fitting: factorisation failed");
  const Vector2d end_point = pl.points().back();
  std::vector<Vector2d> t = std::move(first_match);
  std::vector<Vector2d> d(n, Vector2d::Zero()), y = x;
  for (int it = 0; it < iterations; ++it) {
    if (it > 0) {
      double e = 0;
      t = MatchPath(y, pl, bl, &e);  // re-matched to the displaced walk
    }
    Eigen::VectorXd rx(n), rz(n);
    for (int f = 0; f < n; ++f) {
      rx[f] = pin[f] ? 0.0 : t[f].x() - x[f].x();
      rz[f] = pin[f] ? 0.0 : t[f].y() - x[f].y();
    }
    if (to_end) {
      rx[n - 1] = kPin * (end_point.x() - x[n - 1].x());
      rz[n - 1] = kPin * (end_point.y() - x[n - 1].y());
    }
    const Eigen::VectorXd dx = solver.solve(rx), dz = solver.solve(rz);
    for (int f = 0; f < n; ++f) {
      d[f] = Vector2d(dx[f], dz[f]);
      y[f] = x[f] + d[f];
    }
  }
  for (int f = 0; f < n; ++f)
    if (pin[f]) d[f] = Vector2d::Zero();
  return d;
}

// Limits: shrink d smoothly (over w frames) where a frame breaks them, then exactly (a
// uniform factor) if the smooth passes leave any excess.
void LimitDisplacement(const std::vector<Vector2d>& x, const PathFittingOptions& o, double max_offset, int w,
                       std::vector<Vector2d>* d) {
  const int n = static_cast<int>(x.size());
  double worst = 0;
  for (int pass = 0; pass < 20; ++pass) {
    const std::vector<double> c = LimitFactors(x, *d, o.max_speed_change, max_offset, o.max_step, &worst);
    if (worst <= 1) break;
    const std::vector<double> s = SmoothMin(c, w);
    for (int f = 0; f < n; ++f) (*d)[f] *= s[f];
  }
  LimitFactors(x, *d, o.max_speed_change, max_offset, o.max_step, &worst);
  if (worst > 1) {
    const double k = std::isfinite(worst) ? 1 / worst : 0.0;
    for (Vector2d& v : *d) v *= k;
  }
}

// Heading offsets before the rate limits (radians per frame): the change of the
// direction of travel from x to y over heading_window_s, clamped to max_heading_deg.
std::vector<double> RawHeadingOffsets(const std::vector<Vector2d>& x, const std::vector<Vector2d>& y, double dt,
                                      double bl, const PathFittingOptions& o) {
  const int n = static_cast<int>(x.size());
  const int hw = std::max(1, static_cast<int>(std::lround(o.heading_window_s / dt)));
  std::vector<double> phi(n, 0.0);
  const double max_phi = o.max_heading_deg * kDeg;
  for (int f = 0; f < n; ++f) {
    const int a = std::max(0, f - hw), b = std::min(n - 1, f + hw);
    const Vector2d u = x[b] - x[a], v = y[b] - y[a];
    if (u.norm() < 0.1 * bl || v.norm() < 0.1 * bl) continue;
    phi[f] = std::clamp(core::WrapAngle(std::atan2(v.x(), v.y()) - std::atan2(u.x(), u.y())), -max_phi, max_phi);
  }
  return phi;
}

// phi rate-limited to max_turn_rate_deg_s (and to 0 at pinned frames, when there are any).
void LimitHeading(double dt, const PathFittingOptions& o, const std::vector<char>& pin, bool any_pinned,
                  std::vector<double>* phi_io) {
  std::vector<double>& phi = *phi_io;
  const int n = static_cast<int>(phi.size());
  const double rate = o.max_turn_rate_deg_s * kDeg * dt;
  if (any_pinned) {
    // |phi_f| <= rate x (frames to the nearest pinned frame): 0 there, and the passes below keep it.
    std::vector<double> reach(n, std::numeric_limits<double>::infinity());
    for (int f = 0; f < n; ++f) reach[f] = pin[f] ? 0.0 : (f > 0 ? reach[f - 1] + 1 : reach[f]);
    for (int f = n - 2; f >= 0; --f) reach[f] = std::min(reach[f], reach[f + 1] + 1);
    for (int f = 0; f < n; ++f) phi[f] = std::clamp(phi[f], -rate * reach[f], rate * reach[f]);
  }
  for (int f = 1; f < n; ++f) phi[f] = std::clamp(phi[f], phi[f - 1] - rate, phi[f - 1] + rate);
  for (int f = n - 2; f >= 0; --f) phi[f] = std::clamp(phi[f], phi[f + 1] - rate, phi[f + 1] + rate);
}

// C_f for x -> y turned by phi: rotate by phi_f about x_f, then move x_f to y_f.
std::vector<core::FloorTransform> CorrectionsOf(const std::vector<Vector2d>& x, const std::vector<Vector2d>& y,
                                                const std::vector<double>& phi) {
  std::vector<core::FloorTransform> c(x.size());
  for (size_t f = 0; f < x.size(); ++f) {
    const Vector2d rx = core::Apply(core::FloorTransform{phi[f], 0, 0}, x[f]);
    c[f] = core::FloorTransform{phi[f], y[f].x() - rx.x(), y[f].y() - rx.y()};
  }
  return c;
}

// The acceleration guard (PathFittingOptions::limit_acceleration).
constexpr int kGuardRounds = 6;      // rounds that halve the correction at an overshooting frame (kGuardKeep)
constexpr int kGuardZeroRounds = 4;  // then rounds that zero it there, before the guard stops (what remains is kept)
constexpr double kGuardKeep = 0.5;   // a halving round keeps this share of the correction at an overshooting frame

// Per interior frame of `p0` (the walk's joints, frame-major) moved by C, whether a joint
// accelerates beyond `limit` (u/s^2) there; *count gets the number of such frames.
std::vector<char> OverLimit(const WalkJoints& joints, const std::vector<core::FloorTransform>& c, double dt,
                            double limit, int* count) {
  const std::vector<Eigen::Vector3d>& p0 = *joints.positions;
  const int nj = joints.num_joints, n = static_cast<int>(c.size());
  std::vector<Eigen::Vector3d> p(p0.size());
  for (int f = 0; f < n; ++f)
    for (int j = 0; j < nj; ++j) p[static_cast<size_t>(f) * nj + j] = core::Apply(c[f], p0[static_cast<size_t>(f) * nj + j]);
  std::vector<char> over(n, 0);
  const double inv_dt2 = 1.0 / (dt * dt);
  *count = 0;
  for (int f = 1; f + 1 < n; ++f) {
    for (int j = 0; j < nj && !over[f]; ++j) {
      const size_t i = static_cast<size_t>(f) * nj + j;
      over[f] = JointAccelerationAt(p, i, nj, inv_dt2) > limit;
    }
    *count += over[f];
  }
  return over;
}

// Scales w down around every frame f of `over`: by 1 - (1 - keep) (1 - smoothstep(u)),
// u = max(0, |g - f| - 1) / (r + 1), at frame g: `keep` on f - 1 .. f + 1 (the frames
// f's acceleration is measured on: the correction scaled alike there, its added
// acceleration at f scales with it, 0 at keep = 0), back to 1 at r + 2 frames away;
// the smallest factor where dips overlap.
void Weaken(const std::vector<char>& over, int r, double keep, std::vector<double>* w) {
  const int n = static_cast<int>(over.size());
  std::vector<double> factor(n, 1.0);
  for (int f = 0; f < n; ++f) {
    if (!over[f]) continue;
    for (int g = std::max(0, f - r - 1); g <= std::min(n - 1, f + r + 1); ++g) {
      const double u = static_cast<double>(std::max(0, std::abs(g - f) - 1)) / (r + 1);
      factor[g] = std::min(factor[g], 1 - (1 - keep) * core::TransitionSmoothstep(u));
    }
  }
  for (int f = 0; f < n; ++f) (*w)[f] *= factor[f];
}

// Straightens d around every frame f of `over` toward its chord L over f - r - 1 .. f + r + 1
// (the line through d at both ends): d_g += (1 - keep) (1 - smoothstep(u)) (L_g - d_g), u as
// in Weaken. On f - 1 .. f + 1 d's second difference at f scales by `keep` (0 on the chord),
// while its value stays near (scaling d itself down there would break the speed limit, and
// LimitDisplacement would then shrink the whole walk's d).
void Straighten(const std::vector<char>& over, int r, double keep, std::vector<Vector2d>* d_io) {
  std::vector<Vector2d>& d = *d_io;
  const int n = static_cast<int>(d.size());
  for (int f = 0; f < n; ++f) {
    if (!over[f]) continue;
    const int a = std::max(0, f - r - 1), b = std::min(n - 1, f + r + 1);
    if (b - a < 2) continue;
    const Vector2d da = d[a], db = d[b];
    for (int g = a + 1; g < b; ++g) {
      const double u = static_cast<double>(std::max(0, std::abs(g - f) - 1)) / (r + 1);
      const Vector2d chord = da + (db - da) * (static_cast<double>(g - a) / (b - a));
      d[g] += (1 - keep) * core::TransitionSmoothstep(u) * (chord - d[g]);
    }
  }
}

// The guard (header): while a joint of the corrected walk accelerates beyond the allowed
// limit, the correction is lowered around those frames (the heading offsets scaled by a
// weight w, Weaken: phi = w phi_raw; d straightened, Straighten), then LimitDisplacement
// and LimitHeading again. A zeroing round leaves phi = 0 and d linear on f - 1 .. f + 1:
// f's joints then accelerate as in the unfitted walk.
void GuardAcceleration(const std::vector<Vector2d>& x, const WalkJoints& joints, double dt, double max_offset, int span,
                       const PathFittingOptions& o, const std::vector<char>& pin, bool any_pinned,
                       const std::vector<double>& phi_raw, std::vector<Vector2d>* d, std::vector<double>* phi,
                       PathFittingReport* rep) {
  const int n = static_cast<int>(x.size());
  const double limit = AllowedAcceleration(LargestJointAcceleration(*joints.positions, joints.num_joints, dt),
                                           o.acceleration_slack, o.acceleration_cap);
  // The heading's dip is as long as its rate limit needs to take the largest offset to 0
  // (smoothstep's steepest slope is 1.5 / its length), else LimitHeading fills it in.
  const double rate = o.max_turn_rate_deg_s * kDeg * dt;
  const int phi_span =
      rate > 0 ? std::max(span, static_cast<int>(std::ceil(1.5 * o.max_heading_deg * kDeg / rate))) : span;
  std::vector<double> w(n, 1.0);
  std::vector<Vector2d> y(n);
  for (int round = 0;; ++round) {
    for (int f = 0; f < n; ++f) y[f] = x[f] + (*d)[f];
    int count = 0;
    const std::vector<char> over = OverLimit(joints, CorrectionsOf(x, y, *phi), dt, limit, &count);
    if (count == 0) return;
    if (round == kGuardRounds + kGuardZeroRounds) {
      rep->guard_gave_up = true;
      return;
    }
    rep->guard_rounds = round + 1;
    const double keep = round < kGuardRounds ? kGuardKeep : 0.0;
    Weaken(over, phi_span, keep, &w);
    for (int f = 0; f < n; ++f) (*phi)[f] = w[f] * phi_raw[f];
    Straighten(over, span, keep, d);
    LimitDisplacement(x, o, max_offset, span, d);
    LimitHeading(dt, o, pin, any_pinned, phi);
    if (keep > 0) continue;
    // LimitDisplacement's factors may have bent the chord a little: straight through f.
    for (int f = 1; f + 1 < n; ++f)
      if (over[f] && !pin[f]) (*d)[f] = 0.5 * ((*d)[f - 1] + (*d)[f + 1]);
  }
}

// out's corrections (x -> y, turned by phi) and the report's maxima.
void Corrections(const std::vector<Vector2d>& x, const std::vector<Vector2d>& y, const std::vector<Vector2d>& d,
                 const std::vector<double>& phi, double dt, double bl, PathFitting* out) {
  const int n = static_cast<int>(x.size());
  PathFittingReport& rep = out->report;
  out->corrections = CorrectionsOf(x, y, phi);
  for (int f = 0; f < n; ++f) {
    rep.max_offset = std::max(rep.max_offset, d[f].norm());
    rep.max_heading_deg = std::max(rep.max_heading_deg, std::abs(phi[f]) / kDeg);
    if (f + 1 < n) {
      rep.max_extra_turn_deg_s = std::max(rep.max_extra_turn_deg_s, std::abs(phi[f + 1] - phi[f]) / kDeg / dt);
      const double s0 = (x[f + 1] - x[f]).norm();
      if (s0 > 1e-3 * bl) rep.max_speed_change = std::max(rep.max_speed_change, std::abs((y[f + 1] - y[f]).norm() / s0 - 1));
    }
  }
}

}  // namespace

Result<PathFitting> FitPath(const std::vector<FloorSample>& samples, const std::vector<Vector2d>& path, double dt,
                            double bl, const PathFittingOptions& o, const std::vector<int>& pinned,
                            const WalkJoints& joints) {
  auto bad = [](const std::string& m) { return MakeError(ErrorCode::kInvalidArgument, "path fitting: " + m); };
  if (!(dt > 0) || !(bl > 0) || !std::isfinite(dt) || !std::isfinite(bl)) return bad("frame time and body length must be > 0");
  if (!ValidOptions(o)) return bad("options out of range");
  const Polyline pl(path);
  if (!pl.valid()) return bad("expected a path of at least 2 distinct points");
  const int n = static_cast<int>(samples.size());
  std::vector<Vector2d> x(n);
  for (int f = 0; f < n; ++f) {
    x[f] = samples[f].position;
    if (!std::isfinite(x[f].x()) || !std::isfinite(x[f].y()) || !std::isfinite(samples[f].heading))
      return bad("frame " + std::to_string(f) + ": not finite");
  }
  if (joints.positions &&
      (joints.num_joints <= 0 || joints.positions->size() != static_cast<size_t>(n) * joints.num_joints))
    return bad("joints: expected " + std::to_string(n) + " frames of " + std::to_string(joints.num_joints) +
               " joints, got " + std::to_string(joints.positions->size()) + " positions");
  PathFitting out;
  out.corrections.assign(n, core::FloorTransform{});
  if (n < 3) return out;
  std::vector<char> pin(n, 0);
  for (int f : pinned)
    if (f >= 0 && f < n) pin[f] = 1;
  // The walk as it is matched to the path: the first iteration's targets, the
  // error before, and where along the path the last frame is. The end
  // (path_fitting.h): a walk whose last frame is matched within max_offset_bl of
  // the path's length ends on the path's last point.
  double before = 0, last_s = 0;
  std::vector<Vector2d> t = MatchPath(x, pl, bl, &before, &last_s);
  const bool to_end = o.end_at_path_end && !pin[n - 1] && last_s >= pl.length() - o.max_offset_bl * bl;

  const double span = o.smooth_s / dt;
  const double mu = span * span * span * span;
  auto displaced = Displacement(x, pl, bl, mu, pin, to_end, o.iterations, std::move(t));
  if (!displaced.ok()) return displaced.error();
  std::vector<Vector2d> d = std::move(displaced).value();
  const int w = std::max(1, static_cast<int>(std::lround(span)));
  LimitDisplacement(x, o, o.max_offset_bl * bl, w, &d);
  std::vector<Vector2d> y(n);
  for (int f = 0; f < n; ++f) y[f] = x[f] + d[f];

  const std::vector<double> phi_raw = RawHeadingOffsets(x, y, dt, bl, o);
  std::vector<double> phi = phi_raw;
  LimitHeading(dt, o, pin, !pinned.empty(), &phi);
  PathFittingReport& rep = out.report;
  if (o.limit_acceleration && joints.positions) {
    GuardAcceleration(x, joints, dt, o.max_offset_bl * bl, w, o, pin, !pinned.empty(), phi_raw, &d, &phi, &rep);
    for (int f = 0; f < n; ++f) y[f] = x[f] + d[f];
  }
  Corrections(x, y, d, phi, dt, bl, &out);
  double after = 0;
  MatchPath(y, pl, bl, &after);
  rep.applied = true;
  rep.max_offset_bl = rep.max_offset / bl;
  rep.mean_error_before_bl = before / bl;
  rep.mean_error_after_bl = after / bl;
  return out;
}

}  // namespace mg::graph
