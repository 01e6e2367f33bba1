#include "core/body_analysis.h"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <numeric>
#include <optional>

#include "core/foot_contact.h"
#include "core/kinematics.h"

namespace mg::core {
namespace {

constexpr double kStaticTolerance = 1e-6;     // of the body's extent
constexpr double kFeetQuantile = 0.2;         // typical height: feet touch the floor >= 1/5 of the time
constexpr double kFeetTolerance = 0.1;        // of the body length
constexpr double kGlitchStepFactor = 10.0;    // same glitch rule as core/travel.cc
constexpr double kGlitchSpeedBodyLengths = 5.0;

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = static_cast<size_t>(std::floor(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}
double Median(std::vector<double> v) { return Quantile(std::move(v), 0.5); }

// Sampled frames of all clips: world positions of every joint and End Site (source
// world), world orientations of every joint.
struct Samples {
  int num_joints = 0;
  int num_points = 0;                       // joints, then one per End Site
  std::vector<int> end_site_joint;          // point num_joints + i is the End Site of this joint
  std::vector<Eigen::Vector3d> points;      // samples x num_points
  std::vector<Eigen::Quaterniond> orient;   // samples x num_joints
  std::vector<int> clip;                    // per sample: clip index
  std::vector<double> dt;                   // per sample: seconds to the next sample of its clip (0 = last)
  int size() const { return static_cast<int>(clip.size()); }
  const Eigen::Vector3d& p(int s, int i) const { return points[static_cast<size_t>(s) * num_points + i]; }
  const Eigen::Quaterniond& q(int s, int j) const { return orient[static_cast<size_t>(s) * num_joints + j]; }
};

Samples Sample(const std::vector<const Motion*>& clips) {
  Samples s;
  const Skeleton& sk = clips.front()->skeleton();
  s.num_joints = sk.num_joints();
  for (int j = 0; j < s.num_joints; ++j)
    if (sk.joint(j).end_site) s.end_site_joint.push_back(j);
  s.num_points = s.num_joints + static_cast<int>(s.end_site_joint.size());
  long long total = 0;
  for (const Motion* m : clips) total += m->num_frames();
  const int stride = static_cast<int>(std::max<long long>(1, (total + kMaxAnalysisFrames - 1) / kMaxAnalysisFrames));
  std::vector<Eigen::Vector3d> pos(s.num_joints);
  std::vector<Eigen::Quaterniond> ori(s.num_joints);
  size_t samples = 0;
  for (const Motion* m : clips) samples += static_cast<size_t>((m->num_frames() + stride - 1) / stride);
  s.points.reserve(samples * s.num_points);
  s.orient.reserve(samples * s.num_joints);
  s.clip.reserve(samples);
  s.dt.reserve(samples);
  for (size_t c = 0; c < clips.size(); ++c) {
    const Motion& m = *clips[c];
    const int nf = m.num_frames();
    for (int f = 0; f < nf; f += stride) {
      ForwardKinematics(m.skeleton(), m.rotations_data() + static_cast<size_t>(f) * s.num_joints,
                        m.translations_data() + static_cast<size_t>(f) * m.num_slots(), pos.data(), ori.data());
      for (int j = 0; j < s.num_joints; ++j) {
        s.points.push_back(pos[j]);
        s.orient.push_back(ori[j].normalized());
      }
      for (int j : s.end_site_joint) s.points.push_back(pos[j] + ori[j] * *m.skeleton().joint(j).end_site);
      s.clip.push_back(static_cast<int>(c));
      s.dt.push_back(f + stride < nf ? stride * m.frame_time() : 0.0);
    }
  }
  return s;
}

// Per point: static when it never leaves its first sampled position.
std::vector<uint8_t> StaticPoints(const Samples& s, double extent) {
  std::vector<uint8_t> out(s.num_points, 1);
  const double tol = kStaticTolerance * std::max(extent, 1e-12);
  for (int i = 0; i < s.num_points; ++i)
    for (int k = 1; k < s.size() && out[i]; ++k)
      if ((s.p(k, i) - s.p(0, i)).norm() > tol) out[i] = 0;
  return out;
}

double Extent(const Samples& s) {
  Eigen::Vector3d lo = s.p(0, 0), hi = lo;
  for (const Eigen::Vector3d& p : s.points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return (hi - lo).maxCoeff();
}

// Median over samples of the per-sample extent of the moving points along `axis`.
double MedianExtent(const Samples& s, const std::vector<int>& moving, int axis) {
  std::vector<double> e(s.size());
  for (int k = 0; k < s.size(); ++k) {
    double lo = INFINITY, hi = -INFINITY;
    for (int i : moving) {
      lo = std::min(lo, s.p(k, i)[axis]);
      hi = std::max(hi, s.p(k, i)[axis]);
    }
    e[k] = hi - lo;
  }
  return Median(std::move(e));
}

// Evidence that the floor is on the low side of `axis` (> 0) or the high side (< 0):
// per side, the spread of the per-sample extreme (about its clip's median) and the
// floor-plane speed of the point holding it.
double FloorSideScore(const Samples& s, const std::vector<int>& moving, int axis, double scale) {
  const int n = s.size();
  std::vector<double> ext[2], arg[2];  // [0] low side (minimum), [1] high side (maximum)
  std::vector<int> who[2];
  for (int side = 0; side < 2; ++side) {
    ext[side].resize(n);
    who[side].resize(n);
  }
  for (int k = 0; k < n; ++k) {
    double lo = INFINITY, hi = -INFINITY;
    int ilo = moving.front(), ihi = moving.front();
    for (int i : moving) {
      const double v = s.p(k, i)[axis];
      if (v < lo) { lo = v; ilo = i; }
      if (v > hi) { hi = v; ihi = i; }
    }
    ext[0][k] = lo;
    ext[1][k] = hi;
    who[0][k] = ilo;
    who[1][k] = ihi;
  }
  double spread[2], speed[2];
  for (int side = 0; side < 2; ++side) {
    // Deviation from the clip's median extreme (floors may differ between clips).
    std::vector<double> dev(n);
    for (int begin = 0; begin < n;) {
      int end = begin;
      while (end < n && s.clip[end] == s.clip[begin]) ++end;
      std::vector<double> part(ext[side].begin() + begin, ext[side].begin() + end);
      const double med = Median(part);
      for (int k = begin; k < end; ++k) dev[k] = std::abs(ext[side][k] - med);
      begin = end;
    }
    spread[side] = Median(dev);
    std::vector<double> v;
    for (int k = 0; k + 1 < n; ++k) {
      if (s.dt[k] <= 0) continue;
      Eigen::Vector3d d = s.p(k + 1, who[side][k]) - s.p(k, who[side][k]);
      d[axis] = 0;
      v.push_back(d.norm() / s.dt[k]);
    }
    speed[side] = v.empty() ? 0.0 : Median(std::move(v));
  }
  const double eps_len = 1e-3 * scale, eps_speed = 1e-3 * scale;
  return std::log((spread[1] + eps_len) / (spread[0] + eps_len)) +
         std::log((speed[1] + eps_speed) / (speed[0] + eps_speed));
}

std::vector<int> Depths(const Skeleton& sk) {
  std::vector<int> depth(sk.num_joints(), 0);
  for (int j = 1; j < sk.num_joints(); ++j) depth[j] = depth[sk.parent(j)] + 1;
  return depth;
}

// The travel joint on analysis-world (Y-up) points; see the header.
int TravelJoint(const Skeleton& sk, const Samples& s, const std::vector<Eigen::Vector3d>& y_up,
                const std::vector<uint8_t>& is_static, double body) {
  const int nj = sk.num_joints();
  const int n = s.size();
  std::vector<int> moving_joints;
  for (int j = 0; j < nj; ++j)
    if (!is_static[j]) moving_joints.push_back(j);
  // Per moving joint, its floor-plane steps between consecutive samples of a clip, in
  // sample order; one pass over the samples (a sample's points are adjacent in y_up).
  std::vector<std::vector<double>> steps(nj);
  std::vector<double> max_step;
  for (int k = 0; k + 1 < n; ++k) {
    if (s.dt[k] <= 0) continue;
    const Eigen::Vector3d* p0 = y_up.data() + static_cast<size_t>(k) * s.num_points;
    const Eigen::Vector3d* p1 = p0 + s.num_points;
    for (int j : moving_joints) {
      Eigen::Vector3d d = p1[j] - p0[j];
      d.y() = 0;
      steps[j].push_back(d.norm());
    }
    max_step.push_back(kGlitchSpeedBodyLengths * body * s.dt[k]);
  }
  std::vector<double> path(nj, 0.0);
  for (int j : moving_joints) {
    const double typical = kGlitchStepFactor * Median(steps[j]);
    for (size_t i = 0; i < steps[j].size(); ++i)
      if (steps[j][i] <= std::max(typical, max_step[i])) path[j] += steps[j][i];
  }
  std::vector<int> moving_below(nj, 0);
  int moving = 0;
  for (int j = nj - 1; j >= 0; --j) {
    if (!is_static[j]) {
      ++moving_below[j];
      ++moving;
    }
    if (j > 0) moving_below[sk.parent(j)] += moving_below[j];
  }
  const std::vector<int> depth = Depths(sk);
  double largest = 0.0;
  for (int j = 0; j < nj; ++j)
    if (!is_static[j] && 2 * moving_below[j] >= moving) largest = std::max(largest, path[j]);
  int best = -1;
  for (int j = 0; j < nj; ++j) {
    if (is_static[j] || 2 * moving_below[j] < moving || path[j] < 0.5 * largest) continue;
    if (best < 0 || depth[j] < depth[best]) best = j;
  }
  return best < 0 ? 0 : best;
}

// Along +Y of `y_up`: the median over samples of (centroid of the largest child subtree
// - the branching joint), at the first joint at or below `travel` with two or more
// moving children, when one child subtree holds at least 1.5x the moving joints of any
// other; 0 when there is no such joint.
double UpperBodySide(const Skeleton& sk, const Samples& s, const std::vector<Eigen::Vector3d>& y_up,
                     const std::vector<uint8_t>& is_static, int travel) {
  const int nj = sk.num_joints();
  std::vector<int> size(nj, 0);
  for (int j = nj - 1; j >= 0; --j) {
    if (!is_static[j]) ++size[j];
    if (j > 0) size[sk.parent(j)] += size[j];
  }
  int b = travel;
  for (int guard = 0; guard < nj; ++guard) {
    std::vector<int> kids;
    for (int c : sk.children(b))
      if (size[c] > 0) kids.push_back(c);
    if (kids.size() >= 2) break;
    if (kids.empty()) return 0;
    b = kids.front();
  }
  std::vector<int> kids;
  for (int c : sk.children(b))
    if (size[c] > 0) kids.push_back(c);
  if (kids.size() < 2) return 0;
  std::sort(kids.begin(), kids.end(), [&](int x, int y) { return size[x] > size[y]; });
  if (size[kids[0]] < 1.5 * size[kids[1]]) return 0;
  std::vector<int> members;
  std::vector<uint8_t> in(nj, 0);
  for (int j = kids[0]; j < nj; ++j) {
    in[j] = j == kids[0] || (sk.parent(j) >= 0 && in[sk.parent(j)]);
    if (in[j] && !is_static[j]) members.push_back(j);
  }
  std::vector<double> d(s.size());
  for (int k = 0; k < s.size(); ++k) {
    double c = 0;
    for (int j : members) c += y_up[static_cast<size_t>(k) * s.num_points + j].y();
    d[k] = c / static_cast<double>(members.size()) - y_up[static_cast<size_t>(k) * s.num_points + b].y();
  }
  return Median(std::move(d));
}

// The median over samples of the summed joint-to-parent world distances from each
// foot's ankle up to the travel joint; the larger of the two feet. 0 when the travel
// joint is not above the ankle.
double LegChainLength(const Skeleton& sk, const Samples& s, const FootJoints& feet, int travel) {
  double longest = 0;
  for (const Foot& foot : feet.feet) {
    std::vector<int> chain;
    int j = foot.ankle();
    for (; j >= 0 && j != travel; j = sk.parent(j)) chain.push_back(j);
    if (j != travel || chain.empty()) continue;
    std::vector<double> length(s.size());
    for (int k = 0; k < s.size(); ++k) {
      double sum = 0;
      for (int c : chain) sum += (s.p(k, c) - s.p(k, sk.parent(c))).norm();
      length[k] = sum;
    }
    longest = std::max(longest, Median(std::move(length)));
  }
  return longest;
}

}  // namespace

Eigen::Quaterniond RotationToYUp(int axis, int sign) {
  const double h = M_PI / 2;
  switch (axis) {
    case 0: return Eigen::Quaterniond(Eigen::AngleAxisd(sign > 0 ? h : -h, Eigen::Vector3d::UnitZ()));
    case 2: return Eigen::Quaterniond(Eigen::AngleAxisd(sign > 0 ? -h : h, Eigen::Vector3d::UnitX()));
    default:
      return sign > 0 ? Eigen::Quaterniond::Identity()
                      : Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()));
  }
}

std::string AxisLabel(int axis, int sign) {
  return std::string(sign > 0 ? "+" : "-") + static_cast<char>('X' + axis);
}

namespace {

// What the automatic up-axis choice computed on the way: the points turned by
// RotationToYUp(axis, +1) and the travel joint on them (body length extent[axis]).
// Empty (travel -1) when the axis was stated.
struct ProvisionalYUp {
  std::vector<Eigen::Vector3d> points;
  int travel = -1;
};

// The up axis (stated, or the longest median extent with its sign from the body's
// build, else from the floor side): sets out's to_y_up, body.up_axis and up_reason;
// returns the axis (0, 1, 2).
int ChooseUpAxis(const Skeleton& sk, const Samples& s, const std::vector<int>& moving, const double extent[3],
                 UpAxis up, BodyAnalysis* out, ProvisionalYUp* provisional_out) {
  int axis = 1, sign = 1;
  if (up == UpAxis::kY) {
    out->up_reason = "stated: +Y";
  } else if (up == UpAxis::kZ) {
    axis = 2;
    out->up_reason = "stated: +Z";
  } else {
    axis = static_cast<int>(std::max_element(extent, extent + 3) - extent);
    // Sign, first from the body's build: the travel joint is found on the floor plane
    // (the same for either sign); at the first joint at or below it that branches, the
    // child subtree holding clearly the most moving joints (a trunk: spine, arms, head
    // over two legs) lies on the up side.
    const Eigen::Quaterniond provisional = RotationToYUp(axis, 1);
    std::vector<Eigen::Vector3d>& rotated = provisional_out->points;
    rotated.resize(s.points.size());
    for (size_t i = 0; i < rotated.size(); ++i) rotated[i] = provisional * s.points[i];
    provisional_out->travel = TravelJoint(sk, s, rotated, out->static_joint, extent[axis]);
    const double upper = UpperBodySide(sk, s, rotated, out->static_joint, provisional_out->travel);
    const double score = FloorSideScore(s, moving, axis, extent[axis]);
    const bool by_build = std::abs(upper) > 0.01 * extent[axis];
    sign = by_build ? (upper > 0 ? 1 : -1) : (score >= 0 ? 1 : -1);
    double next = 0;
    for (int a = 0; a < 3; ++a)
      if (a != axis) next = std::max(next, extent[a]);
    out->up_reason = fmt::format(
        "auto: {} (body {:.2f}x longer along it than across; sign from {}: trunk side {:+.3f} body lengths, "
        "floor-side evidence {:+.2f})",
        AxisLabel(axis, sign), next > 0 ? extent[axis] / next : 0.0, by_build ? "the build" : "the floor",
        upper / extent[axis], score);
  }
  out->to_y_up = RotationToYUp(axis, sign);
  out->body.up_axis = AxisLabel(axis, sign);
  return axis;
}

// The first joint from the root down to the travel joint that moves (the travel joint
// when all above it are static).
int CanonicalRoot(const Skeleton& sk, int travel, const std::vector<uint8_t>& static_joint) {
  std::vector<int> chain;
  for (int k = travel; k >= 0; k = sk.parent(k)) chain.push_back(k);
  std::reverse(chain.begin(), chain.end());
  for (int k : chain)
    if (!static_joint[k]) return k;
  return travel;
}

// Typical heights above each sample's floor (the lowest moving point): per joint and
// per joint's End Site; INFINITY for static points.
struct PointHeights {
  std::vector<double> joint, end_site;
};
PointHeights TypicalHeights(const Samples& s, const std::vector<int>& moving, const std::vector<Eigen::Vector3d>& y_up,
                            int nj) {
  PointHeights out{std::vector<double>(nj, INFINITY), std::vector<double>(nj, INFINITY)};
  std::vector<double> floor(s.size(), INFINITY);
  for (int k = 0; k < s.size(); ++k)
    for (int i : moving) floor[k] = std::min(floor[k], y_up[static_cast<size_t>(k) * s.num_points + i].y());
  std::vector<double> h(s.size());
  for (int i : moving) {
    for (int k = 0; k < s.size(); ++k) h[k] = y_up[static_cast<size_t>(k) * s.num_points + i].y() - floor[k];
    const double typical = Quantile(h, kFeetQuantile);
    if (i < nj) out.joint[i] = typical;
    else out.end_site[s.end_site_joint[i - nj]] = typical;
  }
  return out;
}

// Facing, in the travel joint's local frame: its mean floor travel direction, else the
// ankle-to-toe direction of the legs; nullopt when neither says.
std::optional<Eigen::Vector3d> ForwardLocal(const Samples& s, const std::vector<Eigen::Vector3d>& y_up,
                                            const Eigen::Quaterniond& to_y_up, int travel, double body,
                                            const Result<FootJoints>& legs, int nj) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double total = 0;
  for (int k = 0; k + 1 < s.size(); ++k) {
    if (s.dt[k] <= 0) continue;
    Eigen::Vector3d d = y_up[static_cast<size_t>(k + 1) * s.num_points + travel] -
                        y_up[static_cast<size_t>(k) * s.num_points + travel];
    d.y() = 0;
    if (d.norm() > kGlitchSpeedBodyLengths * body * s.dt[k]) continue;
    sum += (to_y_up * s.q(k, travel)).conjugate() * d;
    total += d.norm();
  }
  if (total >= 0.25 * body && sum.norm() >= 0.1 * total) return sum.normalized();
  if (!legs.ok()) return std::nullopt;
  Eigen::Vector3d toes = Eigen::Vector3d::Zero();
  for (const Foot& foot : legs->feet) {
    const int toe_point = foot.toe_end_site
                              ? nj + static_cast<int>(std::find(s.end_site_joint.begin(), s.end_site_joint.end(),
                                                                foot.toe()) -
                                                      s.end_site_joint.begin())
                              : foot.toe();
    for (int k = 0; k < s.size(); ++k) {
      Eigen::Vector3d d = y_up[static_cast<size_t>(k) * s.num_points + toe_point] -
                          y_up[static_cast<size_t>(k) * s.num_points + foot.ankle()];
      d.y() = 0;
      toes += (to_y_up * s.q(k, travel)).conjugate() * d;
    }
  }
  if (toes.norm() > 1e-9 * body) return toes.normalized();
  return std::nullopt;
}

// The legs as left (feet[0]) and right: the leg whose joints lie further to the
// character's left of the travel joint (facing forward_local, +Y up) is the left one.
FootJoints LeftAndRight(const Skeleton& sk, const Samples& s, const std::vector<Eigen::Vector3d>& y_up,
                        const BodyAnalysis& out, int travel, FootJoints feet) {
  const int nj = sk.num_joints();
  double lateral[2] = {0, 0};
  for (int foot = 0; foot < 2; ++foot) {
    std::vector<int> leg;
    const int root = feet.feet[foot].leg_root;
    std::vector<uint8_t> in(nj, 0);
    for (int j = root; j < nj; ++j) {
      in[j] = j == root || (sk.parent(j) >= 0 && in[sk.parent(j)]);
      if (in[j]) leg.push_back(j);
    }
    for (int k = 0; k < s.size(); ++k) {
      const Eigen::Quaterniond q = out.to_y_up * s.q(k, travel);
      Eigen::Vector3d f = q * out.body.forward_local;
      f.y() = 0;
      if (f.norm() < 1e-9) continue;
      f.normalize();
      const Eigen::Vector3d left(f.z(), 0, -f.x());  // +Y x f
      const Eigen::Vector3d& base = y_up[static_cast<size_t>(k) * s.num_points + travel];
      for (int j : leg) lateral[foot] += left.dot(y_up[static_cast<size_t>(k) * s.num_points + j] - base);
    }
    lateral[foot] /= static_cast<double>(std::max<size_t>(1, leg.size()));
  }
  if (lateral[1] > lateral[0]) std::swap(feet.feet[0], feet.feet[1]);
  return feet;
}

// Per joint: 1 when its position channels move by more than `tol` in some clip (a real
// translation), 0 when they hold one offset (a bone).
std::vector<uint8_t> VaryingTranslation(const Skeleton& sk, const std::vector<const Motion*>& clips, double tol) {
  std::vector<uint8_t> varying(sk.num_joints(), 0);
  for (int j : sk.translated_joints()) {
    for (const Motion* m : clips) {
      const int slot = m->skeleton().translation_slot(j);
      if (slot < 0) continue;
      const Eigen::Vector3d first = m->translation(0, slot);
      for (int f = 1; f < m->num_frames() && !varying[j]; ++f)
        if ((m->translation(f, slot) - first).norm() > tol) varying[j] = 1;
      if (varying[j]) break;
    }
  }
  return varying;
}

}  // namespace

