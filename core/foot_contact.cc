#include "core/foot_contact.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/kinematics.h"

namespace mg::core {
namespace {

constexpr double kFloorTolerance = 0.1;  // fraction of CharacteristicLength, see header

// Lowest rest point of a subtree: its height and the joint owning it.
struct Lowest {
  double y = INFINITY;
  int joint = -1;
  bool end_site = false;
};

// Sets runs of `value` shorter than min_len that have the other value on both sides to
// the other value.
void FlipShortRuns(std::vector<uint8_t>* flags, uint8_t value, int min_len) {
  const int n = static_cast<int>(flags->size());
  int i = 0;
  while (i < n) {
    if ((*flags)[i] != value) {
      ++i;
      continue;
    }
    int j = i;
    while (j < n && (*flags)[j] == value) ++j;
    if (i > 0 && j < n && j - i < min_len) std::fill(flags->begin() + i, flags->begin() + j, static_cast<uint8_t>(!value));
    i = j;
  }
}

double Quantile(std::vector<double> v, double q) {
  const size_t k = static_cast<size_t>(std::floor(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace

double FootContacts::ContactShare(int foot) const {
  const auto& c = contact[foot];
  if (c.empty()) return 0.0;
  return static_cast<double>(std::count(c.begin(), c.end(), uint8_t{1})) / static_cast<double>(c.size());
}

Result<FootJoints> FindLegs(const Skeleton& sk, const std::vector<double>& joint_height,
                            const std::vector<double>& end_site_height, int top, double tolerance) {
  const int n = sk.num_joints();
  if (static_cast<int>(joint_height.size()) != n || static_cast<int>(end_site_height.size()) != n || top < 0 ||
      top >= n)
    return MakeError(ErrorCode::kInvalidArgument, "foot joints: heights for " + std::to_string(joint_height.size()) +
                                                      " joints, expected " + std::to_string(n));
  // Joints below `top` (top included); heights of other joints are ignored.
  std::vector<uint8_t> inside(n, 0);
  inside[top] = 1;
  for (int j = top + 1; j < n; ++j) inside[j] = sk.parent(j) >= 0 && inside[sk.parent(j)];
  // Lowest point of each subtree, bottom-up (children have larger indices).
  std::vector<Lowest> low(n);
  std::vector<int> depth(n, 0);
  for (int j = 1; j < n; ++j) depth[j] = depth[sk.parent(j)] + 1;
  for (int j = n - 1; j >= top; --j) {
    if (!inside[j]) continue;
    Lowest& l = low[j];
    if (joint_height[j] < l.y) l = {joint_height[j], j, false};
    if (sk.joint(j).end_site && end_site_height[j] < l.y) l = {end_site_height[j], j, true};
    const int p = sk.parent(j);
    if (j != top && p >= 0 && l.y < low[p].y) low[p] = l;
  }
  const double floor_y = low[top].y;
  const double tol = tolerance;
  int branch = -1;
  int legs[2] = {-1, -1};
  for (int j = top; j < n; ++j) {
    if (!inside[j] || (branch >= 0 && depth[j] >= depth[branch])) continue;
    std::vector<int> reaching;
    for (int c : sk.children(j))
      if (low[c].y <= floor_y + tol) reaching.push_back(c);
    if (reaching.size() < 2) continue;
    std::sort(reaching.begin(), reaching.end(), [&](int x, int y) { return low[x].y < low[y].y; });
    branch = j;
    legs[0] = std::min(reaching[0], reaching[1]);
    legs[1] = std::max(reaching[0], reaching[1]);
  }
  if (branch < 0)
    return MakeError(ErrorCode::kNotFound,
                     "foot joints: no joint has two child chains reaching the floor (expected legs)");
  FootJoints out;
  for (int k = 0; k < 2; ++k) {
    Foot& foot = out.feet[k];
    foot.leg_root = legs[k];
    const Lowest& l = low[legs[k]];
    // Bottom contiguous run of the path leg_root -> l.joint within tol of the lowest point.
    std::vector<int> run;
    for (int j = l.joint; j >= 0 && joint_height[j] <= l.y + tol; j = sk.parent(j)) {
      run.push_back(j);
      if (j == legs[k]) break;
    }
    if (run.empty()) run.push_back(l.joint);  // End Site lowest and its joint far above
    std::reverse(run.begin(), run.end());
    foot.joints = std::move(run);
    foot.toe_end_site = sk.joint(foot.toe()).end_site && end_site_height[foot.toe()] <= l.y + tol;
  }
  return out;
}

Result<FootJoints> DetectFootJoints(const Skeleton& sk) {
  if (const BodyFacts* body = sk.body()) {
    if (body->feet) return *body->feet;
    return MakeError(ErrorCode::kNotFound,
                     "foot joints: no pair of legs found in the frames (no joint has two child chains that "
                     "touch the floor in at least a fifth of the frames)");
  }
  const int n = sk.num_joints();
  const std::vector<Eigen::Vector3d> rest = sk.RestPositions();
  std::vector<double> joint_height(n), end_site_height(n, INFINITY);
  for (int j = 0; j < n; ++j) {
    joint_height[j] = rest[j].y();
    if (const auto& es = sk.joint(j).end_site) end_site_height[j] = rest[j].y() + es->y();
  }
  auto legs = FindLegs(sk, joint_height, end_site_height, 0, kFloorTolerance * sk.CharacteristicLength());
  if (!legs.ok() && legs.error().code == ErrorCode::kNotFound)
    return MakeError(ErrorCode::kNotFound,
                     "foot joints: no joint has two child chains reaching the floor in the rest pose (expected legs)");
  return legs;
}

Result<FootContacts> DetectContacts(const Motion& m, const FootJoints& feet, const ContactOptions& opt) {
  if (m.num_joints() == 0 || m.num_frames() == 0)
    return MakeError(ErrorCode::kInvalidArgument, "foot contacts: clip '" + m.name() + "' has no frames");
  if (!(opt.height_fraction > 0) || !(opt.speed_fraction > 0) || !(opt.floor_quantile >= 0 && opt.floor_quantile <= 1) ||
      !(opt.hysteresis >= 1) || !(opt.min_phase_s >= 0) || !(opt.speed_window_s >= 0) ||
      !std::isfinite(opt.speed_window_s) || !std::isfinite(opt.height_fraction) ||
      !std::isfinite(opt.speed_fraction) || !std::isfinite(opt.hysteresis) || !std::isfinite(opt.min_phase_s))
    return MakeError(ErrorCode::kInvalidArgument,
                     "foot contacts: options out of range (expected fractions > 0, quantile in [0, 1], "
                     "hysteresis >= 1, min_phase_s >= 0, speed_window_s >= 0)");
  for (const Foot& f : feet.feet) {
    if (f.joints.empty()) return MakeError(ErrorCode::kInvalidArgument, "foot contacts: a foot has no joints");
    for (int j : f.joints)
      if (j < 0 || j >= m.num_joints())
        return MakeError(ErrorCode::kInvalidArgument, "foot contacts: foot joint " + std::to_string(j) +
                                                          " out of range (0.." + std::to_string(m.num_joints() - 1) +
                                                          ")");
  }
  const Skeleton& sk = m.skeleton();
  const int nf = m.num_frames(), nj = m.num_joints();
  const double L = sk.CharacteristicLength();
  const double h_thr = opt.height_fraction * L;
  const double v_thr = opt.speed_fraction * L;
  const int k_speed = std::max(1, static_cast<int>(std::lround(opt.speed_window_s / m.frame_time())));
  std::vector<Eigen::Quaterniond> ori;
  const std::vector<Eigen::Vector3d> pos = GlobalPositions(m, &ori);

  FootContacts out;
  out.num_frames = nf;
  std::vector<Eigen::Vector3d> pts;  // points x frames for one foot
  std::vector<double> heights(nf);
  for (int k = 0; k < 2; ++k) {
    const Foot& foot = feet.feet[k];
    const int np = static_cast<int>(foot.joints.size()) + (foot.toe_end_site ? 1 : 0);
    pts.resize(static_cast<size_t>(np) * nf);
    for (int f = 0; f < nf; ++f) {
      const size_t row = static_cast<size_t>(f) * nj;
      for (int i = 0; i < static_cast<int>(foot.joints.size()); ++i) pts[static_cast<size_t>(i) * nf + f] = pos[row + foot.joints[i]];
      if (foot.toe_end_site) {
        const int t = foot.toe();
        pts[static_cast<size_t>(np - 1) * nf + f] = pos[row + t] + ori[row + t] * *sk.joint(t).end_site;
      }
    }
    // Per-point floor: the point's own low quantile, so an ankle sitting above the floor
    // in a flat-foot stance is judged against its own resting height.
    std::vector<double> floors(np);
    for (int i = 0; i < np; ++i) {
      for (int f = 0; f < nf; ++f) heights[f] = pts[static_cast<size_t>(i) * nf + f].y();
      floors[i] = Quantile(heights, opt.floor_quantile);
    }
    out.floor_height[k] = *std::min_element(floors.begin(), floors.end());

    auto& flags = out.contact[k];
    flags.assign(nf, 0);
    bool in_contact = false;
    for (int f = 0; f < nf; ++f) {
      const double factor = in_contact ? opt.hysteresis : 1.0;
      bool planted = false;
      for (int i = 0; i < np && !planted; ++i) {
        const Eigen::Vector3d* p = &pts[static_cast<size_t>(i) * nf];
        if (p[f].y() - floors[i] >= h_thr * factor) continue;
        const int f0 = std::max(0, f - k_speed), f1 = std::min(nf - 1, f + k_speed);
        double speed = 0;
        if (f1 > f0) {
          const Eigen::Vector3d d = p[f1] - p[f0];
          speed = std::hypot(d.x(), d.z()) / ((f1 - f0) * m.frame_time());
        }
        planted = speed < v_thr * factor;
      }
      in_contact = planted;
      flags[f] = planted ? 1 : 0;
    }
    const int min_len = static_cast<int>(std::lround(opt.min_phase_s / m.frame_time()));
    if (min_len >= 2) {
      FlipShortRuns(&flags, 0, min_len);
      FlipShortRuns(&flags, 1, min_len);
    }
  }
  return out;
}

}  // namespace mg::core
