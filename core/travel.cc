#include "core/travel.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "core/kinematics.h"
#include "core/rotation.h"

namespace mg::core {
namespace {

// A step is a capture glitch (teleport) when it is both far above the joint's
// usual step and faster than any human body part travels for long: 5 body
// lengths per second (~9 m/s for a 1.8 m skeleton).
constexpr double kGlitchStepFactor = 10.0;
constexpr double kGlitchSpeedBodyLengths = 5.0;

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  return v[mid];
}

size_t Index(int frame, int num_joints, int joint) {
  return static_cast<size_t>(frame) * static_cast<size_t>(num_joints) + static_cast<size_t>(joint);
}

std::vector<int> Depths(const Skeleton& sk) {
  std::vector<int> depth(sk.num_joints(), 0);
  for (int j = 1; j < sk.num_joints(); ++j) depth[j] = depth[sk.parent(j)] + 1;
  return depth;
}

std::vector<int> SubtreeSizes(const Skeleton& sk) {
  std::vector<int> size(sk.num_joints(), 1);
  for (int j = sk.num_joints() - 1; j > 0; --j) size[sk.parent(j)] += size[j];
  return size;
}

// Horizontal rest-pose facing: root -> centroid of the lowest rest points
// (feet and toes, which stick out forward); nullopt when that is degenerate.
std::optional<Eigen::Vector3d> RestForward(const Skeleton& sk) {
  const std::vector<Eigen::Vector3d> rest = sk.RestPositions();
  std::vector<Eigen::Vector3d> points = rest;
  for (int j = 0; j < sk.num_joints(); ++j)
    if (sk.joint(j).end_site) points.push_back(rest[j] + *sk.joint(j).end_site);
  double min_y = points[0].y();
  for (const auto& p : points) min_y = std::min(min_y, p.y());
  const double band = 0.05 * sk.CharacteristicLength();
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  int count = 0;
  for (const auto& p : points)
    if (p.y() <= min_y + band) {
      centroid += p;
      ++count;
    }
  centroid /= count;
  Eigen::Vector3d dir = centroid - rest[0];
  dir.y() = 0;
  if (dir.norm() < 0.01 * sk.CharacteristicLength()) return std::nullopt;
  return dir.normalized();
}

// Ancestors of j from the root down to j itself.
std::vector<int> Chain(const Skeleton& sk, int j) {
  std::vector<int> chain;
  for (int k = j; k >= 0; k = sk.parent(k)) chain.push_back(k);
  std::reverse(chain.begin(), chain.end());
  return chain;
}

void ChainWorld(const Motion& m, int f, const std::vector<int>& chain, Eigen::Vector3d* position,
                Eigen::Quaterniond* orientation) {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  for (int k : chain) {
    p = p + q * m.LocalTranslation(f, k);
    q = q * m.rotation(f, k);
  }
  *position = p;
  *orientation = q.normalized();
}

}  // namespace

