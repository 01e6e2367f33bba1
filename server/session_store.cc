#include "server/session_store.h"

#include <cmath>

#include "core/rotation.h"
#include "server/id_generator.h"

namespace mg::server {

SessionStore::SessionStore(SessionLimits limits, std::function<Clock::time_point()> now)
    : limits_(limits), now_(std::move(now)) {}

int SessionStore::ExpireLocked(Clock::time_point now) {
  int removed = 0;
  const auto idle = std::chrono::duration<double>(limits_.idle_timeout_s);
  for (auto it = sessions_.begin(); it != sessions_.end();) {
    // A session being stepped holds its own mutex; its last_used is read under it.
    std::unique_lock<std::mutex> lock(it->second->mu, std::try_to_lock);
    if (lock.owns_lock() && now - it->second->last_used > idle) {
      lock.unlock();
      it = sessions_.erase(it);
      ++removed;
    } else {
      ++it;
    }
  }
  return removed;
}

int SessionStore::Expire() {
  std::lock_guard<std::mutex> lock(mu_);
  return ExpireLocked(now_());
}

int SessionStore::size() const {
  std::lock_guard<std::mutex> lock(mu_);
  return static_cast<int>(sessions_.size());
}

Result<std::string> SessionStore::Create(const std::string& graph_id, graph::ServingGraphPtr serving, int clip, int frame,
                                         const core::FloorTransform& placement,
                                         const graph::MotionMatchingOptions& options, bool* at_limit) {
  if (at_limit) *at_limit = false;
  if (!serving) return MakeError(ErrorCode::kNotFound, "graph '" + graph_id + "' not found");
  auto matcher = graph::MotionMatcher::Create(*serving, clip, frame, placement, options);
  if (!matcher.ok()) return matcher.error();
  auto s = std::make_shared<Session>();
  s->graph_id = graph_id;
  s->serving = std::move(serving);
  s->matcher.emplace(std::move(matcher).value());
  std::lock_guard<std::mutex> lock(mu_);
  const auto now = now_();
  s->last_used = now;
  ExpireLocked(now);
  if (static_cast<int>(sessions_.size()) >= limits_.max_sessions) {
    if (at_limit) *at_limit = true;
    return MakeError(ErrorCode::kFailedPrecondition,
                     "sessions: " + std::to_string(sessions_.size()) + " live sessions, the limit is " +
                         std::to_string(limits_.max_sessions) + "; DELETE one or wait for idle ones to expire (" +
                         std::to_string(static_cast<int>(limits_.idle_timeout_s)) + " s)");
  }
  std::string id;
  do id = NewId();
  while (sessions_.count(id));
  sessions_.emplace(id, std::move(s));
  return id;
}

std::shared_ptr<SessionStore::Session> SessionStore::Find(const std::string& graph_id, const std::string& session_id) {
  std::lock_guard<std::mutex> lock(mu_);
  ExpireLocked(now_());
  auto it = sessions_.find(session_id);
  if (it == sessions_.end() || it->second->graph_id != graph_id) return nullptr;
  return it->second;
}

namespace {

StepFrame Frame(const graph::MotionMatcher& m, core::Pose pose) {
  StepFrame f;
  f.pose = std::move(pose);
  f.position = m.position();
  f.heading = m.heading();
  f.clip = m.clip();
  f.frame = m.frame();
  return f;
}

}  // namespace

Result<StepResult> SessionStore::Step(const std::string& graph_id, const std::string& session_id, const StepInput& in) {
  if (in.frames < 1 || in.frames > limits_.max_frames_per_step)
    return MakeError(ErrorCode::kInvalidArgument, "frames: expected 1.." + std::to_string(limits_.max_frames_per_step) +
                                                      ", got " + std::to_string(in.frames));
  std::shared_ptr<Session> s = Find(graph_id, session_id);
  if (!s) return MakeError(ErrorCode::kNotFound, "session '" + session_id + "' not found (ended, expired or never created)");
  std::lock_guard<std::mutex> lock(s->mu);
  graph::MotionMatcher& m = *s->matcher;
  StepResult out;
  out.frame_time = m.frame_time();
  const int before = m.switches();
  const auto& ff = m.tables().features.future_frames;
  out.frames.reserve(in.frames);
  for (int f = 0; f < in.frames; ++f) {
    graph::DesiredTrajectory want;
    if (in.trajectory) {
      want = *in.trajectory;
    } else {
      const Eigen::Vector2d v = in.velocity.value_or(Eigen::Vector2d::Zero());
      double facing = m.heading();
      if (in.facing_rad) facing = *in.facing_rad;
      else if (v.norm() > 1e-9) facing = std::atan2(v.x(), v.y());
      facing = m.heading() + core::WrapAngle(facing - m.heading());
      for (int k = 0; k < graph::kTrajectorySamples; ++k) {
        want.position[k] = m.position() + v * (ff[k] * m.frame_time());
        want.heading[k] = facing;
      }
    }
    core::Pose p = m.Step(want);
    out.frames.push_back(Frame(m, std::move(p)));
  }
  out.switches = m.switches() - before;
  s->last_used = now_();
  return out;
}

Result<StepResult> SessionStore::Peek(const std::string& graph_id, const std::string& session_id) {
  std::shared_ptr<Session> s = Find(graph_id, session_id);
  if (!s) return MakeError(ErrorCode::kNotFound, "session '" + session_id + "' not found (ended, expired or never created)");
  std::lock_guard<std::mutex> lock(s->mu);
  StepResult out;
  out.frame_time = s->matcher->frame_time();
  out.frames.push_back(Frame(*s->matcher, s->matcher->Current()));
  s->last_used = now_();
  return out;
}

bool SessionStore::Remove(const std::string& graph_id, const std::string& session_id) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = sessions_.find(session_id);
  if (it == sessions_.end() || it->second->graph_id != graph_id) return false;
  sessions_.erase(it);
  return true;
}

int SessionStore::RemoveGraph(const std::string& graph_id) {
  std::lock_guard<std::mutex> lock(mu_);
  return static_cast<int>(
      std::erase_if(sessions_, [&graph_id](const auto& kv) { return kv.second->graph_id == graph_id; }));
}

}  // namespace mg::server
