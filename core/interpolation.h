// Interpolation of postures (the lecture's "linear interpolation of poses"):
// translations are lerped, every joint rotation (root included) is slerped on the
// shortest arc (core::Slerp). t = 0 gives a, t = 1 gives b; t outside [0, 1]
// extrapolates translations and rotations alike.
//
// Frames: inputs are local data (see core/motion.h); interpolating local rotations
// per joint is what keeps bone lengths intact. Interpolating two postures whose root
// placement differs (position, heading) interpolates the root too: align clips first
// (e.g. core/floor_transform.h) when only the body posture should blend.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/motion.h"

namespace mg::core {

// Raw rows (num_joints rotations, num_slots translations). Output may alias an input.
// t = 0 and t = 1 copy the input rows exactly.
void InterpolateRaw(const Eigen::Quaterniond* rot_a, const Eigen::Vector3d* trans_a, const Eigen::Quaterniond* rot_b,
                    const Eigen::Vector3d* trans_b, int num_joints, int num_slots, double t,
                    Eigen::Quaterniond* rot_out, Eigen::Vector3d* trans_out);

// a and b must have the same sizes; out is resized (no allocation if already sized)
// and may alias a or b.
void InterpolatePose(const Pose& a, const Pose& b, double t, Pose* out);
Pose InterpolatePose(const Pose& a, const Pose& b, double t);

// Frame fa of clip a interpolated with frame fb of clip b (same layout, see
// SameLayout in core/posture.h), written into out (resized as needed).
void InterpolateFrames(const Motion& a, int fa, const Motion& b, int fb, double t, Pose* out);

// The clip at a continuous time (seconds from frame 0), clamped to [0, duration()]:
// frames floor(time / frame_time) and the next, interpolated. Requires at least one
// frame. Times within 1e-9 frames of a frame return that frame exactly.
void SampleMotion(const Motion& m, double time_s, Pose* out);
Pose SampleMotion(const Motion& m, double time_s);

// Same, writing into frame `f_out` of `out` (same layout as m, frame in range): the
// allocation-free form used by resampling and time warping.
void SampleMotionInto(const Motion& m, double time_s, Motion* out, int f_out);

}  // namespace mg::core
