// A transition between two clip frames (Kovar, Gleicher, Pighin 2002).
//
// Transition A_i -> B_j: the window of k frames starting at A_i (A_i .. A_{i+k-1})
// matched the window ending at B_j (B_{j-k+1} .. B_j) after aligning B onto A on
// the floor with `align`. Playback: A up to A_{i-1}; then k blended frames
// p = 0..k-1 of A_{i+p} and align(B_{j-k+1+p}) with weight alpha(p) on A,
// alpha(p) = 2((p+1)/k)^3 - 3((p+1)/k)^2 + 1 (goes from ~1 to 0); then B from
// B_{j+1} on, in A's coordinates composed with `align`.
#pragma once

#include "core/floor_transform.h"

namespace mg::graph {

struct Transition {
  int from_clip = 0, from_frame = 0;  // A, i   (requires i + k <= frames(A))
  int to_clip = 0, to_frame = 0;      // B, j   (requires j - k + 1 >= 0 and j + 1 < frames(B))
  float cost = 0;                     // aligned window distance, RMS point distance / body length (unit-free)
  core::FloorTransform align;         // maps B's floor coordinates onto A's: A ~ align(B)
};

// Kovar's blend weight on the leaving clip for blended frame p of k.
inline double KovarAlpha(int p, int k) {
  const double x = static_cast<double>(p + 1) / k;
  return 2 * x * x * x - 3 * x * x + 1;
}

}  // namespace mg::graph
