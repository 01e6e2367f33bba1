#include "graph/search_tables.h"

#include <algorithm>
#include <cmath>
#include <memory>

namespace mg::graph {

int DefaultReachFrames(const MotionGraph& g) { return static_cast<int>(std::lround(8.0 / g.database().frame_time)); }

double ComputeReach(const MotionGraph& g, const std::vector<float>& cum, int M, std::vector<float>* reach) {
  const int W = M + 1;
  std::vector<float>& R = *reach;
  R.assign(static_cast<size_t>(g.num_nodes()) * W, 0.f);
  for (int m = 1; m <= M; ++m)
    for (int n = 0; n < g.num_nodes(); ++n) {
      float best = 0;
      for (int e : g.out_edges(n)) {
        const Edge& ed = g.edge(e);
        const float v = m < ed.num_frames ? cum[ed.samples_offset + m]
                                          : static_cast<float>(ed.length) + R[static_cast<size_t>(ed.target) * W + (m - ed.num_frames)];
        best = std::max(best, v);
      }
      R[static_cast<size_t>(n) * W + m] = best;
    }
  // float rounding: widen slightly so the bounds stay below the truth.
  double rate = 0;
  for (int n = 0; n < g.num_nodes(); ++n) {
    for (int m = 1; m <= M; ++m) R[static_cast<size_t>(n) * W + m] *= 1 + 1e-5f;
    rate = std::max(rate, double(R[static_cast<size_t>(n) * W + M]) / M);
  }
  return rate;
}

SearchTables ComputeSearchTables(const MotionGraph& g, int M) {
  SearchTables t;
  const auto& db = g.database();
  const double bl = db.skeleton ? db.skeleton->CharacteristicLength() : 1.0;
  size_t total = 0;
  for (int e = 0; e < g.num_edges(); ++e) total = std::max(total, size_t(g.edge(e).samples_offset + g.edge(e).num_frames));
  t.cum.assign(total, 0.f);
  std::vector<float> clip_steps;
  double clip_len = 0, clip_frames = 0, mx = 0;
  for (int e = 0; e < g.num_edges(); ++e) {
    const Edge& ed = g.edge(e);
    const auto s = g.samples(ed);
    double acc = 0;
    for (int q = 0; q < ed.num_frames; ++q) {
      t.cum[ed.samples_offset + q] = static_cast<float>(acc);
      const Eigen::Vector2d& nxt = q + 1 < ed.num_frames ? s[q + 1].position : g.next_sample(e).position;
      const double st = (nxt - s[q].position).norm();
      acc += st;
      mx = std::max(mx, st);
      if (ed.kind == EdgeKind::kClip) clip_steps.push_back(static_cast<float>(st));
    }
    if (ed.kind == EdgeKind::kClip) {
      clip_len += ed.length;
      clip_frames += ed.num_frames;
    }
  }
  t.head.assign(g.num_nodes(), FloorSample{});
  for (int n = 0; n < g.num_nodes(); ++n)
    if (!g.out_edges(n).empty()) t.head[n] = g.samples(g.edge(g.out_edges(n)[0]))[0];
  // float arc offsets lose precision on long edges: widen the largest step so bounds stay admissible.
  t.step_max = std::max(mx * (1 + 1e-5) + 1e-9 * bl, 1e-9 * bl);
  t.v_ref = clip_frames > 0 ? clip_len / clip_frames : t.step_max;
  if (!clip_steps.empty()) {
    const size_t k = clip_steps.size() * 95 / 100;
    std::nth_element(clip_steps.begin(), clip_steps.begin() + std::min(k, clip_steps.size() - 1), clip_steps.end());
    t.v_fast = clip_steps[std::min(k, clip_steps.size() - 1)];
  } else {
    t.v_fast = t.step_max;
  }
  t.v_ref = std::clamp(t.v_ref, 1e-6 * bl, t.step_max);
  t.v_fast = std::clamp(t.v_fast, t.v_ref, t.step_max);
  t.M = M;
  t.reach_rate = ComputeReach(g, t.cum, M, &t.reach);
  return t;
}

const SearchTables& SearchTablesOf(const MotionGraph& graph) {
  static const char key = 0;  // this module's Derived() key
  const void* tables = graph.Derived(&key, [](const MotionGraph& g) -> std::shared_ptr<const void> {
    return std::make_shared<const SearchTables>(ComputeSearchTables(g, DefaultReachFrames(g)));
  });
  return *static_cast<const SearchTables*>(tables);
}

}  // namespace mg::graph
