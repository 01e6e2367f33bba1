// Motion blending (the lecture): m(t) = (1 - s(t)) m1(t) + s(t) m2(t), frame by frame,
// as interpolation of postures (core/interpolation.h: lerp translations, slerp every
// joint rotation). s = 0 gives m1, s = 1 gives m2.
//
// Both clips must have the same skeleton layout (core/posture.h SameLayout), the same
// frame count and frame times within 1e-4 relative; the result has m1's skeleton,
// frame time and name. Clips are blended as stored: align their roots on the floor
// first (core/floor_transform.h) when they were recorded in different places or
// headings, and time-align them (core/time_warp.h) when their phases differ.
#pragma once

#include <functional>
#include <span>
#include <vector>

#include "core/motion.h"
#include "core/result.h"

namespace mg::core {

// s(u): weight of m2 as a function of the normalised time u = f / (n - 1) in [0, 1]
// (u = 0 for a one-frame clip).
Result<Motion> Blend(const Motion& m1, const Motion& m2, const std::function<double(double)>& s);
// Explicit per-frame weights of m2: weights.size() must equal the frame count.
Result<Motion> BlendWithWeights(const Motion& m1, const Motion& m2, std::span<const double> weights);

// Kovar et al. 2002 transition over k overlapping frames: frame p of the result is
// m1_tail[p] and m2_head[p] interpolated with weight alpha[p] for m1_tail (so weight
// 1 - alpha[p] for m2_head). Both clips must have k >= 1 frames. Default alpha:
// KovarAlphaWeights(k) (core/stitching.h KovarAlpha), whose last value is 0, i.e. the
// last frame equals m2_head's last frame and playback can continue in m2 from there.
Result<Motion> BlendTransition(const Motion& m1_tail, const Motion& m2_head);
Result<Motion> BlendTransition(const Motion& m1_tail, const Motion& m2_head, std::span<const double> alpha);

// alpha(p) for p = 0..k-1 (empty for k <= 0).
std::vector<double> KovarAlphaWeights(int k);

}  // namespace mg::core
