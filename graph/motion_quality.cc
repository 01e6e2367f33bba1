#include "graph/motion_quality.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>

#include "core/foot_contact.h"
#include "core/kinematics.h"
#include "graph/path_matching.h"
#include "graph/polyline.h"

namespace mg::graph {
namespace {

// Quantile q in [0, 1] of the values (linear interpolation between order
// statistics); 0 for an empty set. Reorders `v`.
double Quantile(std::vector<double>& v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  const double t = pos - static_cast<double>(lo);
  return v[lo] * (1 - t) + v[hi] * t;
}

// The q-quantile order statistic (no interpolation), as core::DetectContacts takes
// its per-point floor.
double LowQuantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = static_cast<size_t>(std::floor(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace

PathDeviation MeasurePathDeviation(const std::vector<Eigen::Vector2d>& positions,
                                   const std::vector<Eigen::Vector2d>& path, double body_length) {
  PathDeviation out;
  out.frames = static_cast<int>(positions.size());
  if (path.size() < 2 || positions.empty()) return out;
  const Polyline line(path);
  const double L = line.length();
  out.path_length = L;
  const double bl = body_length > 0 ? body_length : 1.0;
  if (!(L > 0)) return out;

  const PathMatch match = MatchPathMonotone(positions, line, bl);
  const int F = static_cast<int>(positions.size());
  double travelled = 0, sum = 0, arc_sum = 0;
  int arc_cursor = 0;
  for (int f = 0; f < F; ++f) {
    const Eigen::Vector2d& x = positions[f];
    if (f > 0) travelled += (x - positions[f - 1]).norm();
    const double d = match.distance[f];
    const double a = (x - line.At(std::min(travelled, L), &arc_cursor)).norm();
    sum += d;
    arc_sum += a;
    out.arc_sum_sq += a * a;
    out.max = std::max(out.max, d);
    out.arc_max = std::max(out.arc_max, a);
  }
  const double s = match.arc.back();
  out.mean = sum / F;
  out.arc_mean = arc_sum / F;
  out.mean_bl = out.mean / bl;
  out.max_bl = out.max / bl;
  out.progress = s / L;
  out.final_distance = (positions.back() - path.back()).norm();
  return out;
}

FootSkate MeasureFootSkate(const std::vector<const core::Motion*>& clips) {
  FootSkate out;
  std::vector<double> speeds;
  long long foot_frames = 0;
  std::optional<core::FootJoints> feet;
  for (const core::Motion* m : clips) {
    if (!m || m->num_frames() < 2 || m->num_joints() == 0) continue;
    if (!feet) {
      Result<core::FootJoints> found = core::DetectFootJoints(m->skeleton());
      if (!found.ok()) break;
      feet = found.value();
    }
    Result<core::FootContacts> contacts = core::DetectContacts(*m, *feet);
    if (!contacts.ok()) continue;
    std::vector<Eigen::Quaterniond> ori;
    const std::vector<Eigen::Vector3d> g = core::GlobalPositions(*m, &ori);
    const core::Skeleton& sk = m->skeleton();
    const int nf = m->num_frames(), nj = m->num_joints();
    const double dt = m->frame_time();
    for (int k = 0; k < 2; ++k) {
      const core::Foot& foot = feet->feet[k];
      const int np = static_cast<int>(foot.joints.size()) + (foot.toe_end_site ? 1 : 0);
      auto point = [&](int i, int f) -> Eigen::Vector3d {
        const size_t row = static_cast<size_t>(f) * nj;
        if (i < static_cast<int>(foot.joints.size())) return g[row + foot.joints[i]];
        return g[row + foot.toe()] + ori[row + foot.toe()] * *sk.joint(foot.toe()).end_site;
      };
      std::vector<double> floor(np);
      std::vector<double> h(nf);
      for (int i = 0; i < np; ++i) {
        for (int f = 0; f < nf; ++f) h[f] = point(i, f).y();
        floor[i] = LowQuantile(h, 0.05);
      }
      foot_frames += nf;
      for (int f = 0; f < nf; ++f) {
        if (!contacts->contact[k][f]) continue;
        int lowest = 0;
        double low = INFINITY;
        for (int i = 0; i < np; ++i) {
          const double hi = point(i, f).y() - floor[i];
          if (hi < low) {
            low = hi;
            lowest = i;
          }
        }
        const int a = std::max(f - 1, 0), b = std::min(f + 1, nf - 1);
        const Eigen::Vector3d d = point(lowest, b) - point(lowest, a);
        speeds.push_back(std::hypot(d.x(), d.z()) / ((b - a) * dt));
      }
    }
  }
  out.samples = static_cast<long long>(speeds.size());
  out.contact_share = foot_frames > 0 ? static_cast<double>(out.samples) / static_cast<double>(foot_frames) : 0.0;
  if (speeds.empty()) return out;
  double sum = 0;
  for (double v : speeds) {
    sum += v;
    out.max = std::max(out.max, v);
  }
  out.mean = sum / static_cast<double>(speeds.size());
  out.p95 = Quantile(speeds, 0.95);
  return out;
}

FootSkate MeasureFootSkate(const core::Motion& motion) { return MeasureFootSkate(std::vector<const core::Motion*>{&motion}); }

Acceleration MeasureJointAcceleration(const std::vector<const core::Motion*>& clips) {
  Acceleration out;
  std::vector<double> values;
  for (size_t c = 0; c < clips.size(); ++c) {
    const core::Motion* m = clips[c];
    if (!m || m->num_frames() < 3 || m->num_joints() == 0) continue;
    const std::vector<Eigen::Vector3d> g = core::GlobalPositions(*m);
    const int nf = m->num_frames(), nj = m->num_joints();
    const double inv_dt2 = 1.0 / (m->frame_time() * m->frame_time());
    for (int f = 1; f + 1 < nf; ++f)
      for (int j = 0; j < nj; ++j) {
        const size_t i = static_cast<size_t>(f) * nj + j;
        const double a = JointAccelerationAt(g, i, nj, inv_dt2);
        values.push_back(a);
        if (a > out.max || out.max_clip < 0) {
          out.max = a;
          out.max_clip = static_cast<int>(c);
          out.max_frame = f;
          out.max_joint = j;
        }
      }
  }
  out.samples = static_cast<long long>(values.size());
  out.p999 = Quantile(values, 0.999);
  return out;
}

Acceleration MeasureJointAcceleration(const core::Motion& motion) {
  return MeasureJointAcceleration(std::vector<const core::Motion*>{&motion});
}

double LargestJointAcceleration(const std::vector<Eigen::Vector3d>& pos, int num_joints, double dt) {
  const int nj = num_joints, nf = nj > 0 ? static_cast<int>(pos.size()) / nj : 0;
  const double inv_dt2 = 1.0 / (dt * dt);
  double mx = 0;
  for (int f = 1; f + 1 < nf; ++f)
    for (int j = 0; j < nj; ++j) {
      const size_t i = static_cast<size_t>(f) * nj + j;
      mx = std::max(mx, JointAccelerationAt(pos, i, nj, inv_dt2));
    }
  return mx;
}

double AllowedAcceleration(double peak, double slack, double cap) {
  const double raised = peak * (1 + std::max(0.0, slack));
  return (cap > 0 ? std::max(peak, std::min(raised, cap)) : raised) * (1 + kAccelerationTie);
}

FloorJump MeasureFloorJump(const std::vector<const core::Motion*>& clips, const core::TravelFrame& travel) {
  FloorJump out;
  for (size_t c = 0; c < clips.size(); ++c) {
    const core::Motion* m = clips[c];
    if (!m || m->num_frames() < 2 || m->num_joints() == 0) continue;
    const core::FloorTrajectory t = core::ComputeFloorTrajectory(*m, travel);
    for (size_t f = 0; f + 1 < t.position.size(); ++f) {
      const double d = (t.position[f + 1] - t.position[f]).norm();
      if (d > out.max || out.max_clip < 0) {
        out.max = d;
        out.max_clip = static_cast<int>(c);
        out.max_frame = static_cast<int>(f);
      }
    }
  }
  return out;
}

MotionQuality MeasureQuality(const core::Motion& motion, const core::TravelFrame& travel,
                             const std::vector<Eigen::Vector2d>& path) {
  MotionQuality q;
  q.frames = motion.num_frames();
  q.duration_s = motion.duration();
  if (motion.num_joints() == 0) return q;
  q.body_length = motion.skeleton().CharacteristicLength();
  const std::vector<const core::Motion*> one{&motion};
  if (!path.empty()) {
    const core::FloorTrajectory t = core::ComputeFloorTrajectory(motion, travel);
    q.path = MeasurePathDeviation(t.position, path, q.body_length);
  }
  q.skate = MeasureFootSkate(one);
  q.acceleration = MeasureJointAcceleration(one);
  q.floor_jump = MeasureFloorJump(one, travel);
  return q;
}

}  // namespace mg::graph
