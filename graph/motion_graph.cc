#include "graph/motion_graph.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <tuple>

#include "core/rotation.h"
#include "graph/strong_components.h"

namespace mg::graph {
namespace {

FloorSample Transform(const core::FloorTransform& T, const FloorSample& s) {
  return {core::ApplyXZ(T, s.position), core::ApplyToHeading(T, s.heading)};
}

FloorSample SampleOf(const core::FloorTrajectory& f, int frame) { return {f.position[frame], f.heading[frame]}; }

// Choice-point structure for a set of transitions: per clip, sorted node frames.
struct Layout {
  std::vector<std::vector<int>> frames;  // per clip
  std::vector<int> first_node;           // per clip, index of its first node
  int num_nodes = 0;
  // Per clip c and frame f in [0, frames of c]: the first node at or after f, at
  // node_at[slot[c] + f] (what a binary search of frames[c] gives, without it).
  std::vector<int> slot, node_at;
  int NodeOf(int clip, int frame) const { return node_at[slot[clip] + frame]; }
};

// The transitions' frames must lie in their clips (CheckCandidates): from_frame and
// to_frame + 1 in [0, frames of the clip].
Layout MakeLayout(const MotionDatabase& db, const std::vector<Transition>& ts) {
  Layout l;
  const int nc = db.num_clips();
  l.slot.resize(nc + 1, 0);
  for (int c = 0; c < nc; ++c) l.slot[c + 1] = l.slot[c] + db.clips[c].num_frames() + 1;
  // Mark the node frames, then read them back in order (sorted, unique).
  std::vector<uint8_t> is_node(l.slot[nc], 0);
  for (const Transition& t : ts) {
    is_node[l.slot[t.from_clip] + t.from_frame] = 1;
    is_node[l.slot[t.to_clip] + t.to_frame + 1] = 1;
  }
  l.frames.assign(nc, {});
  l.first_node.resize(nc);
  l.node_at.resize(l.slot[nc]);
  for (int c = 0; c < nc; ++c) {
    l.first_node[c] = l.num_nodes;
    const int s0 = l.slot[c], s1 = l.slot[c + 1];
    for (int s = s0; s < s1; ++s)
      if (is_node[s]) l.frames[c].push_back(s - s0);
    int next = l.num_nodes + static_cast<int>(l.frames[c].size());
    for (int s = s1 - 1; s >= s0; --s) {
      if (is_node[s]) --next;
      l.node_at[s] = next;
    }
    l.num_nodes += static_cast<int>(l.frames[c].size());
  }
  return l;
}

// Every candidate names existing clips and leaves room for its blend window (a window
// of 0 becomes k); costs and alignments are finite (frames come from files,
// graph_file.h, and may be anything).
Status CheckCandidates(const MotionDatabase& db, std::vector<Transition>& candidates, int k) {
  for (size_t n = 0; n < candidates.size(); ++n) {
    Transition& t = candidates[n];
    auto bad = [&](const std::string& what) {
      return MakeError(ErrorCode::kInvalidArgument, "graph: transition " + std::to_string(n) + ": " + what);
    };
    if (t.from_clip < 0 || t.from_clip >= db.num_clips() || t.to_clip < 0 || t.to_clip >= db.num_clips())
      return bad("clip index out of range");
    if (t.window == 0) t.window = k;
    if (t.window < 1) return bad("blend window of " + std::to_string(t.window) + " frames, expected >= 1");
    const int w = t.window;
    // 64-bit: frames come from files (graph_file.h) and may be anything.
    if (t.from_frame < 0 || int64_t{t.from_frame} + w > db.clips[t.from_clip].num_frames())
      return bad("leaving frame " + std::to_string(t.from_frame) + " leaves no room for a " + std::to_string(w) +
                 "-frame window in clip '" + db.sources[t.from_clip].name + "'");
    if (int64_t{t.to_frame} - w + 1 < 0 || int64_t{t.to_frame} + 1 >= db.clips[t.to_clip].num_frames())
      return bad("arriving frame " + std::to_string(t.to_frame) + " out of range in clip '" +
                 db.sources[t.to_clip].name + "'");
    if (!std::isfinite(t.cost) || !std::isfinite(t.align.theta) || !std::isfinite(t.align.tx) ||
        !std::isfinite(t.align.tz))
      return bad("non-finite cost or alignment");
  }
  return Status::Ok();
}

// One pass of the pruning: the transitions of the largest strongly connected
// component (size = frames covered by its clip edges and transition windows) among
// those holding a transition; *all_in when that component is the whole graph.
// kUnsatisfiable when no transition lies on a cycle.
Result<std::vector<Transition>> LargestComponent(const MotionDatabase& db, const std::vector<Transition>& kept,
                                                 int candidate_count, bool* all_in) {
  Layout l = MakeLayout(db, kept);
  const int nn = l.num_nodes;
  std::vector<int> node_clip(nn), node_frame(nn);
  for (int c = 0; c < db.num_clips(); ++c)
    for (size_t q = 0; q < l.frames[c].size(); ++q) {
      const int n = l.first_node[c] + static_cast<int>(q);
      node_clip[n] = c;
      node_frame[n] = l.frames[c][q];
    }
  std::vector<int> from(kept.size()), to(kept.size());
  for (size_t i = 0; i < kept.size(); ++i) {
    from[i] = l.NodeOf(kept[i].from_clip, kept[i].from_frame);
    to[i] = l.NodeOf(kept[i].to_clip, kept[i].to_frame + 1);
  }
  // Out-edges per node: the clip edge to the next node of its clip first, then the
  // transitions leaving it in `kept` order (strong_components.h numbers components in
  // the order a graph built so gives).
  std::vector<int> offsets(nn + 1, 0), targets;
  for (int n = 0; n + 1 < nn; ++n) offsets[n + 1] += node_clip[n] == node_clip[n + 1];
  for (int f : from) ++offsets[f + 1];
  for (int n = 0; n < nn; ++n) offsets[n + 1] += offsets[n];
  targets.resize(offsets[nn]);
  std::vector<int> fill(offsets.begin(), offsets.end() - 1);
  for (int n = 0; n + 1 < nn; ++n)
    if (node_clip[n] == node_clip[n + 1]) targets[fill[n]++] = n + 1;
  for (size_t i = 0; i < kept.size(); ++i) targets[fill[from[i]]++] = to[i];
  std::vector<int> comp;
  const int num_comp = nn ? StrongComponents(nn, offsets, targets, &comp) : 0;
  // Size of a component = frames covered by its clip edges (both ends inside).
  std::vector<long> frames_in(num_comp, 0);
  std::vector<int> has_transition(num_comp, 0);
  for (int n = 0; n + 1 < nn; ++n)
    if (node_clip[n] == node_clip[n + 1] && comp[n] == comp[n + 1]) frames_in[comp[n]] += node_frame[n + 1] - node_frame[n];
  for (size_t i = 0; i < kept.size(); ++i) {
    if (comp[from[i]] == comp[to[i]]) {
      has_transition[comp[from[i]]] = 1;
      frames_in[comp[from[i]]] += kept[i].window;
    }
  }
  int best = -1;
  for (int c = 0; c < num_comp; ++c)
    if (has_transition[c] && (best < 0 || frames_in[c] > frames_in[best])) best = c;
  if (best < 0)
    return MakeError(ErrorCode::kUnsatisfiable,
                     "graph: no usable strongly connected component: " + std::to_string(candidate_count) +
                         " candidate transitions, none on a cycle; try a larger threshold");
  std::vector<Transition> next;
  for (size_t i = 0; i < kept.size(); ++i)
    if (comp[from[i]] == best && comp[to[i]] == best) next.push_back(kept[i]);
  *all_in = next.size() == kept.size();
  if (*all_in)
    for (int n = 0; n < nn; ++n) *all_in = *all_in && comp[n] == best;
  return next;
}

// Build's checks of the database and candidates, then its pruning to the largest
// strongly connected component, repeated until stable (a second pass only merges split
// points of dropped transitions).
Result<std::vector<Transition>> PrunedToLargestComponent(const MotionDatabase& db, std::vector<Transition> candidates,
                                                         int k) {
  if (db.num_clips() == 0) return MakeError(ErrorCode::kInvalidArgument, "graph: empty database");
  if (db.floor.size() != db.clips.size())
    return MakeError(ErrorCode::kFailedPrecondition, "graph: database not finalized");
  if (k < 1) return MakeError(ErrorCode::kInvalidArgument, "graph: window_frames must be >= 1, got " + std::to_string(k));
  MG_RETURN_IF_ERROR(CheckCandidates(db, candidates, k));
  const int candidate_count = static_cast<int>(candidates.size());
  std::vector<Transition> kept = std::move(candidates);
  for (int pass = 0; pass < 4; ++pass) {
    bool all_in = false;
    auto next = LargestComponent(db, kept, candidate_count, &all_in);
    if (!next.ok()) return next.error();
    kept = std::move(next).value();
    if (all_in) break;
  }
  return kept;
}

// The edges' floor samples, flat: edge e's frames at samples[e.samples_offset ...], the
// floor sample after its last frame at next_samples[e].
struct EdgeArrays {
  std::vector<Edge> edges;
  std::vector<FloorSample> samples, next_samples;

