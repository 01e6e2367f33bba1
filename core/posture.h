// Posture and motion differences (the lecture's "posture difference" table), the
// algebra that motion warping, stitching and blending are built on.
//
//   posture o = (translation slots p_s, joint rotations R_j)    (core::Pose)
//   difference d = (displacements dp_s, rotations Rd_j)        (PoseDelta)
//
//   Add(o, d)        = o + d   : p + dp,        R Rd          (Rd applied in the joint's
//                                                             local frame, right-multiplied)
//   Subtract(o2, o1) = o2 - o1 : p2 - p1,       R1^T R2       (so o1 + (o2 - o1) = o2)
//   Scale(c, d)      = c * d   : c dp,          exp(c log Rd) (shortest arc, |log| <= pi)
//   Compose(d1, d2)  = d1 + d2 : dp1 + dp2,     Rd1 Rd2       (o + (d1 + d2) = (o + d1) + d2)
//
// Frames and units: translations are each slot's local translation in its parent's
// frame (the root's slot: world, file units); rotations are local, relative to each
// joint's default frame (see core/motion.h). A difference therefore lives in the same
// per-joint local frames; the root's entries are in the world frame.
// Not defined (deliberately absent): o1 + o2, c * o, d + o (not commutative).
//
// Preconditions (programmer errors, not checked in release): every operand of one
// call has the same joint and slot counts. Functions taking Motions validate and
// return errors instead.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "core/motion.h"
#include "core/result.h"

namespace mg::core {

struct PoseDelta {
  std::vector<Eigen::Vector3d> translations;  // per translation slot, parent frame, file units
  std::vector<Eigen::Quaterniond> rotations;  // per joint, local frame (R1^T R2)
};

// The zero difference (no displacement, identity rotations).
PoseDelta IdentityDelta(int num_joints, int num_slots);
PoseDelta IdentityDelta(const Skeleton& skeleton);

// o + d. `out` may alias `o`; it is resized as needed (no allocation when it
// already has the right sizes).
void Add(const Pose& o, const PoseDelta& d, Pose* out);
Pose Add(const Pose& o, const PoseDelta& d);

// o2 - o1. `out` is resized as needed.
void Subtract(const Pose& o2, const Pose& o1, PoseDelta* out);
PoseDelta Subtract(const Pose& o2, const Pose& o1);

// c * d (any real c, including negative: Scale(-1, d) is the inverse difference).
PoseDelta Scale(double c, const PoseDelta& d);

// d1 + d2: first d1, then d2 (rotations compose in the joint's local frame).
PoseDelta Compose(const PoseDelta& d1, const PoseDelta& d2);

// A difference in the tangent (log) space: rotation vectors instead of rotations.
// Scaling one difference by many weights (warping, stitching: o_t + s(t) d) needs
// log(Rd) once, then one exp per joint per frame.
struct PoseDeltaLog {
  std::vector<Eigen::Vector3d> translations;  // per slot, as PoseDelta
  std::vector<Eigen::Vector3d> rotvecs;       // per joint, log(Rd), |v| <= pi, local frame
};
PoseDeltaLog LogDelta(const PoseDelta& d);

// In place on raw frame data (num_joints rotations, num_slots translations, e.g. a
// Motion row via &motion.rotation(f, 0)): o <- o + c * d. No allocation.
void AddScaled(const PoseDeltaLog& d, double c, Eigen::Quaterniond* rotations, Eigen::Vector3d* translations);
// Frame f of `motion` <- frame f + c * d. f must be in range.
void AddScaled(const PoseDeltaLog& d, double c, Motion* motion, int f);

// Difference of two postures stored in Motions (frames f2 of m2 and f1 of m1), without
// building Pose objects: out = m2(f2) - m1(f1). Both clips must share the layout.
void SubtractFrames(const Motion& m2, int f2, const Motion& m1, int f1, PoseDelta* out);

// Motion difference (motion displacement map): per frame, d(f) = m2(f) - m1(f).
// Flat storage, frames x joints / frames x slots like Motion.
class MotionDelta {
 public:
  MotionDelta() = default;
  MotionDelta(int num_frames, int num_joints, int num_slots);  // identity differences

  int num_frames() const { return num_frames_; }
  int num_joints() const { return num_joints_; }
  int num_slots() const { return num_slots_; }
  Eigen::Quaterniond& rotation(int f, int j) { return rotations_[static_cast<size_t>(f) * num_joints_ + j]; }
  const Eigen::Quaterniond& rotation(int f, int j) const {
    return rotations_[static_cast<size_t>(f) * num_joints_ + j];
  }
  Eigen::Vector3d& translation(int f, int s) { return translations_[static_cast<size_t>(f) * num_slots_ + s]; }
  const Eigen::Vector3d& translation(int f, int s) const {
    return translations_[static_cast<size_t>(f) * num_slots_ + s];
  }
  PoseDelta Frame(int f) const;

 private:
  int num_frames_ = 0, num_joints_ = 0, num_slots_ = 0;
  std::vector<Eigen::Quaterniond> rotations_;
  std::vector<Eigen::Vector3d> translations_;
};

// m2 - m1, frame by frame. Errors (kInvalidArgument) when the frame counts differ or the
// skeletons have different joint/slot layouts.
Result<MotionDelta> Subtract(const Motion& m2, const Motion& m1);
// m + d, frame by frame (same checks). The result keeps m's skeleton, frame time, name.
Result<Motion> Add(const Motion& m, const MotionDelta& d);
// c * d, frame by frame.
MotionDelta Scale(double c, const MotionDelta& d);

// True when two skeletons give Motions the same frame layout (same joint count and the
// same translated joints), so their frames can be mixed. Same pointer is always compatible.
bool SameLayout(const Skeleton& a, const Skeleton& b);

}  // namespace mg::core
