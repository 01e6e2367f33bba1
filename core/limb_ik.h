// Analytic two-bone limb IK (the lecture's "limb IK"; cf. Holden, "Simple Two Joint
// IK") for a chain a (hip / shoulder) -> b (knee / elbow) -> c (ankle / wrist), with
// target position t (world frame, file units):
//   step 1: rotate a and b about the bend axis n = (ab x ac) / |ab x ac| (world) so that
//           |ac| = |at| (cosine rule); a turns by (alpha - alpha'), b by (beta - beta'),
//           which keeps the direction of ac and changes only its length;
//   step 2: rotate a about (ac' x at) by the angle between them so that ac meets at.
// A world rotation R_g applied at joint j is converted into j's local rotation (which is
// expressed in j's DEFAULT frame, core/skeleton.h) by the lecture's method 1:
//   new R_j = R_j * (G_j^-1 R_g G_j),  G_j = j's world orientation (FK),
// which equals method 2 (new G_j = R_g G_j, then back to the default frame).
//
// Only the local rotations of a and b change (and c's, if keep_end_orientation).
// Joints outside a's subtree keep their world transforms; c's local rotation is kept, so
// c's world orientation turns with the limb unless keep_end_orientation is set.
//
// Special cases:
// - target farther than l1 + l2: the limb is fully extended towards it (the closest
//   reachable point, residual = |at| - (l1 + l2));
// - target closer than |l1 - l2|: the limb is folded as far as possible towards it
//   (residual = |l1 - l2| - |at|);
// - straight or fully folded limb (ab parallel to ac, no bend plane): the bend axis
//   comes from options.pole (the knee / elbow bends towards the pole), else from
//   options.previous_bend_axis_b (b's local frame, e.g. last frame's result), else a
//   deterministic axis perpendicular to ab (arbitrary: pass a pole for straight limbs);
// - a zero-length bone (coincident joints): step 1 is skipped, step 2 still aims c.
// Bone lengths are the current distances |ab|, |bc| (they equal the rest lengths
// unless b or c have position channels).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>

#include "core/motion.h"
#include "core/result.h"

namespace mg::core {

struct LimbChain {
  int a = -1;  // upper joint (hip / shoulder)
  int b = -1;  // middle joint (knee / elbow)
  int c = -1;  // end joint (ankle / wrist)
};

// The two-bone chain ending at end_joint, found by topology (not names): b is the first
// ancestor of end_joint at a different rest position (skipping zero-length bones such as
// CMU's OFFSET 0 0 0 joints), a the first ancestor of b at a different rest position
// than b. Among coincident candidates the lowest one with rotation channels is taken.
// "Different" means farther than 1e-9 * CharacteristicLength().
// Errors: end_joint out of range (kInvalidArgument); fewer than two bones above it
// (kNotFound).
Result<LimbChain> FindLimbChain(const Skeleton& skeleton, int end_joint);

struct LimbIkOptions {
  // World-frame direction the middle joint should bend towards; used only when the limb
  // is straight or fully folded (otherwise the current bend plane is kept).
  std::optional<Eigen::Vector3d> pole;
  // Bend axis in b's local frame, e.g. LimbIkResult::bend_axis_b of the previous frame;
  // used when the limb is straight and no usable pole is given.
  std::optional<Eigen::Vector3d> previous_bend_axis_b;
  // Also change c's local rotation so that c keeps its world orientation (a planted foot
  // keeps its angle on the floor).
  bool keep_end_orientation = false;
};

struct LimbIkResult {
  Eigen::Vector3d end_position = Eigen::Vector3d::Zero();  // c after the solve, world
  double residual = 0;          // |c - target| after the solve, file units
  bool reachable = true;        // |at| within [|l1 - l2|, l1 + l2]
  Eigen::Vector3d bend_axis_b = Eigen::Vector3d::Zero();  // unit bend axis in b's local frame (0 if none)
};

// Solves in place on one frame's raw local data (num_joints rotations, num_slots
// translations, e.g. &motion.rotation(f, 0) / &motion.translation(f, 0)). No allocation.
// Errors (kInvalidArgument): joints out of range or not an ancestor chain a > b > c,
// non-finite target or pole.
Result<LimbIkResult> LimbIk(const Skeleton& skeleton, const LimbChain& chain, const Eigen::Vector3d& target,
                            Eigen::Quaterniond* rotations, const Eigen::Vector3d* translations,
                            const LimbIkOptions& options = {});
// Same on a Pose (sizes must match the skeleton, else kInvalidArgument).
Result<LimbIkResult> LimbIk(const Skeleton& skeleton, const LimbChain& chain, const Eigen::Vector3d& target, Pose* pose,
                            const LimbIkOptions& options = {});

}  // namespace mg::core
