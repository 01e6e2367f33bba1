// Strongly connected components of a directed graph given in compressed rows (CSR):
// Boost.Graph's strong_components (Tarjan) on a compressed_sparse_row_graph, depth-first
// from vertex 0, 1, ... over each vertex's out-edges in order, so the component numbers
// are those boost gives any graph type with the same vertex and edge order (a caller
// picking among components by number, the first of the largest, picks the same one).
// Used by the graph's pruning (motion_graph.cc) for every trial graph of the automatic
// threshold: compressed rows build without the vector per vertex of an adjacency_list.
#pragma once

#include <vector>

namespace mg::graph {

// Vertices 0 .. n-1; the out-edges of v are targets[offsets[v] .. offsets[v + 1]),
// in order (offsets: n + 1 entries, targets in [0, n)). Writes comp[v] (n entries) and
// returns the number of components.
int StrongComponents(int n, const std::vector<int>& offsets, const std::vector<int>& targets, std::vector<int>* comp);

}  // namespace mg::graph
