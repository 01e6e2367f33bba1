// Motion warping (the lecture): add a smoothly weighted posture difference so that
// the clip meets a key posture at one frame and is unchanged away from it.
//   d            = p_key - m(T_key)                 (core/posture.h)
//   m_warped(f)  = m(f) + s(f) * d
// with s = 1 at the key frame, falling to 0 at key - ramp_in and key + ramp_out
// (s(f) = transition((key - f) / ramp_in) before the key, transition((f - key) /
// ramp_out) after it; transition defaults to TransitionSmoothstep, core/stitching.h)
// and 0 beyond. Ramps may reach past the clip's ends (those frames do not exist).
// Frames: local data as in core/motion.h; the key pose is a full local Pose (for
// example the current pose with a limb corrected by core/limb_ik.h).
#pragma once

#include <functional>
#include <span>

#include "core/motion.h"
#include "core/posture.h"
#include "core/result.h"

namespace mg::core {

// Returns the warped clip. At the key frame the result equals key_pose exactly.
// Errors (kInvalidArgument): key_frame out of range, negative ramps, key_pose sizes not
// matching the skeleton, non-finite key pose values.
Result<Motion> WarpToKeyframe(const Motion& m, int key_frame, const Pose& key_pose, int ramp_in_frames,
                              int ramp_out_frames,
                              const std::function<double(double)>& transition = nullptr);
// In place (no copy of the clip); same checks, *m unchanged on error.
Status WarpToKeyframeInPlace(Motion* m, int key_frame, const Pose& key_pose, int ramp_in_frames, int ramp_out_frames,
                             const std::function<double(double)>& transition = nullptr);

// General displacement: frame first_frame + i <- frame + weights[i] * d for every i
// (frames past the clip's end are ignored). Errors: d's sizes not matching, first_frame
// < 0, non-finite weights.
Status ApplyDisplacement(Motion* m, const PoseDelta& d, int first_frame, std::span<const double> weights);

}  // namespace mg::core
