// Rigid motions of the floor plane: a yaw about +Y followed by a horizontal
// translation. Motion graphs align one clip to another with these (Kovar et al.:
// "a rotation about the vertical axis and a translation in the floor plane").
//
//   p' = Ry(theta) * p + (tx, 0, tz)
//
// Ry = core::YawRotation(theta): positive theta maps +Z towards +X. Heights (y)
// are never changed. World = the clip's frame, file units, radians.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/motion.h"
#include "core/result.h"

namespace mg::core {

// p' = Ry(theta) p + (tx, 0, tz): theta radians (any value; not wrapped), tx and tz
// file units. The default is the identity.
struct FloorTransform {
  double theta = 0, tx = 0, tz = 0;
};

Eigen::Vector3d Apply(const FloorTransform& t, const Eigen::Vector3d& p);
// Apply(t, p) for callers that carry cos_t = std::cos(t.theta) and sin_t =
// std::sin(t.theta) (one transform applied to many points): the same values bit for
// bit (Apply is this with them), without the trigonometry.
inline Eigen::Vector3d ApplyWith(const FloorTransform& t, double cos_t, double sin_t, const Eigen::Vector3d& p) {
  return Eigen::Vector3d(cos_t * p.x() + sin_t * p.z() + t.tx, p.y(), -sin_t * p.x() + cos_t * p.z() + t.tz);
}
// A floor point given as (x, z).
Eigen::Vector2d Apply(const FloorTransform& t, const Eigen::Vector2d& xz);
inline Eigen::Vector2d ApplyXZ(const FloorTransform& t, const Eigen::Vector2d& xz) { return Apply(t, xz); }
// A world orientation: Ry(theta) * q.
Eigen::Quaterniond Apply(const FloorTransform& t, const Eigen::Quaterniond& q);
// A heading (yaw of a forward vector, atan2(fx, fz)): heading + theta (not wrapped).
double ApplyToHeading(const FloorTransform& t, double heading);

// Compose(a, b) = a o b: apply b first, then a.
FloorTransform Compose(const FloorTransform& a, const FloorTransform& b);
// Compose(a, b) for callers that carry cos_a = std::cos(a.theta) and sin_a =
// std::sin(a.theta): the same values bit for bit (Compose is this with them), without
// the trigonometry.
inline FloorTransform ComposeWith(const FloorTransform& a, double cos_a, double sin_a, const FloorTransform& b) {
  return FloorTransform{a.theta + b.theta, cos_a * b.tx + sin_a * b.tz + a.tx, -sin_a * b.tx + cos_a * b.tz + a.tz};
}
FloorTransform Inverse(const FloorTransform& t);

// The transform that takes a character standing at floor point `from` (x, z)
// facing `from_heading` to `to` facing `to_heading`:
// Apply(T, from) = to and ApplyToHeading(T, from_heading) = to_heading.
FloorTransform AlignFloor(const Eigen::Vector2d& from, double from_heading, const Eigen::Vector2d& to,
                          double to_heading);

// The joint that carries the character: the shallowest joint with position
// channels (ties: the first listed); -1 when no joint has any.
int CarrierJoint(const Skeleton& skeleton);

// Moves the whole character rigidly on the floor: rewrites the carrier's local
// translation and rotation, compensating through its parent's world transform
// per frame, so that every joint in the carrier's subtree ends up exactly at T
// applied to its old world position and orientation. Joints outside that subtree
// (a static reference root above a moving hips) stay where they are.
// Errors: kFailedPrecondition when no joint has position channels.
// Note: a carrier with only some position channels (e.g. just Yposition) gets a
// full 3-D translation here; a BVH writer can store only its listed channels.
Status ApplyFloorTransform(Motion& motion, const FloorTransform& t);
Status ApplyFloorTransform(Pose& pose, const Skeleton& skeleton, const FloorTransform& t);

}  // namespace mg::core
