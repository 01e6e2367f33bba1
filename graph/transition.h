// A transition between two clip frames (Kovar, Gleicher, Pighin 2002).
//
// Transition A_i -> B_j with blend window L (`window`): the L frames starting at A_i
// (A_i .. A_{i+L-1}) are blended with the L frames ending at B_j (B_{j-L+1} .. B_j),
// B aligned onto A on the floor with `align`. Playback: A up to A_{i-1}; then L blended
// frames p = 0..L-1 of A_{i+p} and align(B_{j-L+1+p}) with weight alpha(p) on A,
// alpha(p) = 2((p+1)/L)^3 - 3((p+1)/L)^2 + 1 (goes from ~1 to 0); then B from B_{j+1}
// on, in A's coordinates composed with `align`.
//
// L is the graph's window k (MotionGraph::window_frames) for a transition whose cost
// is at most kAutoThresholdMax, and longer for a costlier one (blend_window.h): the
// window is then the matched k-frame window extended on both sides with the same frame
// correspondence (A_x with B_{x - i + j - L + 1}), so `cost` and `align` stay those of
// the matched k frames.
#pragma once

#include "core/floor_transform.h"

namespace mg::graph {

struct Transition {
  int from_clip = 0, from_frame = 0;  // A, i   (requires i + L <= frames(A))
  int to_clip = 0, to_frame = 0;      // B, j   (requires j - L + 1 >= 0 and j + 1 < frames(B))
  float cost = 0;                     // aligned distance of the matched k-frame windows, RMS point distance / body length (unit-free)
  core::FloorTransform align;         // maps B's floor coordinates onto A's: A ~ align(B)
  int window = 0;                     // L, blended frames; 0 = the graph's k (MotionGraph::Build sets it)
};

// Kovar's blend weight on the leaving clip for blended frame p of k.
inline double KovarAlpha(int p, int k) {
  const double x = static_cast<double>(p + 1) / k;
  return 2 * x * x * x - 3 * x * x + 1;
}

}  // namespace mg::graph
