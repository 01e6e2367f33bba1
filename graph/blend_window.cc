#include "graph/blend_window.h"

#include <algorithm>
#include <cmath>

namespace mg::graph {

namespace {

// floor(k * max_scale) frames, at least k (k alone when max_scale <= 1 or NaN).
int LongestBlendFrames(int k, double max_scale) {
  return max_scale > 1 ? std::max(k, static_cast<int>(std::floor(k * max_scale + 1e-9))) : k;
}

}  // namespace

int BlendFrames(double cost, int k, double base_cost, double max_scale) {
  const int longest = LongestBlendFrames(k, max_scale);
  if (!(cost > base_cost) || !(base_cost > 0) || longest == k) return k;
  // 1e-9: a cost exactly at a multiple of base_cost / k gets that multiple, not one more.
  const double wanted = std::ceil(k * cost / base_cost - 1e-9);
  return wanted >= longest ? longest : std::max(k, static_cast<int>(wanted));
}

double MaxBlendedCost(int k, double base_cost, double max_scale) {
  return base_cost * LongestBlendFrames(k, max_scale) / k;
}

std::optional<BlendExtension> ExtendWindow(int extra, int room_before, int room_after) {
  room_before = std::max(0, room_before);
  room_after = std::max(0, room_after);
  if (extra <= 0) return BlendExtension{};
  if (extra > room_before + room_after) return std::nullopt;
  BlendExtension e;
  e.before = std::min(extra / 2, room_before);
  e.after = std::min(extra - e.before, room_after);
  e.before = extra - e.after;  // what the end after could not take
  return e;
}

}  // namespace mg::graph
