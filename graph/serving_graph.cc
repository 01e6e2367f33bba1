#include "graph/serving_graph.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "core/kinematics.h"
#include "graph/feature_search.h"
#include "graph/motion_quality.h"

namespace mg::graph {

double EstimateTurnRadius(const MotionGraph& g) {
  const MotionDatabase& db = g.database();
  const double bl = db.skeleton ? db.skeleton->CharacteristicLength() : 1.0;
  const int w = std::max(1, static_cast<int>(std::lround(1.0 / db.frame_time)));
  const double min_angle = 10.0 * M_PI / 180 * (w * db.frame_time);
  std::vector<double> radii;
  for (const core::FloorTrajectory& fl : db.floor) {
    const int n = static_cast<int>(fl.position.size());
    for (int f = w; f + w < n; f += std::max(1, w / 6)) {
      const Eigen::Vector2d d1 = fl.position[f] - fl.position[f - w], d2 = fl.position[f + w] - fl.position[f];
      const double l1 = d1.norm(), l2 = d2.norm();
      if (l1 < 0.1 * bl || l2 < 0.1 * bl) continue;
      const double ang = std::atan2(std::abs(d1.x() * d2.y() - d1.y() * d2.x()), d1.dot(d2));
      if (ang < min_angle) continue;
      radii.push_back(0.5 * (l1 + l2) / ang);
    }
  }
  if (radii.empty()) return 0;
  const size_t k = radii.size() / 5;
  std::nth_element(radii.begin(), radii.begin() + k, radii.end());
  return radii[k];
}

namespace {

// ServingGraph::source_acceleration: over every database clip.
double SourceAcceleration(const MotionGraph& graph) {
  double mx = 0;
  for (const core::Motion& m : graph.database().clips)
    if (m.num_joints() > 0) mx = std::max(mx, LargestJointAcceleration(core::GlobalPositions(m), m.num_joints(), m.frame_time()));
  return mx;
}

}  // namespace

std::shared_ptr<const ServingGraph> ServingGraph::ForSearch(MotionGraphPtr graph) {
  std::shared_ptr<ServingGraph> s(new ServingGraph);
  s->search_ = ComputeSearchTables(*graph, DefaultReachFrames(*graph));
  s->turn_radius_ = EstimateTurnRadius(*graph);
  s->source_acceleration_ = SourceAcceleration(*graph);
  s->graph_ = std::move(graph);
  s->matching_error_ = "motion matching tables not built for this graph (a graph-search-only bundle)";
  return s;
}

std::shared_ptr<const ServingGraph> ServingGraph::Make(MotionGraphPtr graph,
                                                       std::shared_ptr<const MatchingTables> matching) {
  std::shared_ptr<ServingGraph> s(new ServingGraph);
  s->search_ = ComputeSearchTables(*graph, DefaultReachFrames(*graph));
  s->turn_radius_ = EstimateTurnRadius(*graph);
  s->source_acceleration_ = SourceAcceleration(*graph);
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
