#include "graph/strong_components.h"

#include <boost/graph/compressed_sparse_row_graph.hpp>
#include <boost/graph/strong_components.hpp>
#include <utility>

namespace mg::graph {

int StrongComponents(int n, const std::vector<int>& offsets, const std::vector<int>& targets, std::vector<int>* comp) {
  using Csr = boost::compressed_sparse_row_graph<boost::directedS>;
  std::vector<std::pair<int, int>> edges;  // (source, target), by source, each source's edges in order
  edges.reserve(targets.size());
  for (int v = 0; v < n; ++v)
    for (int k = offsets[v]; k < offsets[v + 1]; ++k) edges.emplace_back(v, targets[k]);
  const Csr g(boost::edges_are_sorted, edges.begin(), edges.end(), static_cast<Csr::vertices_size_type>(n));
  comp->assign(n, 0);
  return static_cast<int>(
      boost::strong_components(g, boost::make_iterator_property_map(comp->begin(), boost::get(boost::vertex_index, g))));
}

}  // namespace mg::graph
