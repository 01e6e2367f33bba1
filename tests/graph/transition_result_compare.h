// Test helper: two transition-search results are the same (mode, threshold,
// counts, pairs evaluated, every transition with its window, reference cost and
// alignment, the distance image, the feature normalisation). For the checks that
// a change of threads, memo merging or propagation leaves the result alone.
#pragma once

#include <gtest/gtest.h>

#include <string>
#include <tuple>

#include "graph/transition_finder.h"

namespace mg::graph {

inline void ExpectSameTransitionResult(const TransitionFinderResult& a, const TransitionFinderResult& b, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_EQ(a.mode_used, b.mode_used);
  EXPECT_EQ(a.threshold_used, b.threshold_used);
  EXPECT_EQ(a.threshold_mode, b.threshold_mode);
  EXPECT_EQ(a.pairs_evaluated, b.pairs_evaluated);
  EXPECT_EQ(a.local_minima, b.local_minima);
  EXPECT_EQ(a.minima_below_threshold, b.minima_below_threshold);
  EXPECT_EQ(a.dropped_by_contacts, b.dropped_by_contacts);
  EXPECT_EQ(a.dropped_no_blend_room, b.dropped_no_blend_room);
  ASSERT_EQ(a.candidates.size(), b.candidates.size());
  for (size_t i = 0; i < a.candidates.size(); ++i) {
    const Transition &x = a.candidates[i], &y = b.candidates[i];
    ASSERT_EQ(std::tie(x.from_clip, x.from_frame, x.to_clip, x.to_frame, x.window),
              std::tie(y.from_clip, y.from_frame, y.to_clip, y.to_frame, y.window))
        << "transition " << i;
    EXPECT_EQ(x.cost, y.cost) << "transition " << i;
    EXPECT_EQ(std::tie(x.align.theta, x.align.tx, x.align.tz), std::tie(y.align.theta, y.align.tx, y.align.tz))
        << "transition " << i;
  }
  EXPECT_EQ(a.image.width, b.image.width);
  EXPECT_EQ(a.image.values, b.image.values);
  EXPECT_EQ(a.feature_normalisation.offset, b.feature_normalisation.offset);
  EXPECT_EQ(a.feature_normalisation.scale, b.feature_normalisation.scale);
  EXPECT_EQ(a.feature_normalisation.projection, b.feature_normalisation.projection);
}

}  // namespace mg::graph
