// Interactive motion-matching sessions (POST /v1/graphs/{id}/sessions, docs/api.md):
// each session is one character (graph::MotionMatcher) on a shared, immutable
// graph, stepped by a controller input. Sessions expire after idle_timeout_s
// without a request and are bounded in number; a step runs at most
// max_frames_per_step frames. Thread-safe: the store's map is guarded by one
// mutex, each session by its own (two steps of one session run one after the
// other; steps of different sessions run in parallel).
//
// Controller input (world floor frame, file units, radians):
//  - velocity (x, z) in units/s and facing (heading, atan2(fx, fz)): the desired
//    trajectory is position + velocity t_k, facing at every t_k;
//  - or a short trajectory: positions and headings at +F_1, +F_2, +F_3 frames
//    (+1/3, +2/3, +1 s), as graph::DesiredTrajectory, kept for the whole step.
#pragma once

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/motion.h"
#include "core/result.h"
#include "graph/motion_matching.h"

namespace mg::server {

struct SessionLimits {
  int max_sessions = 64;            // live sessions, all graphs
  double idle_timeout_s = 120;      // a session untouched this long is removed
  int max_frames_per_step = 600;    // frames one step may ask for
};

struct StepInput {
  std::optional<Eigen::Vector2d> velocity;            // units/s, world floor
  std::optional<double> facing_rad;                   // world heading; default: along the velocity (or unchanged)
  std::optional<graph::DesiredTrajectory> trajectory; // instead of velocity / facing
  int frames = 1;
};

struct StepFrame {
  core::Pose pose;                  // world, the graph skeleton's layout (local rotations, slot translations)
  Eigen::Vector2d position{0, 0};   // travel joint on the floor, world
  double heading = 0;               // travel heading, radians
  int clip = 0, frame = 0;          // the database frame played
};

struct StepResult {
  std::vector<StepFrame> frames;
  int switches = 0;                 // switches in this step
  double frame_time = 1.0 / 30;     // seconds
};

class SessionStore {
 public:
  using Clock = std::chrono::steady_clock;
  explicit SessionStore(SessionLimits limits = {}, std::function<Clock::time_point()> now = Clock::now);

  // A new session on `serving` (kept alive by the session) at clip/frame placed by
  // `placement`. kFailedPrecondition when the limit is reached (after removing expired
  // sessions), and then *at_limit (when given) is set true; the matcher's errors otherwise.
  Result<std::string> Create(const std::string& graph_id, graph::ServingGraphPtr serving, int clip, int frame,
                             const core::FloorTransform& placement, const graph::MotionMatchingOptions& options,
                             bool* at_limit = nullptr);
  // kNotFound for an unknown (or expired) session or one of another graph.
  Result<StepResult> Step(const std::string& graph_id, const std::string& session_id, const StepInput& input);
  // The session's current state without stepping (frames = the current frame).
  Result<StepResult> Peek(const std::string& graph_id, const std::string& session_id);
  bool Remove(const std::string& graph_id, const std::string& session_id);
  // Ends every session of a graph (the graph was deleted); returns how many.
  int RemoveGraph(const std::string& graph_id);
  // Removes sessions idle for longer than the timeout; returns how many.
  int Expire();
  int size() const;
  const SessionLimits& limits() const { return limits_; }

 private:
  struct Session {
    std::mutex mu;
    std::string graph_id;
    graph::ServingGraphPtr serving;  // what matcher reads: kept alive with it
    std::optional<graph::MotionMatcher> matcher;
    Clock::time_point last_used;
  };
  std::shared_ptr<Session> Find(const std::string& graph_id, const std::string& session_id);
  int ExpireLocked(Clock::time_point now);

  SessionLimits limits_;
  std::function<Clock::time_point()> now_;
  mutable std::mutex mu_;
  std::map<std::string, std::shared_ptr<Session>> sessions_;
};

}  // namespace mg::server
