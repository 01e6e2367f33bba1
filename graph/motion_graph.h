// MotionGraph: the frozen, immutable graph served to searches, shared across
// threads as std::shared_ptr<const MotionGraph>. Searches never mutate it; each
// request owns its scratch state.
//
// Nodes are choice points (clip, frame): frames where a kept transition leaves
// (A, i) or arrives (B, j + 1) - see transition.h. Edges:
//  - kClip: plays frames [begin, end) of one clip, from node (c, begin) to node (c, end).
//  - kTransition: plays the k blended frames of a transition, from node (A, i) to
//    node (B, j + 1); afterwards the character's floor frame is composed with
//    transition.align.
// A walk is a sequence of edges, each starting where the previous one ended; its
// output frames are the concatenation of the edges' frames.
//
// Floor coordinates. Each edge's floor samples (position (x, z) in file units and
// heading in radians, of core::TravelFrame's joint) are stored in the coordinates
// of the edge's *source clip*. A search carries a FloorTransform W (clip -> world):
// the world sample is W(sample); after a transition edge W := Compose(W, align).
//
// Built by BuildMotionGraph from a MotionDatabase and candidate transitions: the
// graph is assembled with Boost.Graph, dead ends are pruned by keeping the largest
// strongly connected component (boost::strong_components), then frozen into CSR arrays.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include "core/result.h"
#include "graph/motion_database.h"
#include "graph/transition.h"

namespace mg::graph {

enum class EdgeKind : unsigned char { kClip, kTransition };

struct Node {
  int clip = 0;
  int frame = 0;
};

struct FloorSample {
  Eigen::Vector2d position{0, 0};  // (x, z), file units, source-clip coordinates
  double heading = 0;              // radians, yaw of the forward axis, same coordinates
};

struct Edge {
  int source = 0, target = 0;   // node indices
  EdgeKind kind = EdgeKind::kClip;
  int clip = 0;                 // kClip: the clip; kTransition: the leaving clip A
  int begin = 0, end = 0;       // kClip: frames [begin, end); kTransition: [i, i + k) of A
  int transition = -1;          // kTransition: index into transitions()
  int num_frames = 0;           // output frames this edge contributes
  float cost = 0;               // kTransition: transition cost; kClip: 0
  double length = 0;            // floor distance travelled (file units): steps from each output frame to the next, the last one into the frame that follows the edge
  int samples_offset = 0;       // floor samples of this edge: samples()[samples_offset .. + num_frames)
  core::FloorTransform frame_change;  // identity for kClip; transition.align for kTransition
};

struct GraphStats {
  int clips_in = 0;            // clips in the database
  int frames_in = 0;           // frames in the database
  int candidate_transitions = 0;
  int transitions = 0;         // kept (inside the largest SCC)
  int nodes = 0, edges = 0;
  int frames_kept = 0;         // frames covered by kept clip edges
  int clips_kept = 0;          // clips with at least one kept clip edge
  double scc_share = 0;        // frames_kept / frames_in
};

struct GraphAssemblyOptions {
  int window_frames = 10;      // k: blend / window length in frames
};

struct MatchingTables;  // feature_search.h

class MotionGraph {
 public:
  ~MotionGraph();
  // Assembles, prunes (largest SCC) and freezes. Fails with kUnsatisfiable when no
  // strongly connected component with a transition exists ("no usable SCC: ...
  // try a larger threshold").
  static Result<std::shared_ptr<const MotionGraph>> Build(std::shared_ptr<const MotionDatabase> database,
                                                          std::vector<Transition> candidates,
                                                          const GraphAssemblyOptions& options);
  // The share of the frames that Build's graph of `candidates` keeps (its
  // stats().scc_share), from Build's pruning alone: no edges, floor samples or search
  // tables. 0 where Build fails. The automatic threshold's trial graphs
  // (ConnectivityThreshold) need only this.
  static double SccShareOf(const MotionDatabase& database, std::vector<Transition> candidates,
                           const GraphAssemblyOptions& options);

  const MotionDatabase& database() const { return *database_; }
  const std::shared_ptr<const MotionDatabase>& database_ptr() const { return database_; }
  int window_frames() const { return window_frames_; }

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
  std::span<const FloorSample> samples(const Edge& e) const {
    return {samples_.data() + e.samples_offset, static_cast<size_t>(e.num_frames)};
  }
  // The floor sample of the frame that follows edge e (source-clip coordinates of e).
  const FloorSample& next_sample(int e) const { return next_samples_[e]; }
  const std::vector<Transition>& transitions() const { return transitions_; }
  const GraphStats& stats() const { return stats_; }
  // Node with the given clip/frame, or -1.
  int FindNode(int clip, int frame) const;
  // The node at or before (clip, frame) on the same clip, or -1 when the clip has none.
  int NodeAtOrBefore(int clip, int frame) const;
  // A deterministic default start: the node of the clip whose kept part is longest, earliest frame.
  int default_start_node() const { return default_start_; }
  // Read-only data that another module derives from the frozen graph and keeps
  // with it, e.g. the path search's tables (search_tables.h SearchTablesOf): the
  // object make(*this) returns on the first call with `key` (the address of a
  // variable of the module that defines it), kept for the graph's lifetime.
  // Thread-safe: concurrent first callers wait for the one build. The graph
  // neither knows the type nor reads the data; the caller casts the result.
  using DeriveFn = std::shared_ptr<const void> (*)(const MotionGraph& graph);
  const void* Derived(const void* key, DeriveFn make) const;
  // Motion matching's features and their search index (feature_search.h): the
  // ones installed by InstallMatching (the graph file's stored features), else
  // built from the database on the first call (thread-safe, kept for the graph's
  // lifetime). Null, with *error set when given, when the database cannot be
  // matched (no two feet, every clip too short).
  const MatchingTables* matching(std::string* error = nullptr) const;
  // Sets the tables before the graph is shared (graph file loading); ignored
  // once matching() has run or tables were installed.
  void InstallMatching(std::unique_ptr<const MatchingTables> tables) const;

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
  struct DerivedEntry;  // one Derived() key: its once_flag and object
  mutable std::mutex derived_mutex_;  // guards derived_'s list (not the builds)
  mutable std::vector<std::unique_ptr<DerivedEntry>> derived_;
  mutable std::once_flag matching_once_;
  mutable std::unique_ptr<const MatchingTables> matching_;
  mutable std::string matching_error_;
};

using MotionGraphPtr = std::shared_ptr<const MotionGraph>;

}  // namespace mg::graph
