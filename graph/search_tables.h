// Graph-only tables of the path search (path_search.h): per-sample arc offsets,
// per-node first samples, the per-frame floor-step statistics the bounds use and
// the per-node reach over 8 s. They depend on nothing in a request, so they are
// computed once per graph, on the first search (SearchTablesOf, kept with the graph,
// thread-safe), and shared by every request on it; a request whose horizon is
// longer than 8 s gets a reach table of its own (ComputeReach).
//
// Units: file units (floor distances), graph frames.
#pragma once

#include <vector>

#include "graph/motion_graph.h"

namespace mg::graph {

struct SearchTables {
  // Per stored floor sample: arc length from its edge's first sample (float;
  // steps summed in double). The step after an edge's last sample goes into the
  // next edge's first one (Edge::length sums the same steps).
  std::vector<float> cum;
  std::vector<FloorSample> head;  // per node: the first sample of its out-edges (the node's own frame)
  // Per-frame floor steps: the largest (widened by 1e-5 relative, for the float
  // offsets), the mean over clip edges, and the 95th percentile of clip steps,
  // clamped to [1e-6 bl, step_max] and [v_ref, step_max].
  double step_max = 1, v_ref = 1, v_fast = 1;
  // reach[n * (M + 1) + m]: the longest floor distance any walk from node n
  // travels from its first frame to its m-th frame (m = 0..M), widened by 1e-5
  // relative so the bounds stay below the truth. M = round(8 s / frame time).
  int M = 0;
  std::vector<float> reach;
  double reach_rate = 0;  // max over nodes of reach[n][M] / M: the best sustained per-frame travel
};

// The graph's shared tables (the reach for DefaultReachFrames): computed on the
// first call for `graph` and kept with it (MotionGraph::Derived; thread-safe:
// concurrent first callers wait for the one computation), then shared by every
// request on that graph.
const SearchTables& SearchTablesOf(const MotionGraph& graph);
// All of it, the reach for M frames.
SearchTables ComputeSearchTables(const MotionGraph& graph, int M);
// The reach part alone, for M frames, from the per-sample offsets `cum`:
// fills *reach and returns reach_rate.
double ComputeReach(const MotionGraph& graph, const std::vector<float>& cum, int M, std::vector<float>* reach);
// M of the shared tables: round(8 s / the graph's frame time).
int DefaultReachFrames(const MotionGraph& graph);

}  // namespace mg::graph
