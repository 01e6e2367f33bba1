#include "graph/constraint_search.h"

#include <algorithm>
#include <climits>
#include <cmath>

#include "core/format.h"
#include "core/rotation.h"

namespace mg::graph {
Result<std::vector<PoseTarget>> ResolvePoseTargets(const MotionGraph& graph, const std::vector<PoseConstraint>& poses) {
  const MotionDatabase& db = graph.database();
  const double dt = db.frame_time;
  std::vector<PoseTarget> out;
  for (size_t i = 0; i < poses.size(); ++i) {
    const PoseConstraint& pc = poses[i];
    const std::string at = "constraints.poses[" + std::to_string(i) + "]";
    const int clip = db.FindClip(pc.clip);
    if (clip < 0) return MakeFieldError(ErrorCode::kNotFound, at + ".clip", "unknown clip '" + pc.clip + "'");
    const int n = db.clips[clip].num_frames();
    if (pc.frame < 0 || pc.frame >= n)
      return MakeFieldError(ErrorCode::kInvalidArgument, at + ".frame", std::to_string(pc.frame) + " outside clip '" +
                                                        pc.clip + "' (0.." + std::to_string(n - 1) + ")");
    // The nearest frame of the clip that a clip edge plays.
    PoseTarget t;
    t.index = static_cast<int>(i);
    t.clip = clip;
    int best_dist = INT_MAX;
    for (int e = 0; e < graph.num_edges(); ++e) {
      const Edge& ed = graph.edge(e);
      if (ed.kind != EdgeKind::kClip || ed.clip != clip) continue;
      const int f = std::clamp(pc.frame, ed.begin, ed.end - 1);
      const int d = std::abs(f - pc.frame);
      if (d < best_dist) {
        best_dist = d;
        t.edge = e;
        t.frame = f;
        t.offset = f - ed.begin;
      }
    }
    if (t.edge < 0)
      return MakeFieldError(ErrorCode::kUnsatisfiable, at, "clip '" + pc.clip + "' has no frame kept in the graph");
    const double lo = (pc.time_s - pc.tolerance_s) / dt, hi = (pc.time_s + pc.tolerance_s) / dt;
    t.earliest = static_cast<int>(std::ceil(lo - 1e-9));
    t.latest = static_cast<int>(std::floor(hi + 1e-9));
    if (t.earliest > t.latest) t.earliest = t.latest = static_cast<int>(std::lround(pc.time_s / dt));
    t.earliest = std::max(t.earliest, 0);
    if (t.latest < t.offset)
      return MakeFieldError(ErrorCode::kUnsatisfiable,
                       at, "clip '" + pc.clip + "' frame " + std::to_string(t.frame) + " cannot play by " +
                           core::Fixed(pc.time_s + pc.tolerance_s, 3) + " s: the walk starts at a node and the frame is " +
                           std::to_string(t.offset) + " frames into its edge");
    out.push_back(t);
  }
  std::stable_sort(out.begin(), out.end(), [&](const PoseTarget& a, const PoseTarget& b) {
    return poses[a.index].time_s < poses[b.index].time_s;
  });
  return out;
}

Result<std::unique_ptr<PoseSchedule>> PoseSchedule::Build(const MotionGraph& graph, std::vector<PoseTarget> targets,
                                                          size_t max_bytes, const std::atomic<bool>* cancel) {
  std::unique_ptr<PoseSchedule> ps(new PoseSchedule(graph));
  const int K = static_cast<int>(targets.size());
  const int N = graph.num_nodes();
  ps->targets_ = std::move(targets);
  ps->words_ = static_cast<size_t>((N + 63) / 64);
  ps->last_start_.resize(K);
  size_t bytes = 0;
  for (int k = 0; k < K; ++k) {
    const PoseTarget& t = ps->targets_[k];
    if (t.edge < 0 || t.edge >= graph.num_edges())
      return MakeError(ErrorCode::kInvalidArgument, "poses: target edge out of range");
    ps->last_start_[k] = t.latest - t.offset;
    if (ps->last_start_[k] >= 0) bytes += (static_cast<size_t>(ps->last_start_[k]) + 1) * ps->words_ * 8;
  }
  if (bytes > max_bytes)
    return MakeFieldError(ErrorCode::kInvalidArgument,
                     "constraints.poses", "the time-expanded search needs " + std::to_string(bytes >> 20) + " MB (" +
                         std::to_string(K) + " poses, " + std::to_string(N) + " nodes), more than the limit of " +
                         std::to_string(max_bytes >> 20) + " MB; use earlier times or fewer poses");
  ps->bits_.resize(K);
  // Backwards: stage K-1 first (it needs only "done"), frames from the latest down.
  for (int k = K - 1; k >= 0; --k) {
    const int last = ps->last_start_[k];
    if (last < 0) continue;
    auto& rows = ps->bits_[k];
    rows.assign((static_cast<size_t>(last) + 1) * ps->words_, 0);
    for (int f = last; f >= 0; --f) {
      if (cancel && cancel->load(std::memory_order_relaxed))
        return MakeError(ErrorCode::kCancelled, "poses: cancelled");
      uint64_t* row = rows.data() + static_cast<size_t>(f) * ps->words_;
      for (int n = 0; n < N; ++n) {
        bool ok = false;
        for (int e : graph.out_edges(n)) {
          const Advance adv = ps->Play(k, e, f);
          const int f2 = f + graph.edge(e).num_frames;
          ok = adv.stage >= K || ps->Feasible(adv.stage, f2, graph.edge(e).target);
          if (ok) break;
        }
        if (ok) row[n >> 6] |= uint64_t(1) << (n & 63);
      }
    }
  }
  return ps;
}

bool PoseSchedule::Feasible(int stage, int frame, int node) const {
  if (stage >= num_stages()) return true;
  if (frame < 0 || frame > last_start_[stage]) return false;
  return Bit(stage, frame, node);
}

StageOracle::Advance PoseSchedule::Play(int stage, int edge, int frame) const {
  Advance a{stage, -1};
  const int K = num_stages();
  while (a.stage < K) {
    const PoseTarget& t = targets_[a.stage];
    const int play = frame + t.offset;
    if (t.edge != edge || play < t.earliest || play > t.latest || play < a.last_event) break;
    a.last_event = play;
    ++a.stage;
  }
  return a;
}

PoseSchedule::Failure PoseSchedule::Diagnose(int start_node, int scan_frames) const {
  const int K = num_stages();
  const int N = graph_.num_nodes();
  Failure fail;
  // Forward reachability, one stage at a time: `starts` are the (frame, node)
  // at which stage k begins.
  std::vector<std::pair<int, int>> starts = {{0, start_node}};
  for (int k = 0; k < K; ++k) {
    const PoseTarget& t = targets_[k];
    const int horizon = std::max(t.latest, 0) + std::max(scan_frames, 0);
    int f0 = INT_MAX;
    for (auto& s : starts) f0 = std::min(f0, s.first);
    if (f0 > horizon) return {k, -1};
    const int span = horizon - f0 + 1;
    std::vector<char> reach(static_cast<size_t>(span) * N, 0);
    for (auto& s : starts)
      if (s.first <= horizon) reach[static_cast<size_t>(s.first - f0) * N + s.second] = 1;
    std::vector<std::pair<int, int>> next;
    int nearest = -1, nearest_d = INT_MAX;
    for (int f = f0; f <= horizon; ++f)
      for (int n = 0; n < N; ++n) {
        if (!reach[static_cast<size_t>(f - f0) * N + n]) continue;
        for (int e : graph_.out_edges(n)) {
          const Edge& ed = graph_.edge(e);
          const int f2 = f + ed.num_frames;
          if (e == t.edge) {
            const int play = f + t.offset;
            if (play >= t.earliest && play <= t.latest) {
              next.push_back({f2, ed.target});
            } else {
              const int d = play < t.earliest ? t.earliest - play : play - t.latest;
              if (d < nearest_d) {
                nearest_d = d;
                nearest = play;
              }
            }
          }
          if (f2 <= horizon) reach[static_cast<size_t>(f2 - f0) * N + ed.target] = 1;
        }
      }
    if (next.empty()) {
      fail.target = k;
      fail.nearest_frame = nearest;
      return fail;
    }
    std::sort(next.begin(), next.end());
    next.erase(std::unique(next.begin(), next.end()), next.end());
    starts = std::move(next);
  }
  return fail;
}

std::vector<ConstraintError> CheckConstraints(const MotionGraph& graph, const Walk& walk, int frames,
                                              const std::vector<PoseTarget>& poses,
                                              const std::vector<PoseConstraint>& pose_requests,
                                              const std::vector<LocationConstraint>& locations,
                                              const std::vector<double>& location_tolerance,
                                              std::optional<double> duration_s) {
  std::vector<ConstraintError> out;
  const double dt = graph.database().frame_time;
  // Output frame at which each edge starts.
  std::vector<int> starts;
  int f = 0;
  for (int e : walk.edges) {
    starts.push_back(f);
    f += graph.edge(e).num_frames;
  }
  // Poses, in time order; each must come after the previous one's occurrence.
  int after = -1;
  for (const PoseTarget& t : poses) {
    const PoseConstraint& pc = pose_requests[t.index];
    ConstraintError ce;
    ce.kind = ConstraintKind::kPose;
    ce.index = t.index;
    double best = INFINITY;
    int best_frame = -1;
    for (size_t i = 0; i < walk.edges.size(); ++i) {
      if (walk.edges[i] != t.edge) continue;
      const int play = starts[i] + t.offset;
      if (play >= frames || play < after) continue;
      const double err = play < t.earliest ? (t.earliest - play) * dt : play > t.latest ? (play - t.latest) * dt : 0.0;
      const double tie = std::abs(play * dt - pc.time_s);
      if (err < best || (err == best && best_frame >= 0 && tie < std::abs(best_frame * dt - pc.time_s))) {
        best = err;
        best_frame = play;
      }
    }
    ce.satisfied = best_frame >= 0 && best == 0;
    ce.error = best_frame >= 0 ? std::abs(best_frame * dt - pc.time_s) : INFINITY;
    const std::string name = "clip '" + pc.clip + "' frame " + std::to_string(t.frame);
    ce.detail = best_frame >= 0 ? name + " plays at " + core::Fixed(best_frame * dt, 3) + " s (wanted " +
                                      core::Fixed(pc.time_s, 3) + " +- " + core::Fixed(pc.tolerance_s, 3) + " s)"
                                : name + " is never played";
    if (ce.satisfied) after = best_frame;
    if (!std::isfinite(ce.error)) ce.error = -1;
    out.push_back(ce);
  }
  // Locations.
  if (!locations.empty()) {
    Walk w = walk;
    const std::vector<FloorSample> s = WalkFloorSamples(graph, w);
    for (size_t i = 0; i < locations.size(); ++i) {
      const LocationConstraint& lc = locations[i];
      const int fr = static_cast<int>(std::lround(lc.time_s / dt));
      ConstraintError ce;
      ce.kind = ConstraintKind::kLocation;
      ce.index = static_cast<int>(i);
      if (fr < 0 || fr >= frames || fr >= static_cast<int>(s.size())) {
        ce.error = -1;
        ce.detail = "time " + core::Fixed(lc.time_s, 3) + " s is outside the output";
        out.push_back(ce);
        continue;
      }
      ce.error = (s[fr].position - lc.position).norm();
      ce.satisfied = ce.error <= location_tolerance[i];
      ce.detail = "at " + core::Fixed(fr * dt, 3) + " s the character is at (" + core::Fixed(s[fr].position.x(), 2) + ", " +
                  core::Fixed(s[fr].position.y(), 2) + "), " + core::Fixed(ce.error, 2) + " units from the target (tolerance " +
                  core::Fixed(location_tolerance[i], 2) + ")";
      out.push_back(ce);
      if (lc.facing_rad) {
        ConstraintError fe;
        fe.kind = ConstraintKind::kFacing;
        fe.index = static_cast<int>(i);
        fe.error = std::abs(core::WrapAngle(s[fr].heading - *lc.facing_rad));
        fe.satisfied = fe.error <= lc.facing_tolerance_rad;
        fe.detail = "heading " + core::Fixed(core::WrapAngle(s[fr].heading), 3) + " rad, wanted " +
                    core::Fixed(*lc.facing_rad, 3) + " +- " + core::Fixed(lc.facing_tolerance_rad, 3) + " rad";
        out.push_back(fe);
      }
    }
  }
  if (duration_s) {
    ConstraintError ce;
    ce.kind = ConstraintKind::kDuration;
    const double d = (frames - 1) * dt;
    ce.error = std::abs(d - *duration_s);
    ce.satisfied = ce.error <= dt * (1 + 1e-6);
    ce.detail = "duration " + core::Fixed(d, 4) + " s, wanted " + core::Fixed(*duration_s, 4) + " s";
    out.push_back(ce);
  }
  return out;
}

}  // namespace mg::graph
