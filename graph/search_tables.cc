#include "graph/search_tables.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <climits>

namespace mg::graph {

int DefaultReachFrames(const MotionGraph& g) { return static_cast<int>(std::lround(8.0 / g.database().frame_time)); }

double ComputeReach(const MotionGraph& g, const std::vector<float>& sample_arc, int reach_frames, std::vector<float>* reach) {
  const int row = reach_frames + 1;  // floats per node
  std::vector<float>& R = *reach;
  R.assign(static_cast<size_t>(g.num_nodes()) * row, 0.f);
  for (int m = 1; m <= reach_frames; ++m)
    for (int n = 0; n < g.num_nodes(); ++n) {
      float best = 0;
      for (int e : g.out_edges(n)) {
        const Edge& ed = g.edge(e);
        const float v = m < ed.num_frames ? sample_arc[ed.samples_offset + m]
                                          : static_cast<float>(ed.length) + R[static_cast<size_t>(ed.target) * row + (m - ed.num_frames)];
        best = std::max(best, v);
      }
      R[static_cast<size_t>(n) * row + m] = best;
    }
  // float rounding: widen slightly so the bounds stay below the truth.
  double rate = 0;
  for (int n = 0; n < g.num_nodes(); ++n) {
    for (int m = 1; m <= reach_frames; ++m) R[static_cast<size_t>(n) * row + m] *= 1 + 1e-5f;
    rate = std::max(rate, double(R[static_cast<size_t>(n) * row + reach_frames]) / reach_frames);
  }
  return rate;
}

SearchTables ComputeSearchTables(const MotionGraph& g, int reach_frames) {
  SearchTables t;
  const auto& db = g.database();
  const double bl = db.skeleton ? db.skeleton->CharacteristicLength() : 1.0;
  size_t total = 0;
  for (int e = 0; e < g.num_edges(); ++e) total = std::max(total, size_t(g.edge(e).samples_offset + g.edge(e).num_frames));
  t.sample_arc.assign(total, 0.f);
  double clip_len = 0, clip_frames = 0, mx = 0;
  for (int e = 0; e < g.num_edges(); ++e) {
    const Edge& ed = g.edge(e);
    const auto s = g.samples(ed);
    double acc = 0;
    for (int q = 0; q < ed.num_frames; ++q) {
      t.sample_arc[ed.samples_offset + q] = static_cast<float>(acc);
      const Eigen::Vector2d& nxt = q + 1 < ed.num_frames ? s[q + 1].position : g.next_sample(e).position;
      const double st = (nxt - s[q].position).norm();
      acc += st;
      mx = std::max(mx, st);
    }
    if (ed.kind == EdgeKind::kClip) {
      clip_len += ed.length;
      clip_frames += ed.num_frames;
    }
  }
  int min_tf = INT_MAX;
  for (int e = 0; e < g.num_edges(); ++e) {
    const Edge& ed = g.edge(e);
    if (ed.kind != EdgeKind::kTransition) continue;
    const Eigen::Vector2d& own = db.floor[ed.clip].position[ed.begin];  // the source clip's frame at the node
    t.transition_jump = std::max(t.transition_jump, (g.samples(ed)[0].position - own).norm());
    min_tf = std::min(min_tf, ed.num_frames);
  }
  if (min_tf != INT_MAX) t.transition_jump += 1e-6 * bl;
  t.min_transition_frames = min_tf == INT_MAX ? 1 : std::max(1, min_tf);
  t.node_sample.assign(g.num_nodes(), FloorSample{});
  for (int n = 0; n < g.num_nodes(); ++n)
    if (!g.out_edges(n).empty()) t.node_sample[n] = g.samples(g.edge(g.out_edges(n)[0]))[0];
  // float arc offsets lose precision on long edges: widen the largest step so bounds stay admissible.
  t.step_max = std::max(mx * (1 + 1e-5) + 1e-9 * bl, 1e-9 * bl);
  t.v_ref = clip_frames > 0 ? clip_len / clip_frames : t.step_max;
  t.v_ref = std::clamp(t.v_ref, 1e-6 * bl, t.step_max);
  t.reach_frames = reach_frames;
  t.reach_rate = ComputeReach(g, t.sample_arc, reach_frames, &t.reach);
  t.sustained_rate = std::clamp(t.reach_rate, t.v_ref, t.step_max);
  t.sustained_slack = SustainedSlack(g, t.sample_arc, t.reach, reach_frames, t.sustained_rate);
  return t;
}

double SustainedSlack(const MotionGraph& g, const std::vector<float>& sample_arc, const std::vector<float>& reach,
                      int reach_frames, double rate) {
  const double inv = 1 / rate;
  double node_slack = 0;  // max over n, m of reach[n][m] / rate - m
  const size_t row = static_cast<size_t>(reach_frames) + 1;
  for (int n = 0; n < g.num_nodes(); ++n) {
    const float* R = reach.data() + static_cast<size_t>(n) * row;
    for (int m = 1; m <= reach_frames; ++m) node_slack = std::max(node_slack, R[m] * inv - m);
  }
  // Over the stretches inside an edge: the largest sum of (step / rate - 1) over
  // consecutive steps (Kadane), the step after the last sample ending at the
  // edge's length, as Searcher::FramesAfter reads them.
  double edge_slack = 0;
  for (int e = 0; e < g.num_edges(); ++e) {
    const Edge& ed = g.edge(e);
    const float* arc = sample_arc.data() + ed.samples_offset;
    double run = 0;
    for (int q = 0; q < ed.num_frames; ++q) {
      const double next = q + 1 < ed.num_frames ? double(arc[q + 1]) : ed.length;
      run = std::max(0.0, run + (next - arc[q]) * inv - 1);
      edge_slack = std::max(edge_slack, run);
    }
  }
  return node_slack + edge_slack + 1e-3;
}

}  // namespace mg::graph
