#include "graph/serving_graph.h"

#include <utility>

#include "graph/feature_search.h"

namespace mg::graph {

std::shared_ptr<const ServingGraph> ServingGraph::ForSearch(MotionGraphPtr graph) {
  std::shared_ptr<ServingGraph> s(new ServingGraph);
  s->search_ = ComputeSearchTables(*graph, DefaultReachFrames(*graph));
  s->graph_ = std::move(graph);
  s->matching_error_ = "motion matching tables not built for this graph (a graph-search-only bundle)";
  return s;
}

std::shared_ptr<const ServingGraph> ServingGraph::Make(MotionGraphPtr graph,
                                                       std::shared_ptr<const MatchingTables> matching) {
  std::shared_ptr<ServingGraph> s(new ServingGraph);
  s->search_ = ComputeSearchTables(*graph, DefaultReachFrames(*graph));
  if (!matching) {
    auto built = BuildMatchingTables(graph->database());
    if (built.ok())
      matching = std::move(built).value();
    else
      s->matching_error_ = built.error().message;
  }
  s->matching_ = std::move(matching);
  s->graph_ = std::move(graph);
  return s;
}

}  // namespace mg::graph
