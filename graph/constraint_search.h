// Timed constraints on a walk, solved by dynamic programming over the
// time-expanded graph (states = (node, output frame)).
//
// Pose constraints are hard: PoseSchedule tabulates, backwards in time, for every
// (pose stage, output frame, node) whether the remaining pose constraints can
// still be met, so the path search (path_search.h) only ever enters states from
// which every pose is reachable in its time window, and a request whose poses
// cannot be met is recognised before any search (Diagnose says which pose and
// the nearest time it can be played at). Location and duration constraints are
// terms and limits of the search objective; CheckConstraints measures how well
// a finished walk meets all three kinds.
//
// Time: output frame f plays at f * frame_time seconds (the graph's frame time).
#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "core/result.h"
#include "graph/motion_graph.h"
#include "graph/path_search.h"
#include "graph/synthesis_request.h"
#include "graph/walk.h"

namespace mg::graph {

// A pose constraint placed on the graph.
struct PoseTarget {
  int index = 0;                 // into SynthesisRequest::poses
  int clip = 0, frame = 0;       // the graph frame used: the requested one, or the nearest frame of that clip a clip edge plays
  int edge = -1;                 // the kClip edge that plays it
  int offset = 0;                // frame - edge.begin
  int earliest = 0, latest = 0;  // output frames at which it may play (inclusive)
};

// Places request poses on the graph, sorted by time (ties: request order). The
// window is [ceil((t - tol) / dt), floor((t + tol) / dt)], or the frame nearest
// t when that is empty. Errors: kNotFound for an unknown clip,
// kInvalidArgument for a frame outside the clip, kUnsatisfiable when no frame
// of the clip is kept in the graph or the window lies before time 0.
Result<std::vector<PoseTarget>> ResolvePoseTargets(const MotionGraph& graph, const std::vector<PoseConstraint>& poses);

class PoseSchedule final : public StageOracle {
 public:
  // Tabulates feasibility for targets in time order. Memory: one bit per
  // (stage, frame up to that stage's latest start, node); fails with
  // kInvalidArgument when that exceeds max_bytes.
  // kCancelled when *cancel becomes true (polled per frame row; may be null).
  static Result<std::unique_ptr<PoseSchedule>> Build(const MotionGraph& graph, std::vector<PoseTarget> targets,
                                                     size_t max_bytes = size_t(512) << 20,
                                                     const std::atomic<bool>* cancel = nullptr);

  int num_stages() const override { return static_cast<int>(targets_.size()); }
  bool Feasible(int stage, int frame, int node) const override;
  Advance Play(int stage, int edge, int frame) const override;
  const std::vector<PoseTarget>& targets() const { return targets_; }

  // When Feasible(0, 0, start_node) is false: the first target (position in
  // targets()) that cannot be met once the earlier ones are, and the output frame
  // nearest its window at which its frame can be played (-1 when never within
  // `scan_frames` frames after the window).
  struct Failure {
    int target = -1;
    int nearest_frame = -1;
  };
  Failure Diagnose(int start_node, int scan_frames) const;

 private:
  explicit PoseSchedule(const MotionGraph& graph) : graph_(graph) {}
  bool Bit(int stage, int frame, int node) const {
    return (bits_[stage][static_cast<size_t>(frame) * words_ + (node >> 6)] >> (node & 63)) & 1;
  }
  const MotionGraph& graph_;
  std::vector<PoseTarget> targets_;
  std::vector<int> last_start_;                  // per stage: latest frame its edge may start
  size_t words_ = 0;                             // 64-bit words per (stage, frame) row
  std::vector<std::vector<uint64_t>> bits_;      // per stage: rows for frames 0..last_start_
};

// How a finished walk (its first `frames` output frames) meets each constraint:
// pose (seconds from its window; every occurrence of the target after the
// previous pose's counts), location (file units, at the frame nearest time_s),
// facing (radians), duration (seconds). `location_tolerance` is the resolved
// tolerance per location (file units).
std::vector<ConstraintError> CheckConstraints(const MotionGraph& graph, const Walk& walk, int frames,
                                              const std::vector<PoseTarget>& poses,
                                              const std::vector<PoseConstraint>& pose_requests,
                                              const std::vector<LocationConstraint>& locations,
                                              const std::vector<double>& location_tolerance,
                                              std::optional<double> duration_s);

}  // namespace mg::graph
