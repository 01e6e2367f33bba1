// Strongly connected components of a directed graph in compressed rows (CSR), with the
// component numbers boost::strong_components gives the same graph: its Tarjan variant
// (root = the vertex of least discover time reached through unfinished vertices),
// depth-first from vertex 0, 1, ... over each vertex's out-edges in order, a component
// numbered when its root finishes. So a caller that picks among components by number
// (the first of the largest) picks the same one. Iterative: no recursion depth limit.
// Used by the graph's pruning (motion_graph.cc), which runs it for every trial graph of
// the automatic threshold; boost's adjacency_list allocated a vector per vertex there.
#pragma once

#include <vector>

namespace mg::graph {

// Vertices 0 .. n-1; the out-edges of v are targets[offsets[v] .. offsets[v + 1]),
// in order (offsets: n + 1 entries, targets in [0, n)). Writes comp[v] (n entries) and
// returns the number of components.
int StrongComponents(int n, const std::vector<int>& offsets, const std::vector<int>& targets, std::vector<int>* comp);

}  // namespace mg::graph
