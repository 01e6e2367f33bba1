// Walk: a path through a MotionGraph, the unit exchanged between the search
// (which finds it) and the renderer (which turns it into a clip).
#pragma once

#include <vector>

#include "core/floor_transform.h"
#include "graph/motion_graph.h"

namespace mg::graph {

struct Walk {
  int start_node = 0;                 // node the first edge leaves from
  core::FloorTransform start;         // W0: maps the first edge's source-clip floor coordinates to the world
  std::vector<int> edges;             // edge indices; edge(e[n]).target == edge(e[n+1]).source
};

// World floor samples of every output frame of the walk, in order: for each edge
// W(sample) with W composed with frame_change after each transition edge.
// When `transforms` is given it receives the W in force at the start of each edge.
std::vector<FloorSample> WalkFloorSamples(const MotionGraph& graph, const Walk& walk,
                                          std::vector<core::FloorTransform>* transforms = nullptr);

// Checks connectivity and indices; error names the first bad step.
Status ValidateWalk(const MotionGraph& graph, const Walk& walk);

}  // namespace mg::graph
