// Graph-only tables of the path search (path_search.h): per-sample arc
// offsets, per-node floor samples, per-frame floor-step statistics and the
// per-node reach over 8 s. They depend on nothing in a request: the serving
// bundle (serving_graph.h) computes them once per graph, when the graph is
// loaded or created, and every request on it shares them.
//
// Units: file units (floor distances), graph frames.
#pragma once

#include <cstddef>
#include <vector>

#include "graph/motion_graph.h"

namespace mg::graph {

struct SearchTables {
  // Per stored floor sample (indexed like MotionGraph's samples, by
  // Edge::samples_offset + q): the floor distance travelled from its edge's
  // first sample to it, file units (float; steps summed in double). The step
  // after an edge's last sample goes into the next edge's first one.
  std::vector<float> sample_arc;
  // Per node: the floor sample of the node's own frame (the first sample of
  // each of its out-edges), in its clip's coordinates.
  std::vector<FloorSample> node_sample;
  // Largest per-frame floor step over all edges, file units, widened by 1e-5
  // relative (and 1e-9 bl) so that bounds built on it stay admissible.
  double step_max = 1;
  // Mean per-frame floor step over clip edges (the objective's v_ref), file
  // units, clamped to [1e-6 bl, step_max].
  double v_ref = 1;
  // Frames M of the reach table: round(8 s / frame time) for the shared tables.
  int reach_frames = 0;
  // reach[n * (M + 1) + m], m = 0..M: the longest floor distance any walk from
  // node n travels from its first frame to its m-th, file units; widened by
  // 1e-5 relative so that it stays an upper bound.
  std::vector<float> reach;
  // max over nodes of reach[n][M] / M: the best sustained travel per frame.
  double reach_rate = 0;
  // reach_rate clamped to [v_ref, step_max]: the rate at which the search's
  // estimate of the frames still needed (Searcher::Tail) extrapolates past
  // the reach table, file units per frame.
  double sustained_rate = 1;
  // SustainedSlack(..., sustained_rate) of these tables, frames.
  double sustained_slack = 0;
  // A transition's first frame is already blended (Kovar's weight below 1), so
  // the walk's floor position steps into it up to this much farther than the
  // arc offsets count (the step to the source clip's own frame): the largest
  // such offset over the transition edges, file units, widened by 1e-6 bl.
  double transition_jump = 0;
  // Fewest frames of a transition edge (1 when there is none): at most
  // ceil(k / min_transition_frames) transitions start within k frames.
  int min_transition_frames = 1;
};

// All of the tables, the reach over `reach_frames` frames (the shared ones,
// ServingGraph::search_tables: over DefaultReachFrames).
SearchTables ComputeSearchTables(const MotionGraph& graph, int reach_frames);
// The reach alone over `reach_frames` frames, from `sample_arc`
// (SearchTables::sample_arc): fills *reach, returns reach_rate.
double ComputeReach(const MotionGraph& graph, const std::vector<float>& sample_arc, int reach_frames,
                    std::vector<float>* reach);
// Frames of the shared tables' reach: round(8 s / the graph's frame time).
int DefaultReachFrames(const MotionGraph& graph);
// The slack, in frames, of counting a distance at `rate` (file units per
// frame): for every node n and distance x >= 0,
//   FramesToTravel(row_n, M, x, rate) >= x / rate - slack,
// and for every stretch of frames o..q (o < q <= num_frames) inside one edge,
// its frames q - o >= (its travel) / rate - slack. Hence the frames the search
// estimates for x from any point of a walk (the rest of the edge it is on,
// then FramesToTravel from the edge's target) are >= x / rate - slack: a
// bound that does not depend on where the walk is. Two maxima, each >= 0:
// over nodes and m <= M of reach[n][m] / rate - m, and over edge stretches of
// travel / rate - frames; plus 1e-3 frames for float rounding.
double SustainedSlack(const MotionGraph& graph, const std::vector<float>& sample_arc, const std::vector<float>& reach,
                      int reach_frames, double rate);

// The fewest frames m in 0..M by which a walk from a node can have travelled x,
// read off the node's reach row (row = reach + n * (M + 1), non-decreasing):
// the first m with row[m] >= x, M + 1 when x > row[M]. std::lower_bound's
// index, found by branch-free halving (the search asks it millions of times with
// unpredictable comparisons).
inline int FramesToReach(const float* row, int reach_frames, float x) {
  const float* base = row;
  size_t n = static_cast<size_t>(reach_frames) + 1;
  while (n > 1) {
    const size_t half = n / 2;
    base = base[half - 1] < x ? base + half : base;
    n -= half;
  }
  return static_cast<int>(base - row) + (*base < x);
}

// The fewest frames after a node's first frame by which a walk from it can
// have travelled x (file units): from the node's reach row (FramesToReach) up
// to row[M], beyond it extrapolated at `rate` (file units per frame). With
// rate = step_max it is a lower bound for every walk; with the sustained rate,
// an estimate (the search's Tail).
inline double FramesToTravel(const float* row, int reach_frames, double x, double rate) {
  if (x <= 0) return 0;
  if (x <= row[reach_frames]) return static_cast<double>(FramesToReach(row, reach_frames, static_cast<float>(x)));
  return reach_frames + (x - row[reach_frames]) / rate;
}

}  // namespace mg::graph