Result<BodyAnalysis> AnalyzeBody(const std::vector<const Motion*>& input, UpAxis up) {
  std::vector<const Motion*> clips;
  for (const Motion* m : input)
    if (m && m->num_joints() > 0 && m->num_frames() > 0 &&
        (clips.empty() || m->num_joints() == clips.front()->num_joints()))
      clips.push_back(m);
  if (clips.empty()) return MakeError(ErrorCode::kInvalidArgument, "body analysis: no clip with frames");
  const Skeleton& sk = clips.front()->skeleton();
  const int nj = sk.num_joints();
  const Samples s = Sample(clips);

  BodyAnalysis out;
  const std::vector<uint8_t> static_point = StaticPoints(s, Extent(s));
  out.static_joint.assign(static_point.begin(), static_point.begin() + nj);
  std::vector<int> moving;
  for (int i = 0; i < s.num_points; ++i)
    if (!static_point[i]) moving.push_back(i);
  if (moving.empty())
    return MakeError(ErrorCode::kInvalidArgument,
                     "body analysis: no joint moves in " + std::to_string(clips.size()) + " clip(s) ('" +
                         clips.front()->name() + "' first): nothing to measure");

  double extent[3];
  for (int a = 0; a < 3; ++a) extent[a] = MedianExtent(s, moving, a);
  ProvisionalYUp provisional;
  const int axis = ChooseUpAxis(sk, s, moving, extent, up, &out, &provisional);

  // Points in the analysis world: the provisional ones when the sign came out + (the
  // same rotation of the same points, so the same values, and the same travel joint).
  const bool same_turn = !provisional.points.empty() && out.to_y_up.coeffs() == RotationToYUp(axis, 1).coeffs();
  std::vector<Eigen::Vector3d> y_up;
  if (same_turn) {
    y_up = std::move(provisional.points);
  } else {
    y_up.resize(s.points.size());
    for (size_t i = 0; i < y_up.size(); ++i) y_up[i] = out.to_y_up * s.points[i];
  }
  const double body = extent[axis] > 0 ? extent[axis] : 1.0;
  out.body.body_length = body;
  out.body.units_per_metre = body / kNominalBodyLengthM;  // replaced from the legs below when found
  out.units_reason = "body length";

  const int travel =
      same_turn && body == extent[axis] ? provisional.travel : TravelJoint(sk, s, y_up, out.static_joint, body);
  out.body.travel_joint = travel;
  out.canonical_root = CanonicalRoot(sk, travel, out.static_joint);

  const PointHeights height = TypicalHeights(s, moving, y_up, nj);
  auto legs = FindLegs(sk, height.joint, height.end_site, out.canonical_root, kFeetTolerance * body);
  if (const auto forward = ForwardLocal(s, y_up, out.to_y_up, travel, body, legs, nj)) out.body.forward_local = *forward;

  if (legs.ok()) {
    const FootJoints feet = LeftAndRight(sk, s, y_up, out, travel, legs.value());
    out.body.feet = feet;
    // Units per metre from the legs: the bone path from the travel joint down to the
    // ankle (world distances, so any layout, pose or rest orientation reads the same),
    // median over samples, the longer leg. Unlike the vertical extent it does not
    // shrink in crouched clips or grow with raised arms.
    const double leg = LegChainLength(sk, s, feet, travel);
    if (leg > 0) {
      out.body.units_per_metre = leg / kNominalLegChainM;
      out.units_reason = "legs";
    }
  }

  out.varying_translation = VaryingTranslation(sk, clips, kStaticTolerance * body);
  return out;
}

}  // namespace mg::core
