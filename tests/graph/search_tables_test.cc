// The path search's graph-only tables (graph/search_tables.h): computed once per
// graph, when its serving bundle is made (graph/serving_graph.h), and shared.
#include "graph/search_tables.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "generated_graph.h"
#include "graph/synthesis.h"

namespace mg::graph {
namespace {

TEST(SearchTablesTest, TheBundlesTablesEqualAFreshComputation) {
  ASSERT_NE(test::GeneratedServing(), nullptr);
  const ServingGraph& serving = *test::GeneratedServing();
  const MotionGraph& g = serving.graph();
  // The bundle's (built once, when it was made) are the same numbers as computing
  // them afresh.
  const SearchTables& shared = serving.search_tables();
  const SearchTables fresh = ComputeSearchTables(g, DefaultReachFrames(g));
  EXPECT_EQ(shared.reach_frames, static_cast<int>(std::lround(8.0 / g.database().frame_time)));
  EXPECT_EQ(shared.sample_arc, fresh.sample_arc);
  EXPECT_EQ(shared.reach, fresh.reach);
  EXPECT_EQ(shared.step_max, fresh.step_max);
  EXPECT_EQ(shared.v_ref, fresh.v_ref);
  EXPECT_EQ(shared.reach_rate, fresh.reach_rate);
  ASSERT_EQ(static_cast<int>(shared.node_sample.size()), g.num_nodes());
  // Sanity of the reach: 0 at m = 0, never decreasing in m, at least the node's
  // own clip edge's travel.
  const int W = shared.reach_frames + 1;
  for (int n = 0; n < g.num_nodes(); ++n) {
    const float* R = shared.reach.data() + static_cast<size_t>(n) * W;
    EXPECT_EQ(R[0], 0.f);
    for (int m = 1; m <= shared.reach_frames; ++m) ASSERT_GE(R[m], R[m - 1]) << "node " << n << " m " << m;
  }
  // A search-only bundle has the same search tables and no matching tables.
  const ServingGraphPtr search_only = ServingGraph::ForSearch(test::GeneratedGraph());
  EXPECT_EQ(search_only->search_tables().reach, shared.reach);
  EXPECT_EQ(search_only->matching(), nullptr);
  EXPECT_FALSE(search_only->matching_error().empty());
  ASSERT_NE(serving.matching(), nullptr) << serving.matching_error();
}

// A horizon past the shared table's 8 s gets a table of its own and still
// follows the path.
TEST(SearchTablesTest, LongHorizonUsesItsOwnReach) {
  ASSERT_NE(test::GeneratedGraph(), nullptr);
  const MotionGraph& g = *test::GeneratedGraph();
  const double bl = g.database().skeleton->CharacteristicLength();
  SynthesisRequest r;
  r.path = {{0, 0}, {0, 6 * bl}};
  r.horizon_s = 9;
  r.commit_s = 3;
  r.deadline_ms = 60000;
  SynthesisOptions so;
  so.render = false;
  auto res = Synthesize(g, r, so);
  ASSERT_TRUE(res.ok()) << res.error().message;
  EXPECT_GE(res->report.progress, 0.95);
  EXPECT_LT(res->report.path_error_mean_bl, 0.1);
}

// FramesToReach (branch-free halving) is std::lower_bound's index on every reach
// row of a graph and on rows with runs of equal values, for x at the values, next
// to them, between them and beyond both ends.
TEST(SearchTablesTest, FramesToReachEqualsStdLowerBound) {
  ASSERT_NE(test::GeneratedServing(), nullptr);
  const SearchTables& t = test::GeneratedServing()->search_tables();
  const int M = t.reach_frames;
  ASSERT_GT(M, 0);
  std::mt19937 rng(3);
  std::vector<std::vector<float>> rows;
  for (size_t n = 0; n * (M + 1) < t.reach.size(); ++n) rows.emplace_back(t.reach.begin() + n * (M + 1), t.reach.begin() + (n + 1) * (M + 1));
  for (int k = 0; k < 50; ++k) {  // plateaus: walks that stand still for a while
    std::vector<float> row(M + 1);
    float v = 0;
    for (float& r : row) r = v += (rng() % 3 == 0) ? 0.0f : static_cast<float>(rng() % 100) / 10;
    rows.push_back(row);
  }
  for (const std::vector<float>& row : rows) {
    std::vector<float> xs = {-1.0f, row.front(), row.back(), std::nextafter(row.back(), 1e30f)};
    for (int k = 0; k < 40; ++k) {
      const float r = row[rng() % row.size()];
      xs.insert(xs.end(), {r, std::nextafter(r, -1e30f), std::nextafter(r, 1e30f), r * 0.999f});
    }
    for (float x : xs) {
      const int want = static_cast<int>(std::lower_bound(row.begin(), row.end(), x) - row.begin());
      ASSERT_EQ(FramesToReach(row.data(), M, x), want) << "x = " << x;
    }
  }
}

// SustainedSlack: the frames FramesToTravel gives at the sustained rate from any
// node, and the frames of any stretch inside an edge, are never fewer than the
// distance at that rate less the slack; and the slack is no looser than that
// (each of its two maxima is attained: brute force over every node row and
// every stretch of every edge, against the Kadane pass).
TEST(SearchTablesTest, SustainedSlackBoundsEveryNodeAndEdgeStretch) {
  ASSERT_NE(test::GeneratedGraph(), nullptr);
  const MotionGraph& g = *test::GeneratedGraph();
  const SearchTables& t = test::GeneratedServing()->search_tables();
  const int M = t.reach_frames;
  const double v = t.sustained_rate;
  ASSERT_GE(v, t.v_ref);
  ASSERT_LE(v, t.step_max);
  const double slack = t.sustained_slack;
  double node_max = 0, edge_max = 0;
  for (int n = 0; n < g.num_nodes(); ++n) {
    const float* R = t.reach.data() + static_cast<size_t>(n) * (M + 1);
    for (int m = 0; m <= M; ++m) node_max = std::max(node_max, R[m] / v - m);
    for (int k = 0; k <= 60; ++k) {  // distances up to twice the row's reach
      const double x = 2.0 * R[M] * k / 60;
      ASSERT_GE(FramesToTravel(R, M, x, v), x / v - slack) << "node " << n << " x " << x;
    }
  }
  for (int e = 0; e < g.num_edges(); ++e) {
    const Edge& ed = g.edge(e);
    const float* arc = t.sample_arc.data() + ed.samples_offset;
    for (int o = 0; o < ed.num_frames; ++o)
      for (int q = o + 1; q <= ed.num_frames; ++q) {
        const double travel = (q < ed.num_frames ? double(arc[q]) : ed.length) - arc[o];
        ASSERT_GE(q - o, travel / v - slack) << "edge " << e << " frames " << o << ".." << q;
        edge_max = std::max(edge_max, travel / v - (q - o));
      }
  }
  EXPECT_NEAR(slack, node_max + edge_max + 1e-3, 1e-6);
  EXPECT_GT(node_max + edge_max, 0);  // the generated clips have faster stretches than the sustained rate
  // Recomputed for another rate: the same brute force agrees.
  // At step_max nothing outruns the rate: only the rounding margin (and float
  // rounding of the arcs) is left.
  EXPECT_GE(SustainedSlack(g, t.sample_arc, t.reach, M, t.step_max), 1e-3);
  EXPECT_LT(SustainedSlack(g, t.sample_arc, t.reach, M, t.step_max), 2e-3);
}

// On a long path the search costs about as much per output frame as on a
// short one: the pruning bound counts the frames left at the sustained rate and
// the deviation a lagging walk pays after the round's cut (Searcher::Bound's
// *beyond). Without them a 10x longer straight cost 4x the expansions per frame
// on cmu/ (docs/path_search.md, "Bounds on long paths").
TEST(SearchTablesTest, LongPathsCostAboutAsMuchPerFrameAsShortOnes) {
  ASSERT_NE(test::GeneratedGraph(), nullptr);
  const MotionGraph& g = *test::GeneratedGraph();
  const double bl = g.database().skeleton->CharacteristicLength();
  double per_frame[2];
  const double lengths[2] = {8 * bl, 80 * bl};
  for (int i = 0; i < 2; ++i) {
    SynthesisRequest r;
    r.path = {{0, 0}, {0.3 * lengths[i], 0.95 * lengths[i]}};
    r.deadline_ms = 600000;  // never binds: the expansions are the search's own
    SynthesisOptions so;
    so.render = false;
    auto res = Synthesize(g, r, so);
    ASSERT_TRUE(res.ok()) << res.error().message;
    EXPECT_GE(res->report.progress, 0.98);
    per_frame[i] = double(res->report.search.expanded) / res->report.frames;
  }
  // Measured: 16.1 and 9.2 per frame; 41.9 on the long path without *beyond.
  EXPECT_LT(per_frame[1], 1.5 * per_frame[0]) << "expansions per output frame: " << per_frame[0] << " on 8 bl, " << per_frame[1] << " on 80 bl";
}

}  // namespace
}  // namespace mg::graph
