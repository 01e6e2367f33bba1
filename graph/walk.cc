#include "graph/walk.h"

#include <string>

namespace mg::graph {

std::vector<FloorSample> WalkFloorSamples(const MotionGraph& g, const Walk& w,
                                          std::vector<core::FloorTransform>* transforms) {
  std::vector<FloorSample> out;
  core::FloorTransform W = w.start;
  if (transforms) transforms->clear();
  for (int e : w.edges) {
    const Edge& ed = g.edge(e);
    if (transforms) transforms->push_back(W);
    for (const FloorSample& s : g.samples(ed)) out.push_back({core::ApplyXZ(W, s.position), core::ApplyToHeading(W, s.heading)});
    if (ed.kind == EdgeKind::kTransition) W = core::Compose(W, ed.frame_change);
  }
  return out;
}

Status ValidateWalk(const MotionGraph& g, const Walk& w) {
  if (w.start_node < 0 || w.start_node >= g.num_nodes())
    return MakeError(ErrorCode::kInvalidArgument, "walk: start node " + std::to_string(w.start_node) + " out of range");
  int at = w.start_node;
  for (size_t n = 0; n < w.edges.size(); ++n) {
    const int e = w.edges[n];
    if (e < 0 || e >= g.num_edges())
      return MakeError(ErrorCode::kInvalidArgument, "walk: step " + std::to_string(n) + ": edge " + std::to_string(e) + " out of range");
    if (g.edge(e).source != at)
      return MakeError(ErrorCode::kInvalidArgument, "walk: step " + std::to_string(n) + ": edge " + std::to_string(e) +
                                                        " leaves node " + std::to_string(g.edge(e).source) +
                                                        ", expected node " + std::to_string(at));
    at = g.edge(e).target;
  }
  return Status::Ok();
}

}  // namespace mg::graph
