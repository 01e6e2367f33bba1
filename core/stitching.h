// Motion stitching (the lecture): edit the second clip so it continues the first
// without a jump.
//   d      = m1(T1) - m2(0)                (posture difference, core/posture.h)
//   m2'(t) = m2(t) + s(t / Tr) * d         for t < Tr, m2(t) afterwards
// with s a transition function falling from s(0) = 1 to s(1) = 0 over the transition
// duration Tr (seconds). The result is m1 followed by m2' WITHOUT m2'(0): that frame
// equals m1(T1), so keeping it would show the seam pose twice (a one-frame freeze).
// Result frame count = n1 + n2 - 1; the frame after m1's last is m2'(frame_time).
//
// Root: d includes the root translation and rotation, so m2' starts exactly where m1
// ends and drifts back to m2's own placement over Tr. When m2 was recorded elsewhere
// in the room, align it to m1 on the floor first (core/floor_transform.h) so that d
// only carries the posture change.
#pragma once

#include <functional>

#include "core/motion.h"
#include "core/result.h"

namespace mg::core {

// Transition functions: u in [0, 1] is the progress through the transition (clamped);
// the value is the weight of the difference, 1 at u = 0 falling to 0 at u = 1.
using TransitionFunction = std::function<double(double)>;
double TransitionLinear(double u);      // 1 - u
double TransitionSmoothstep(double u);  // 2u^3 - 3u^2 + 1 = 1 - smoothstep(u): C1, zero slope at both ends
// Kovar et al. 2002 blend weight of the first clip for overlap frame p = 0..k-1 of k:
//   alpha(p) = 2((p+1)/k)^3 - 3((p+1)/k)^2 + 1, i.e. TransitionSmoothstep((p+1)/k);
// alpha(k-1) = 0 (the last overlap frame is the second clip), alpha(-1) would be 1.
double KovarAlpha(int p, int k);

// m1 then m2 stitched as above. transition_duration_s >= 0 (0: plain concatenation, m2
// keeps its jump). Errors (kInvalidArgument): an empty clip, different skeleton layouts
// (core/posture.h SameLayout), frame times differing by more than 1e-4 relative
// (resample first, core/time_warp.h), non-finite or negative duration, no function.
// The result has m1's skeleton, frame time and name.
Result<Motion> Stitch(const Motion& m1, const Motion& m2, double transition_duration_s,
                      const TransitionFunction& s = TransitionSmoothstep);

// Appends m2 stitched onto the end of *out in place (the building block for chaining
// many segments; Stitch(m1, m2) = copy of m1 then AppendStitched). When *out has no
// frames it becomes a copy of m2 (nothing to stitch to). Same checks as Stitch; on
// error *out is unchanged.
Status AppendStitched(Motion* out, const Motion& m2, double transition_duration_s,
                      const TransitionFunction& s = TransitionSmoothstep);

}  // namespace mg::core
