// MotionGraph: the frozen graph the searches walk. Immutable once built, shared across
// threads as MotionGraphPtr; a search keeps all its state outside it, and what the
// searches derive from the graph (their tables) is kept beside it, in the serving
// bundle (serving_graph.h).
//
// Nodes are choice points (clip, frame): the frames where a kept transition leaves
// (A, i) or arrives (B, j + 1) (transition.h). Edges:
//  - kClip: plays frames [begin, end) of one clip, from node (c, begin) to node (c, end);
//  - kTransition: plays the L blended frames of a transition (its window: k or longer,
//    transition.h), from node (A, i) to node (B, j + 1); after it the character's
//    floor frame is composed with frame_change.
// A walk is a sequence of edges, each starting where the previous one ended; its output
// frames are the edges' frames in order.
//
// Floor coordinates: an edge's floor samples (core::TravelFrame's joint) are in the
// coordinates of the edge's source clip. A search carries a FloorTransform W (clip ->
// world); the world sample is W(sample), and after a transition edge
// W := Compose(W, frame_change).
//
// MotionGraph::Build assembles the graph (Boost.Graph) from a MotionDatabase and
// candidate transitions, keeps its largest strongly connected component (every node
// reaches every other: no dead ends) and freezes it into CSR arrays.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/result.h"
#include "graph/motion_database.h"
#include "graph/transition.h"

namespace mg::graph {

enum class EdgeKind : unsigned char { kClip, kTransition };

// A choice point: frame `frame` (graph frames) of clip `clip` (an index into
// database().clips). Nodes are numbered by clip, then frame; every node has at least one
// edge in and one out (the graph is strongly connected).
struct Node {
  int clip = 0;
  int frame = 0;
};

// Where the character stands on the floor at one frame, in the coordinates of the clip
// the frame comes from (source-clip coordinates; a search maps them to the world).
struct FloorSample {
  Eigen::Vector2d position{0, 0};  // (x, z), file units
  double heading = 0;              // yaw of the forward axis, radians, atan2(fx, fz)
};

struct Edge {
  int source = 0, target = 0;   // node indices: where the edge starts and ends
  EdgeKind kind = EdgeKind::kClip;
  // kClip: the clip played, frames [begin, end). kTransition: the leaving clip A and
  // its frames [i, i + L) that the blend starts from (L = the transition's window).
  int clip = 0;
  int begin = 0, end = 0;
  int transition = -1;          // kTransition: index into transitions(); kClip: -1
  int num_frames = 0;           // output frames the edge plays: end - begin (kTransition: L)
  float cost = 0;               // kTransition: the transition's distance (transition.h); kClip: 0
  // Floor distance travelled, file units: the steps from each of its output frames to
  // the next, the last one into the frame that follows the edge (next_sample).
  double length = 0;
  int samples_offset = 0;       // the edge's floor samples: samples()[samples_offset, + num_frames)
  // Source-clip floor coordinates before the edge -> after it: identity for kClip,
  // transition.align for kTransition.
  core::FloorTransform frame_change;
};

struct GraphStats {
  int clips_in = 0;            // clips in the database
  int frames_in = 0;           // frames in the database
  int candidate_transitions = 0;  // transitions Build was given
  int transitions = 0;         // transitions kept (inside the largest SCC)
  int nodes = 0, edges = 0;
  int frames_kept = 0;         // frames played by kept clip edges
  int clips_kept = 0;          // clips with at least one kept clip edge
  double scc_share = 0;        // frames_kept / frames_in
};

struct GraphAssemblyOptions {
  // k, graph frames: the window the transitions were matched with (the build's,
  // BuildParams), and the blend window of a transition whose own window is 0.
  int window_frames = 10;
};

class MotionGraph {
 public:
  // Assembles, prunes (largest SCC) and freezes. Fails with kUnsatisfiable when no
  // strongly connected component with a transition exists ("no usable SCC: ...
  // try a larger threshold").
  static Result<std::shared_ptr<const MotionGraph>> Build(std::shared_ptr<const MotionDatabase> database,
                                                          std::vector<Transition> candidates,
                                                          const GraphAssemblyOptions& options);
  // The share of the frames that Build's graph of `candidates` keeps (its
  // stats().scc_share), from Build's pruning alone: no edges or floor samples.
  // 0 where Build fails. The automatic threshold's trial graphs
  // (ConnectivityThreshold) need only this.
  static double SccShareOf(const MotionDatabase& database, std::vector<Transition> candidates,
                           const GraphAssemblyOptions& options);

  // The clips the nodes and edges index (all of them, kept or not), shared.
  const MotionDatabase& database() const { return *database_; }
  const std::shared_ptr<const MotionDatabase>& database_ptr() const { return database_; }
  int window_frames() const { return window_frames_; }  // k (GraphAssemblyOptions::window_frames)

  int num_nodes() const { return static_cast<int>(nodes_.size()); }
  int num_edges() const { return static_cast<int>(edges_.size()); }
  const Node& node(int n) const { return nodes_[n]; }
  const Edge& edge(int e) const { return edges_[e]; }
  // Edge indices leaving / entering node n (CSR).
  std::span<const int> out_edges(int n) const {
    return {out_ids_.data() + out_offsets_[n], static_cast<size_t>(out_offsets_[n + 1] - out_offsets_[n])};
  }
  std::span<const int> in_edges(int n) const {
    return {in_ids_.data() + in_offsets_[n], static_cast<size_t>(in_offsets_[n + 1] - in_offsets_[n])};
  }
  // The floor samples of e's output frames, one a frame (source-clip coordinates of e).
  std::span<const FloorSample> samples(const Edge& e) const {
    return {samples_.data() + e.samples_offset, static_cast<size_t>(e.num_frames)};
  }
  // The floor sample of the frame that follows edge e (source-clip coordinates of e).
  const FloorSample& next_sample(int e) const { return next_samples_[e]; }
  // The kept transitions, indexed by Edge::transition.
  const std::vector<Transition>& transitions() const { return transitions_; }
  const GraphStats& stats() const { return stats_; }
  // The node at exactly (clip, frame), or -1.
  int FindNode(int clip, int frame) const;
  // The node at or before (clip, frame) on the same clip, or -1 when the clip has none.
  int NodeAtOrBefore(int clip, int frame) const;
  // The start when a request names none: the first node of the clip with the most
  // frames kept (the lowest clip index on a tie).
  int default_start_node() const { return default_start_; }

 private:
  MotionGraph() = default;
  std::shared_ptr<const MotionDatabase> database_;
  int window_frames_ = 10;
  std::vector<Node> nodes_;
  std::vector<Edge> edges_;
  std::vector<int> out_offsets_, out_ids_, in_offsets_, in_ids_;
  std::vector<FloorSample> samples_;
  std::vector<FloorSample> next_samples_;
  std::vector<Transition> transitions_;   // kept transitions only; Edge::transition indexes this
  GraphStats stats_;
  int default_start_ = 0;
};

using MotionGraphPtr = std::shared_ptr<const MotionGraph>;

}  // namespace mg::graph
