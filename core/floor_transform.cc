#include "core/floor_transform.h"

#include <cmath>
#include <string>

#include "core/rotation.h"

namespace mg::core {
namespace {

Error NoCarrier(const Skeleton& sk) {
  return MakeError(ErrorCode::kFailedPrecondition,
                   "floor transform: skeleton with root '" + sk.joint(0).name +
                       "' has no joint with position channels, so the character cannot be moved");
}

// World transform of `parent` (identity for -1) from raw local data.
void ParentWorld(const Skeleton& sk, const Eigen::Quaterniond* rot, const Eigen::Vector3d* trans, int parent,
                 Eigen::Vector3d* p, Eigen::Quaterniond* q) {
  std::vector<int> chain;
  for (int k = parent; k >= 0; k = sk.parent(k)) chain.push_back(k);
  *p = Eigen::Vector3d::Zero();
  *q = Eigen::Quaterniond::Identity();
  for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
    const int s = sk.translation_slot(*it);
    *p = *p + *q * (s >= 0 ? trans[s] : sk.joint(*it).offset);
    *q = *q * rot[*it];
  }
}

void ApplyToRow(const Skeleton& sk, int carrier, const FloorTransform& t, Eigen::Quaterniond* rot,
                Eigen::Vector3d* trans) {
  const int slot = sk.translation_slot(carrier);
  Eigen::Vector3d pp;
  Eigen::Quaterniond pq;
  ParentWorld(sk, rot, trans, sk.parent(carrier), &pp, &pq);
  const Eigen::Vector3d world_pos = pp + pq * trans[slot];
  const Eigen::Quaterniond world_rot = pq * rot[carrier];
  const Eigen::Quaterniond inv_parent = pq.conjugate();
  trans[slot] = inv_parent * (Apply(t, world_pos) - pp);
  rot[carrier] = (inv_parent * Apply(t, world_rot)).normalized();
}

}  // namespace

Eigen::Vector3d Apply(const FloorTransform& t, const Eigen::Vector3d& p) {
  return ApplyWith(t, std::cos(t.theta), std::sin(t.theta), p);
}

Eigen::Vector2d Apply(const FloorTransform& t, const Eigen::Vector2d& xz) {
  const double c = std::cos(t.theta), s = std::sin(t.theta);
  return Eigen::Vector2d(c * xz.x() + s * xz.y() + t.tx, -s * xz.x() + c * xz.y() + t.tz);
}

Eigen::Quaterniond Apply(const FloorTransform& t, const Eigen::Quaterniond& q) { return YawRotation(t.theta) * q; }

double ApplyToHeading(const FloorTransform& t, double heading) { return heading + t.theta; }

FloorTransform Compose(const FloorTransform& a, const FloorTransform& b) {
  return ComposeWith(a, std::cos(a.theta), std::sin(a.theta), b);
}

FloorTransform Inverse(const FloorTransform& t) {
  const Eigen::Vector2d back = Apply(FloorTransform{-t.theta, 0, 0}, Eigen::Vector2d(t.tx, t.tz));
  return FloorTransform{-t.theta, -back.x(), -back.y()};
}

FloorTransform AlignFloor(const Eigen::Vector2d& from, double from_heading, const Eigen::Vector2d& to,
                          double to_heading) {
  FloorTransform t{to_heading - from_heading, 0, 0};
  const Eigen::Vector2d rotated = Apply(t, from);
  t.tx = to.x() - rotated.x();
  t.tz = to.y() - rotated.y();
  return t;
}

int CarrierJoint(const Skeleton& sk) {
  int best = -1, best_depth = 0;
  for (int j : sk.translated_joints()) {
    int depth = 0;
    for (int k = sk.parent(j); k >= 0; k = sk.parent(k)) ++depth;
    if (best < 0 || depth < best_depth) {
      best = j;
      best_depth = depth;
    }
  }
  return best;
}

Status ApplyFloorTransform(Motion& motion, const FloorTransform& t) {
  if (motion.num_joints() == 0) return MakeError(ErrorCode::kFailedPrecondition, "floor transform: empty motion");
  const Skeleton& sk = motion.skeleton();
  const int carrier = CarrierJoint(sk);
  if (carrier < 0) return NoCarrier(sk);
  const int nf = motion.num_frames();
  for (int f = 0; f < nf; ++f) ApplyToRow(sk, carrier, t, &motion.rotation(f, 0), &motion.translation(f, 0));
  return Status::Ok();
}

Status ApplyFloorTransform(Pose& pose, const Skeleton& sk, const FloorTransform& t) {
  if (static_cast<int>(pose.rotations.size()) != sk.num_joints() ||
      pose.translations.size() != sk.translated_joints().size())
    return MakeError(ErrorCode::kInvalidArgument,
                     "floor transform: pose has " + std::to_string(pose.rotations.size()) + " rotations and " +
                         std::to_string(pose.translations.size()) + " translations, expected " +
                         std::to_string(sk.num_joints()) + " and " + std::to_string(sk.translated_joints().size()));
  const int carrier = CarrierJoint(sk);
  if (carrier < 0) return NoCarrier(sk);
  ApplyToRow(sk, carrier, t, pose.rotations.data(), pose.translations.data());
  return Status::Ok();
}

}  // namespace mg::core
