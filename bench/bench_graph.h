// The graph a benchmark measures: a saved graph file (`file`, else $MOGRAPH_GRAPH),
// else one built with default BuildParams from $MOGRAPH_DATA/cmu (MOGRAPH_DEFAULT_DATA,
// the shared data next to the repository, when unset). *from (optional) names which.
// Returned as its serving bundle (graph/serving_graph.h): the search and matching
// tables built here, once, as a server builds them at load, before anything is timed.
// Shared by mm_quality_bench, feature_search_bench, session_bench and synth_bench.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>

#include "core/result.h"
#include "graph/graph_builder.h"
#include "graph/graph_file.h"
#include "graph/serving_graph.h"

namespace mg::bench {

inline std::filesystem::path BenchDataDir() {
  const char* env = std::getenv("MOGRAPH_DATA");
  return env && *env ? std::filesystem::path(env) : std::filesystem::path(MOGRAPH_DEFAULT_DATA);
}

inline Result<graph::ServingGraphPtr> LoadOrBuildBenchGraph(std::string file, std::string* from = nullptr) {
  if (file.empty())
    if (const char* env = std::getenv("MOGRAPH_GRAPH"); env && *env) file = env;
  if (!file.empty()) {
    auto loaded = graph::LoadGraph(file);
    if (!loaded.ok()) return loaded.error();
    if (from) *from = file;
    return graph::ServingGraph::Make(loaded->graph, loaded->matching);
  }
  const std::filesystem::path cmu = BenchDataDir() / "cmu";
  auto built = graph::BuildGraphFromFiles({cmu}, graph::BuildParams{});
  if (!built.ok()) return built.error();
  if (from) *from = cmu.string() + " (built, default BuildParams)";
  return graph::ServingGraph::Make(built->graph);
}

}  // namespace mg::bench