TravelFrame EstimateTravelFrame(const std::vector<const Motion*>& clips) {
  TravelFrame out;
  const Motion* first = nullptr;
  for (const Motion* c : clips)
    if (c && c->num_joints() > 0) {
      first = c;
      break;
    }
  if (!first) return out;
  const Skeleton& sk = first->skeleton();
  if (const BodyFacts* body = sk.body()) {
    out.joint = body->travel_joint >= 0 && body->travel_joint < sk.num_joints() ? body->travel_joint : 0;
    out.forward_local = body->forward_local;
    return out;
  }
  const int nj = sk.num_joints();
  const double body = sk.CharacteristicLength();

  std::vector<const Motion*> usable;
  for (const Motion* c : clips)
    if (c && c->num_joints() == nj && c->num_frames() >= 2) usable.push_back(c);

  // Horizontal path length per joint, glitch steps left out.
  std::vector<double> path(nj, 0.0);
  std::vector<std::vector<Eigen::Vector3d>> positions(usable.size());
  std::vector<std::vector<Eigen::Quaterniond>> orientations(usable.size());
  std::vector<std::vector<char>> glitch(usable.size());  // per clip: frames*joints, step f->f+1 of joint j
  for (size_t c = 0; c < usable.size(); ++c) {
    const Motion& m = *usable[c];
    positions[c] = GlobalPositions(m, &orientations[c]);
    const int nf = m.num_frames();
    const double max_step = kGlitchSpeedBodyLengths * body * m.frame_time();
    glitch[c].assign(static_cast<size_t>(nf) * nj, 0);
    std::vector<double> steps(nf - 1);
    for (int j = 0; j < nj; ++j) {
      for (int f = 0; f + 1 < nf; ++f) {
        Eigen::Vector3d d = positions[c][Index(f + 1, nj, j)] - positions[c][Index(f, nj, j)];
        d.y() = 0;
        steps[f] = d.norm();
      }
      const double limit = std::max(kGlitchStepFactor * Median(steps), max_step);
      for (int f = 0; f + 1 < nf; ++f) {
        if (steps[f] > limit) {
          glitch[c][static_cast<size_t>(f) * nj + j] = 1;
        } else {
          path[j] += steps[f];
        }
      }
    }
  }
  if (usable.empty()) {
    if (auto rest = RestForward(sk)) out.forward_local = *rest;
    return out;
  }

  const std::vector<int> depth = Depths(sk);
  const std::vector<int> subtree = SubtreeSizes(sk);
  double largest = 0.0;
  for (int j = 0; j < nj; ++j)
    if (2 * subtree[j] >= nj) largest = std::max(largest, path[j]);
  int best = 0;
  for (int j = 0; j < nj; ++j) {
    if (2 * subtree[j] < nj || path[j] < 0.5 * largest) continue;
    if (depth[j] < depth[best] || path[best] < 0.5 * largest) best = j;
  }
  out.joint = best;

  // Speed-weighted mean of the local direction of travel = sum of local
  // horizontal displacements / sum of their lengths.
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double total = 0.0;
  for (size_t c = 0; c < usable.size(); ++c) {
    const int nf = usable[c]->num_frames();
    for (int f = 0; f + 1 < nf; ++f) {
      if (glitch[c][static_cast<size_t>(f) * nj + best]) continue;
      Eigen::Vector3d d = positions[c][Index(f + 1, nj, best)] - positions[c][Index(f, nj, best)];
      d.y() = 0;
      sum += orientations[c][Index(f, nj, best)].normalized().conjugate() * d;
      total += d.norm();
    }
  }
  if (total >= 0.25 * body && sum.norm() >= 0.1 * total) {
    out.forward_local = sum.normalized();
  } else if (auto rest = RestForward(sk)) {
    out.forward_local = *rest;
  }
  return out;
}

FloorTrajectory ComputeFloorTrajectory(const Motion& motion, const TravelFrame& travel) {
  FloorTrajectory out;
  const int nf = motion.num_frames();
  if (nf == 0 || motion.num_joints() == 0) return out;
  const int joint = travel.joint >= 0 && travel.joint < motion.num_joints() ? travel.joint : 0;
  const std::vector<int> chain = Chain(motion.skeleton(), joint);
  out.position.resize(nf);
  out.heading.resize(nf);
  double previous = 0.0;
  for (int f = 0; f < nf; ++f) {
    Eigen::Vector3d p;
    Eigen::Quaterniond q;
    ChainWorld(motion, f, chain, &p, &q);
    out.position[f] = Eigen::Vector2d(p.x(), p.z());
    double h = previous;
    if (auto yaw = YawOf(q, travel.forward_local)) h = f == 0 ? *yaw : previous + WrapAngle(*yaw - previous);
    out.heading[f] = h;
    previous = h;
  }
  return out;
}

TravelStats SummarizeTrajectory(const FloorTrajectory& t) {
  TravelStats s;
  if (t.position.empty()) return s;
  for (size_t f = 1; f < t.position.size(); ++f) s.path_length += (t.position[f] - t.position[f - 1]).norm();
  s.net_distance = (t.position.back() - t.position.front()).norm();
  if (!t.heading.empty()) s.heading_change = t.heading.back() - t.heading.front();
  return s;
}

}  // namespace mg::core
