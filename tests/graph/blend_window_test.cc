// Blend length from cost (graph/blend_window.h): the rule and the window's growth.
#include "graph/blend_window.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <utility>

namespace mg::graph {
namespace {

TEST(BlendWindowTest, CostlierTransitionsGetProportionallyLongerBlends) {
  const double base = 0.06;
  EXPECT_EQ(BlendFrames(0.01, 10, base, 2), 10);
  EXPECT_EQ(BlendFrames(0.06, 10, base, 2), 10);     // at the base cost: the window
  EXPECT_EQ(BlendFrames(0.0601, 10, base, 2), 11);   // just over: one frame more
  EXPECT_EQ(BlendFrames(0.066, 10, base, 2), 11);    // exactly 11 windows' worth (rounding)
  EXPECT_EQ(BlendFrames(0.09, 10, base, 2), 15);
  EXPECT_EQ(BlendFrames(0.12, 10, base, 2), 20);
  EXPECT_EQ(BlendFrames(0.5, 10, base, 2), 20);      // capped at max_scale windows
  EXPECT_EQ(BlendFrames(0.09, 10, base, 1), 10);     // max_scale 1: Kovar's fixed blend
  EXPECT_EQ(BlendFrames(0.09, 10, base, 1.55), 15);  // floor(15.5)
  EXPECT_EQ(BlendFrames(0.2, 3, base, 2), 6);
  // The blend's pose change per frame stays at most the base cost's over k frames.
  for (double c = 0.001; c < 0.12; c += 0.0007) {
    const int L = BlendFrames(c, 10, base, 2);
    EXPECT_LE(c / L, base / 10 * (1 + 1e-9)) << c;
    EXPECT_LE(L, std::max(10, 1 + static_cast<int>(10 * c / base))) << c;  // no longer than needed
  }
  EXPECT_DOUBLE_EQ(MaxBlendedCost(10, base, 2), 0.12);
  EXPECT_DOUBLE_EQ(MaxBlendedCost(10, base, 1), 0.06);
  EXPECT_DOUBLE_EQ(MaxBlendedCost(10, base, 1.55), 0.09);
}

TEST(BlendWindowTest, TheWindowGrowsAtBothEndsAndUsesTheOtherWhereOneLacksRoom) {
  auto grow = [](int extra, int before, int after) {
    auto e = ExtendWindow(extra, before, after);
    return e ? std::make_pair(e->before, e->after) : std::make_pair(-1, -1);
  };
  EXPECT_EQ(grow(0, 0, 0), std::make_pair(0, 0));
  EXPECT_EQ(grow(0, -5, -1), std::make_pair(0, 0));
  EXPECT_EQ(grow(4, 10, 10), std::make_pair(2, 2));
  EXPECT_EQ(grow(5, 10, 10), std::make_pair(2, 3));
  EXPECT_EQ(grow(5, 0, 10), std::make_pair(0, 5));
  EXPECT_EQ(grow(5, 10, 1), std::make_pair(4, 1));
  EXPECT_EQ(grow(5, 3, 2), std::make_pair(3, 2));
  EXPECT_EQ(grow(6, 3, 2), std::make_pair(-1, -1));  // no room for the blend
  EXPECT_EQ(grow(1, -1, 0), std::make_pair(-1, -1));
}

}  // namespace
}  // namespace mg::graph
