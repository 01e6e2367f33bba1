// Blend length from a transition's cost.
//
// A transition's cost c (transition.h: RMS aligned point distance of the matched
// k-frame windows over the body length) is how far its blend moves the pose. The
// automatic threshold accepts transitions up to a base cost (kAutoThresholdMax) over
// the base window of k frames. A costlier transition is blended over proportionally
// more frames,
//   L = ceil(k * c / base_cost), at most floor(k * max_scale),
// so that its blend changes the pose no faster per frame than a transition at the
// base cost does over k frames (c / L <= base_cost / k; acceleration, ~ c / L^2, is
// lower still). Wang & Bodenheimer (2004, "Computing the duration of motion
// transitions") found the best transition duration to grow with the pose difference.
// A transition at or below the base cost keeps L = k: max_scale 1 is Kovar's fixed
// blend, and the largest accepted cost is base_cost * floor(k * max_scale) / k.
//
// The L-frame window is the matched one extended by `before` frames before its start
// and `after` frames after its end, on both clips at once, so the frame
// correspondence of the match is kept (transition.h).
#pragma once

#include <optional>

namespace mg::graph {

// Frames a transition of `cost` is blended over (>= k; k when cost <= base_cost or
// max_scale <= 1). cost, base_cost: body lengths; k >= 1.
int BlendFrames(double cost, int k, double base_cost, double max_scale);

// The largest cost BlendFrames can absorb: base_cost * floor(k * max_scale) / k.
double MaxBlendedCost(int k, double base_cost, double max_scale);

struct BlendExtension {
  int before = 0, after = 0;  // frames added before the window's start / after its end
};

// `extra` frames split between the two ends: half before (rounded down), the rest
// after, moved to the other end where one lacks room. room_before / room_after: how
// many frames each end can grow on both clips. nullopt when extra > room_before +
// room_after.
std::optional<BlendExtension> ExtendWindow(int extra, int room_before, int room_after);

}  // namespace mg::graph