  void Add(Edge e, const std::vector<FloorSample>& s, const FloorSample& next) {
    e.samples_offset = static_cast<int>(samples.size());
    e.num_frames = static_cast<int>(s.size());
    double len = 0;
    for (size_t q = 0; q < s.size(); ++q)
      len += ((q + 1 < s.size() ? s[q + 1].position : next.position) - s[q].position).norm();
    e.length = len;
    samples.insert(samples.end(), s.begin(), s.end());
    next_samples.push_back(next);
    edges.push_back(e);
  }
};

// Out-edges grouped by source node: clip edge first, then transitions in sorted order.
// A transition edge's floor samples blend both clips' floor paths with Kovar's weights
// over its blend window.
EdgeArrays MakeEdges(const MotionDatabase& db, const std::vector<Transition>& kept, const std::vector<Node>& nodes,
                     const Layout& l) {
  EdgeArrays out;
  std::vector<std::vector<int>> trans_from(l.num_nodes);
  for (size_t t = 0; t < kept.size(); ++t) trans_from[l.NodeOf(kept[t].from_clip, kept[t].from_frame)].push_back(int(t));
  std::vector<FloorSample> buf;
  for (int n = 0; n < l.num_nodes; ++n) {
    const Node nd = nodes[n];
    const auto& fl = db.floor[nd.clip];
    if (n + 1 < l.num_nodes && nodes[n + 1].clip == nd.clip) {
      Edge e;
      e.source = n;
      e.target = n + 1;
      e.kind = EdgeKind::kClip;
      e.clip = nd.clip;
      e.begin = nd.frame;
      e.end = nodes[n + 1].frame;
      buf.clear();
      for (int f = e.begin; f < e.end; ++f) buf.push_back(SampleOf(fl, f));
      out.Add(e, buf, SampleOf(fl, e.end));
    }
    for (int ti : trans_from[n]) {
      const Transition& t = kept[ti];
      Edge e;
      e.source = n;
      e.target = l.NodeOf(t.to_clip, t.to_frame + 1);
      e.kind = EdgeKind::kTransition;
      e.clip = t.from_clip;
      e.begin = t.from_frame;
      const int k = t.window;
      e.end = t.from_frame + k;
      e.transition = ti;
      e.cost = t.cost;
      e.frame_change = t.align;
      const auto& fb = db.floor[t.to_clip];
      buf.clear();
      for (int p = 0; p < k; ++p) {
        const double a = KovarAlpha(p, k);
        const FloorSample sa = SampleOf(fl, t.from_frame + p);
        const FloorSample sb = Transform(t.align, SampleOf(fb, t.to_frame - k + 1 + p));
        buf.push_back({a * sa.position + (1 - a) * sb.position,
                       sa.heading + (1 - a) * core::WrapAngle(sb.heading - sa.heading)});
      }
      out.Add(e, buf, Transform(t.align, SampleOf(fb, t.to_frame + 1)));
    }
  }
  return out;
}

// CSR offsets and edge ids by source and by target (edges already grouped by source).
void MakeAdjacency(const std::vector<Edge>& edges, int num_nodes, std::vector<int>* out_offsets,
                   std::vector<int>* out_ids, std::vector<int>* in_offsets, std::vector<int>* in_ids) {
  const int ne = static_cast<int>(edges.size());
  out_offsets->assign(num_nodes + 1, 0);
  in_offsets->assign(num_nodes + 1, 0);
  for (const Edge& e : edges) {
    ++(*out_offsets)[e.source + 1];
    ++(*in_offsets)[e.target + 1];
  }
  for (int n = 0; n < num_nodes; ++n) {
    (*out_offsets)[n + 1] += (*out_offsets)[n];
    (*in_offsets)[n + 1] += (*in_offsets)[n];
  }
  out_ids->resize(ne);
  in_ids->resize(ne);
  std::vector<int> out_fill(out_offsets->begin(), out_offsets->end() - 1);
  std::vector<int> in_fill(in_offsets->begin(), in_offsets->end() - 1);
  for (int e = 0; e < ne; ++e) {
    (*out_ids)[out_fill[edges[e].source]++] = e;
    (*in_ids)[in_fill[edges[e].target]++] = e;
  }
}

}  // namespace

Result<std::shared_ptr<const MotionGraph>> MotionGraph::Build(std::shared_ptr<const MotionDatabase> database,
                                                              std::vector<Transition> candidates,
                                                              const GraphAssemblyOptions& options) {
  if (!database) return MakeError(ErrorCode::kInvalidArgument, "graph: empty database");
  const MotionDatabase& db = *database;
  const int k = options.window_frames;
  const int candidate_count = static_cast<int>(candidates.size());
  auto pruned = PrunedToLargestComponent(db, std::move(candidates), k);
  if (!pruned.ok()) return pruned.error();
  std::vector<Transition> kept = std::move(pruned).value();

  // Freeze into CSR arrays.
  auto graph = std::shared_ptr<MotionGraph>(new MotionGraph());
  MotionGraph& mg = *graph;
  mg.database_ = database;
  mg.window_frames_ = k;
  std::sort(kept.begin(), kept.end(), [](const Transition& a, const Transition& b) {
    return std::tie(a.from_clip, a.from_frame, a.to_clip, a.to_frame) < std::tie(b.from_clip, b.from_frame, b.to_clip, b.to_frame);
  });
  mg.transitions_ = kept;
  Layout l = MakeLayout(db, kept);
  for (int c = 0; c < db.num_clips(); ++c)
    for (int f : l.frames[c]) mg.nodes_.push_back({c, f});
  EdgeArrays edges = MakeEdges(db, kept, mg.nodes_, l);
  mg.edges_ = std::move(edges.edges);
  mg.samples_ = std::move(edges.samples);
  mg.next_samples_ = std::move(edges.next_samples);
  const int nn = l.num_nodes, ne = static_cast<int>(mg.edges_.size());
  MakeAdjacency(mg.edges_, nn, &mg.out_offsets_, &mg.out_ids_, &mg.in_offsets_, &mg.in_ids_);

  // Stats and default start.
  GraphStats& st = mg.stats_;
  st.clips_in = db.num_clips();
  st.frames_in = db.num_frames();
  st.candidate_transitions = candidate_count;
  st.transitions = static_cast<int>(kept.size());
  st.nodes = nn;
  st.edges = ne;
  std::vector<int> clip_frames(db.num_clips(), 0);
  for (const Edge& e : mg.edges_)
    if (e.kind == EdgeKind::kClip) clip_frames[e.clip] += e.num_frames;
  for (int c = 0; c < db.num_clips(); ++c) {
    st.frames_kept += clip_frames[c];
    st.clips_kept += clip_frames[c] > 0;
  }
  st.scc_share = st.frames_in ? static_cast<double>(st.frames_kept) / st.frames_in : 0;
  const int best_clip = static_cast<int>(std::max_element(clip_frames.begin(), clip_frames.end()) - clip_frames.begin());
  mg.default_start_ = l.frames[best_clip].empty() ? 0 : l.first_node[best_clip];
  return std::shared_ptr<const MotionGraph>(graph);
}

double MotionGraph::SccShareOf(const MotionDatabase& database, std::vector<Transition> candidates,
                               const GraphAssemblyOptions& options) {
  auto kept = PrunedToLargestComponent(database, std::move(candidates), options.window_frames);
  if (!kept.ok() || database.num_frames() == 0) return 0;
  // Build's frames_kept: the frames of its clip edges, which join consecutive nodes of a clip.
  const Layout l = MakeLayout(database, kept.value());
  long long frames_kept = 0;
  for (const std::vector<int>& f : l.frames)
    if (!f.empty()) frames_kept += f.back() - f.front();
  return static_cast<double>(frames_kept) / database.num_frames();
}

int MotionGraph::FindNode(int clip, int frame) const {
  auto it = std::lower_bound(nodes_.begin(), nodes_.end(), Node{clip, frame},
                             [](const Node& a, const Node& b) { return std::tie(a.clip, a.frame) < std::tie(b.clip, b.frame); });
  return it != nodes_.end() && it->clip == clip && it->frame == frame ? static_cast<int>(it - nodes_.begin()) : -1;
}

int MotionGraph::NodeAtOrBefore(int clip, int frame) const {
  auto it = std::upper_bound(nodes_.begin(), nodes_.end(), Node{clip, frame},
                             [](const Node& a, const Node& b) { return std::tie(a.clip, a.frame) < std::tie(b.clip, b.frame); });
  if (it == nodes_.begin()) return -1;
  --it;
  return it->clip == clip ? static_cast<int>(it - nodes_.begin()) : -1;
}

}  // namespace mg::graph
