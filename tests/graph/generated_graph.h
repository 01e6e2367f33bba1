// The graph of the built-in generated locomotion set with default BuildParams,
// built once per test process (ctest runs one process per test) and shared
// read-only; null (with a test failure naming the error) when the build fails.
#pragma once

#include <gtest/gtest.h>

#include "core/locomotion_generator.h"
#include "graph/graph_builder.h"
#include "graph/serving_graph.h"

namespace mg::test {

inline const graph::MotionGraphPtr& GeneratedGraph() {
  static const graph::MotionGraphPtr graph = [] {
    auto out = graph::BuildGraph(core::GenerateLocomotionSet(), {}, graph::BuildParams{});
    EXPECT_TRUE(out.ok()) << out.error().message;
    return out.ok() ? out->graph : nullptr;
  }();
  return graph;
}

// Its serving bundle (search and matching tables), made once per test process as a
// server makes it at load; null when the graph is.
inline const graph::ServingGraphPtr& GeneratedServing() {
  static const graph::ServingGraphPtr serving = GeneratedGraph() ? graph::ServingGraph::Make(GeneratedGraph()) : nullptr;
  return serving;
}

}  // namespace mg::test
