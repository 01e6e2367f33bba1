#include "graph/synthesis.h"

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <limits>
#include <optional>
#include <string>

#include "core/format.h"
#include "core/kinematics.h"
#include "graph/constraint_search.h"
#include "graph/motion_quality.h"
#include "graph/path_constraint.h"
#include "graph/pose_match.h"
#include "graph/source_frames.h"
#include "graph/synthesis_stages.h"
#include "graph/walk_renderer.h"

namespace mg::graph {
namespace {

// An invalid request field: "<field>: <detail>".
Error Invalid(const std::string& field, const std::string& detail) {
  return MakeFieldError(ErrorCode::kInvalidArgument, field, detail);
}

bool Finite(double v) { return std::isfinite(v); }
bool Finite(const Eigen::Vector2d& v) { return std::isfinite(v.x()) && std::isfinite(v.y()); }
// Positions, lengths and angles far beyond any motion (1e200) are finite but
// overflow the search's squared distances: refused like non-finite ones.
constexpr double kMaxCoordinate = 1e12;  // file units
constexpr double kMaxAngle = 1e6;        // radians
bool InRange(const Eigen::Vector2d& v) { return std::abs(v.x()) <= kMaxCoordinate && std::abs(v.y()) <= kMaxCoordinate; }
std::string RangeText() { return "beyond +-1e12 file units"; }

// A pose_match.h error as the request field's: "constraints.poses[i].bvh: ...".
Error PoseError(size_t i, const Error& e) {
  return MakeFieldError(e.code, "constraints.poses[" + std::to_string(i) + "].bvh", e.message);
}

// "07_01 (0..95)" check of a clip frame.
Status CheckClipFrame(const MotionDatabase& db, const std::string& field, const std::string& clip, int frame,
                      bool allow_minus_one, int* clip_index) {
  const int c = db.FindClip(clip);
  if (c < 0) return MakeFieldError(ErrorCode::kNotFound, field + ".clip", "unknown clip '" + clip + "'");
  const int n = db.clips[c].num_frames();
  if (!(allow_minus_one && frame == -1) && (frame < 0 || frame >= n))
    return Invalid(field + ".frame", std::to_string(frame) + " outside clip '" + clip + "' (" + DescribeFrames(db, c) +
                   "; give source_frame or source_time_s for a position in the source file)");
  if (clip_index) *clip_index = c;
  return Status::Ok();
}

Status CheckTime(const std::string& field, double t) {
  if (!Finite(t)) return Invalid(field, "not finite");
  if (t < 0) return Invalid(field, "expected >= 0 s, got " + core::General(t));
  if (t > kMaxSynthesisSeconds)
    return Invalid(field, "expected at most " + core::General(kMaxSynthesisSeconds) + " s, got " + core::General(t));
  return Status::Ok();
}

// Mean floor speed of the graph's clip edges, file units per graph frame.
double MeanClipStep(const MotionGraph& g) {
  double len = 0, frames = 0;
  for (int e = 0; e < g.num_edges(); ++e)
    if (g.edge(e).kind == EdgeKind::kClip) {
      len += g.edge(e).length;
      frames += g.edge(e).num_frames;
    }
  return frames > 0 ? len / frames : 0;
}

// The largest frame-to-frame floor step inside the graph's clip edges, file units.
double LargestClipStep(const MotionGraph& g) {
  double m = 0;
  for (int e = 0; e < g.num_edges(); ++e) {
    const Edge& ed = g.edge(e);
    if (ed.kind != EdgeKind::kClip) continue;
    const auto s = g.samples(ed);
    for (size_t i = 1; i < s.size(); ++i) m = std::max(m, (s[i].position - s[i - 1].position).norm());
  }
  return m;
}

// Start and pose positions given as source frames or seconds (source_frames.h),
// mapped to graph frames: a copy with clip / frame set and the source fields
// cleared; nullopt when the request names none.
Result<std::optional<SynthesisRequest>> ResolveSourcePositions(const MotionGraph& graph, const SynthesisRequest& r) {
  const MotionDatabase& db = graph.database();
  std::optional<SynthesisRequest> out;
  auto resolve = [&](const std::string& field, std::string* clip, int* frame, std::optional<int>* source_frame,
                     std::optional<double>* source_time_s) -> Status {
    if (!*source_frame && !*source_time_s) return Status::Ok();
    auto f = GraphFrameOfSource(db, field, *clip, ClipPosition{std::nullopt, *source_frame, *source_time_s});
    if (!f.ok()) return f.error();
    *clip = db.sources[f->clip].name;
    *frame = f->frame;
    source_frame->reset();
    source_time_s->reset();
    return Status::Ok();
  };
  if (r.start && (r.start->source_frame || r.start->source_time_s)) {
    if (!out) out = r;
    MG_RETURN_IF_ERROR(resolve("start", &out->start->clip, &out->start->frame, &out->start->source_frame,
                               &out->start->source_time_s));
  }
  for (size_t i = 0; i < r.poses.size(); ++i) {
    const PoseConstraint& p = r.poses[i];
    if (p.pose || (!p.source_frame && !p.source_time_s)) continue;
    if (!out) out = r;
    PoseConstraint& q = out->poses[i];
    MG_RETURN_IF_ERROR(resolve("constraints.poses[" + std::to_string(i) + "]", &q.clip, &q.frame, &q.source_frame,
                               &q.source_time_s));
  }
  return out;
}

}  // namespace

Status ValidateRequest(const MotionGraph& graph, const SynthesisRequest& request) {
  auto resolved = ResolveSourcePositions(graph, request);
  if (!resolved.ok()) return resolved.error();
  const SynthesisRequest& r = *resolved ? **resolved : request;
  const MotionDatabase& db = graph.database();
  const bool other = !r.poses.empty() || !r.locations.empty() || r.duration_s.has_value();
  if (r.path.size() == 1 || (r.path.empty() && !other))
    return Invalid("path", "expected at least 2 points, got " + std::to_string(r.path.size()));
  for (size_t i = 0; i < r.path.size(); ++i) {
    if (!Finite(r.path[i])) return Invalid("path[" + std::to_string(i) + "]", "not finite");
    if (!InRange(r.path[i])) return Invalid("path[" + std::to_string(i) + "]", RangeText());
  }
  if (!r.path.empty() && !Polyline(r.path).valid())
    return Invalid("path", "all " + std::to_string(r.path.size()) + " points coincide (length 0)");
  if (r.start) {
    int c = -1;
    MG_RETURN_IF_ERROR(CheckClipFrame(db, "start", r.start->clip, r.start->frame, true, &c));
    if (graph.NodeAtOrBefore(c, INT_MAX) < 0)
      return MakeFieldError(ErrorCode::kUnsatisfiable, "start.clip", "clip '" + r.start->clip + "' has no frame kept in the graph");
  }
  if (r.start_position && !Finite(*r.start_position)) return Invalid("start_position", "not finite");
  if (r.start_position && !InRange(*r.start_position)) return Invalid("start_position", RangeText());
  if (r.start_heading_rad && !Finite(*r.start_heading_rad)) return Invalid("start_heading_rad", "not finite");
  if (r.start_heading_rad && std::abs(*r.start_heading_rad) > kMaxAngle)
    return Invalid("start_heading_rad", "beyond +-1e6 radians");
  if (r.duration_s) {
    if (!Finite(*r.duration_s)) return Invalid("constraints.duration_s", "not finite");
    if (*r.duration_s <= 0) return Invalid("constraints.duration_s", "expected > 0 s, got " + core::General(*r.duration_s));
    if (*r.duration_s > kMaxSynthesisSeconds)
      return Invalid("constraints.duration_s", "expected at most " + core::General(kMaxSynthesisSeconds) + " s, got " + core::General(*r.duration_s));
  }
  for (size_t i = 0; i < r.poses.size(); ++i) {
    const PoseConstraint& p = r.poses[i];
    const std::string at = "constraints.poses[" + std::to_string(i) + "]";
    if (p.pose) {
      if (Status st = CheckPose(graph, *p.pose, p.pose_frame); !st.ok()) return PoseError(i, st.error());
    } else {
      MG_RETURN_IF_ERROR(CheckClipFrame(db, at, p.clip, p.frame, false, nullptr));
    }
    MG_RETURN_IF_ERROR(CheckTime(at + ".time_s", p.time_s));
    if (!Finite(p.tolerance_s) || p.tolerance_s < 0)
      return Invalid(at + ".tolerance_s", "expected a finite value >= 0, got " + core::General(p.tolerance_s));
    if (r.duration_s && p.time_s - p.tolerance_s > *r.duration_s)
      return Invalid(at + ".time_s", core::General(p.time_s) + " s is after the end of the walk (duration_s " +
                     core::General(*r.duration_s) + " s)");
  }
  for (size_t i = 0; i < r.locations.size(); ++i) {
    const LocationConstraint& l = r.locations[i];
    const std::string at = "constraints.locations[" + std::to_string(i) + "]";
    if (!Finite(l.position)) return Invalid(at + ".position", "not finite");
    if (!InRange(l.position)) return Invalid(at + ".position", RangeText());
    MG_RETURN_IF_ERROR(CheckTime(at + ".time_s", l.time_s));
    if (!Finite(l.tolerance)) return Invalid(at + ".tolerance", "not finite");
    if (std::abs(l.tolerance) > kMaxCoordinate) return Invalid(at + ".tolerance", RangeText());
    if (l.facing_rad && !Finite(*l.facing_rad)) return Invalid(at + ".facing_rad", "not finite");
    if (l.facing_rad && std::abs(*l.facing_rad) > kMaxAngle) return Invalid(at + ".facing_rad", "beyond +-1e6 radians");
    if (!Finite(l.facing_tolerance_rad) || l.facing_tolerance_rad < 0 || l.facing_tolerance_rad > kMaxAngle)
      return Invalid(at + ".facing_tolerance_rad", "expected a finite value >= 0, got " + core::General(l.facing_tolerance_rad));
    if (r.duration_s && l.time_s > *r.duration_s + 1e-9)
      return Invalid(at + ".time_s", core::General(l.time_s) + " s is after the end of the walk (duration_s " +
                     core::General(*r.duration_s) + " s)");
  }
  if (!Finite(r.fps) || (r.fps != 0 && !(r.fps >= 1 && r.fps <= kMaxOutputFps)))
    return Invalid("fps", "expected 0 (the graph's) or 1.." + core::General(kMaxOutputFps) + ", got " + core::General(r.fps));
  if (r.deadline_ms <= 0) return Invalid("deadline_ms", "expected > 0, got " + std::to_string(r.deadline_ms));
  if (r.max_expansions <= 0) return Invalid("max_expansions", "expected > 0, got " + std::to_string(r.max_expansions));
  if (!Finite(r.horizon_s) || r.horizon_s <= 0 || r.horizon_s > kMaxHorizonS)
    return Invalid("horizon_s", "expected a duration in (0, " + core::General(kMaxHorizonS) + "] seconds, got " + core::General(r.horizon_s));
  if (!Finite(r.commit_s) || r.commit_s <= 0 || r.commit_s > r.horizon_s)
    return Invalid("commit_s", "expected 0..horizon_s (" + core::General(r.horizon_s) + ") s, got " + core::General(r.commit_s));
  if (graph.num_nodes() == 0) return MakeError(ErrorCode::kFailedPrecondition, "graph: no nodes");
  (void)db;
  return Status::Ok();
}

// Standard deviation of SmoothDenseVertices on the request's path, body lengths
// (7 cm on a 1.42 m body). Hand strokes and recorded roots come with jitter at
// vertex spacings of a few cm; its extra arc length made the walks slow down
// (a 24 m loop drawn with 2 cm of jitter: 30.9 m of arc, walked 2.4x as long).
// At 0.05 bl that loop's length is back within 0.7 % of the clean one's, a
// clean densely sampled curve moves by at most 0.02 bl (r 0.6 m), and the
// suite's polylines (10 cm arc samples, corners metres apart) by less than
// 0.002 bl. docs/quality.md, "Jittery paths".
constexpr double kPathSmoothingBl = 0.05;

// Tolerance of RoundDenseCorners on the smoothed path, body lengths (7 cm on a
// 1.42 m body): the simplification that finds a dense stroke's corners drops
// vertices within this of its segments, and a corner is rounded to the turning
// radius only where that moves it by more than this. At least the smoothing's
// own rounding of a corner (a Gaussian of sigma kPathSmoothingBl pulls a corner
// in by 0.4 sigma |u2 - u1| <= 0.8 sigma, so a smoothed corner stays one vertex
// of the simplification) and well above the jitter the smoothing leaves.
constexpr double kCornerToleranceBl = 0.05;

namespace {

// The polyline the search follows for the request's path (>= 2 points): its dense
// vertices' jitter low-passed (kPathSmoothingBl) and its corners rounded to the
// graph's turning radius (the bundle's), those drawn densely (kCornerToleranceBl),
// then every vertex.
Polyline SearchPath(const ServingGraph& serving, const std::vector<Eigen::Vector2d>& path) {
  const MotionDatabase& db = serving.graph().database();
  const double bl = db.skeleton ? db.skeleton->CharacteristicLength() : 1.0;
  const double turn = serving.turn_radius();
  const auto smooth = SmoothDenseVertices(path, kPathSmoothingBl * bl);
  return Polyline(RoundCorners(RoundDenseCorners(smooth, turn, kCornerToleranceBl * bl), turn));
}

// ResolveStart with the search's path (SearchPath; invalid without a path): the
// walk starts at its first point, heading along its first segment. The request's
// own first segment would not do on a hand stroke: a few cm long, its direction
// is the pen's jitter (a 4 cm stroke with 2 cm of jitter started the walk facing
// back: suite path 11 #6, 0.233 bl).
Result<StartPlacement> ResolveStartOn(const MotionGraph& g, const SynthesisRequest& r, const Polyline& path) {
  const MotionDatabase& db = g.database();
  StartPlacement sp;
  sp.node = g.default_start_node();
  if (r.start) {
    const int c = db.FindClip(r.start->clip);
    if (c < 0) return MakeFieldError(ErrorCode::kNotFound, "start.clip", "unknown clip '" + r.start->clip + "'");
    // Nodes are sorted by (clip, frame): the clip's nodes are a contiguous run.
    const int last = g.NodeAtOrBefore(c, INT_MAX);
    if (last < 0) return MakeFieldError(ErrorCode::kUnsatisfiable, "start.clip", "clip '" + r.start->clip + "' has no frame kept in the graph");
    int first = last;
    while (first > 0 && g.node(first - 1).clip == c) --first;
    sp.node = first;
    if (r.start->frame >= 0) {
      int best = INT_MAX;
      for (int n = first; n <= last; ++n) {
        const int d = std::abs(g.node(n).frame - r.start->frame);
        if (d < best) {
          best = d;
          sp.node = n;
        }
      }
    }
  }
  const bool has_path = r.path.size() >= 2;
  if (!has_path && !r.start_position && !r.start_heading_rad) return sp;  // the clip's own coordinates

  const Node nd = g.node(sp.node);
  const core::FloorTrajectory& fl = db.floor[nd.clip];
  const Eigen::Vector2d from = fl.position[nd.frame];
  // Start direction: travel over the next second, else the facing heading.
  const int n = static_cast<int>(fl.position.size());
  const int ahead = std::min(n - 1, nd.frame + std::max(1, static_cast<int>(std::lround(1.0 / db.frame_time))));
  const Eigen::Vector2d d = fl.position[ahead] - from;
  const double bl = db.skeleton ? db.skeleton->CharacteristicLength() : 1.0;
  const double from_heading = d.norm() >= 0.1 * bl ? std::atan2(d.x(), d.y()) : fl.heading[nd.frame];

  Eigen::Vector2d to = from;
  double to_heading = from_heading;
  if (has_path && path.valid()) {
    to = path.points()[0];
    const Eigen::Vector2d dir = path.Direction(0);
    to_heading = std::atan2(dir.x(), dir.y());
  }
  if (r.start_position) to = *r.start_position;
  if (r.start_heading_rad) to_heading = *r.start_heading_rad;
  sp.transform = core::AlignFloor(from, from_heading, to, to_heading);
  return sp;
}

}  // namespace

Result<StartPlacement> ResolveStart(const ServingGraph& serving, const SynthesisRequest& r) {
  return ResolveStartOn(serving.graph(), r, r.path.size() >= 2 ? SearchPath(serving, r.path) : Polyline());
}

Result<ValidatedRequest> ValidateStage(const MotionGraph& graph, const SynthesisRequest& given,
                                       const std::atomic<bool>* cancel) {
  auto by_source = ResolveSourcePositions(graph, given);
  if (!by_source.ok()) return by_source.error();
  const SynthesisRequest& request = *by_source ? **by_source : given;
  ValidatedRequest out;
  // The search deadline counts from here: pose matching and the pose tables come
  // out of it (rendering after the search is bounded by the output-length limit
  // and polls `cancel`).
  out.start = std::chrono::steady_clock::now();
  const MotionDatabase& db = graph.database();
  // Pose constraints given as poses: their nearest graph frames stand in for them.
  out.matched.resize(request.poses.size());
  std::optional<SynthesisRequest> resolved;
  for (size_t i = 0; i < request.poses.size(); ++i) {
    const PoseConstraint& pc = request.poses[i];
    if (!pc.pose) continue;
    auto m = NearestKeptFrame(graph, *pc.pose, pc.pose_frame, cancel);
    if (!m.ok()) return PoseError(i, m.error());
    if (!resolved) resolved = request;
    PoseConstraint& q = resolved->poses[i];
    q.clip = db.sources[m->clip].name;
    q.frame = m->frame;
    q.pose.reset();
    out.matched[i] = *m;
  }
  out.request = resolved ? std::move(*resolved) : request;
  MG_RETURN_IF_ERROR(ValidateRequest(graph, out.request));
  return out;
}

namespace {

// The output's length limit: at most max_s seconds of motion, max_total graph frames.
struct OutputLimit {
  double max_s = 0;
  int max_total = 0;
  std::string text;  // for messages: "12.0 s of motion (the server's limit)"
};

OutputLimit LimitOf(const MotionGraph& graph, const SynthesisRequest& r, const SynthesisOptions& so) {
  const MotionDatabase& db = graph.database();
  const double dt = db.frame_time;
  // The output's length limit, in graph frames, before anything is tabulated,
  // searched or rendered: max_seconds of motion, and output frames x joints at most
  // max_joint_frames at the output frame rate.
  const double out_fps = r.fps > 0 ? r.fps : 1.0 / dt;
  const double limit_s = std::clamp(so.max_seconds, dt, kMaxSynthesisSeconds);
  const double joints = std::max(1, db.skeleton ? db.skeleton->num_joints() : 1);
  const double out_frames_cap = std::max(2.0, static_cast<double>(so.max_joint_frames) / joints);
  const double limit_by_frames_s = (out_frames_cap - 1) / out_fps;
  OutputLimit lim;
  lim.max_s = std::min(limit_s, limit_by_frames_s);
  lim.max_total = static_cast<int>(std::floor(lim.max_s / dt + 1e-9)) + 1;
  lim.text = core::Fixed(lim.max_s, 1) + " s of motion (" +
             (lim.max_s < limit_s ? "at most " + std::to_string(so.max_joint_frames) + " output frames x joints at " +
                                        core::General(out_fps) + " fps"
                                  : std::string("the server's limit")) +
             ")";
  return lim;
}

// The pose schedule of the pose targets (windows cut at the limit); kUnsatisfiable,
// naming the pose and the nearest reachable time, when the start cannot reach them.
Status SchedulePoses(const MotionGraph& graph, const SynthesisRequest& r, const OutputLimit& lim,
                     const std::atomic<bool>* cancel, ResolvedSynthesis* out, int* last_constrained) {
  const double dt = graph.database().frame_time;
  const int max_total = lim.max_total;
  // Pose windows end at the limit (a tolerance of an hour must not make an hour of motion).
  for (PoseTarget& t : out->targets) {
    if (t.earliest > max_total - 1)
      return Invalid("constraints.poses[" + std::to_string(t.index) + "].time_s", core::General(r.poses[t.index].time_s) +
                     " s is after the limit of " + lim.text);
    t.latest = std::min(t.latest, max_total - 1);
    if (t.latest < t.offset)
      return MakeFieldError(ErrorCode::kUnsatisfiable, "constraints.poses[" + std::to_string(t.index) + "]", "clip '" +
                                                      r.poses[t.index].clip + "' frame " + std::to_string(t.frame) +
                                                      " cannot play within the limit of " + lim.text);
  }
  if (out->targets.empty()) return Status::Ok();
  SearchProblem& pb = out->problem;
  auto s = PoseSchedule::Build(graph, out->targets, size_t(512) << 20, cancel);
  if (!s.ok()) return s.error();
  out->schedule = std::move(s.value());
  pb.stages = out->schedule.get();
  for (const PoseTarget& t : out->schedule->targets()) *last_constrained = std::max(*last_constrained, t.latest);
  if (out->schedule->Feasible(0, 0, pb.start_node)) return Status::Ok();
  const auto fail = out->schedule->Diagnose(pb.start_node, static_cast<int>(std::lround(10.0 / dt)));
  const int k = std::max(fail.target, 0);
  const PoseTarget& t = out->schedule->targets()[k];
  const PoseConstraint& pc = r.poses[t.index];
  std::string m = "clip '" + pc.clip + "' frame " + std::to_string(t.frame) +
                  " cannot be played at " + core::Fixed(pc.time_s, 3) + " s +- " + core::Fixed(pc.tolerance_s, 3) + " s";
  if (k > 0) m += " after the earlier poses";
  if (fail.nearest_frame >= 0) {
    const double tn = fail.nearest_frame * dt;
    const double err = tn < pc.time_s - pc.tolerance_s ? pc.time_s - pc.tolerance_s - tn : tn - pc.time_s - pc.tolerance_s;
    m += "; nearest reachable time " + core::Fixed(tn, 3) + " s (best error " + core::Fixed(err, 3) + " s outside the window)";
  } else {
    m += "; it cannot be reached at all in that time";
  }
  return MakeFieldError(ErrorCode::kUnsatisfiable, "constraints.poses[" + std::to_string(t.index) + "]", m);
}

// Was the whole expansion budget spent (budget_hit with every expansion used),
// rather than some rounds stopped at their share of it (path_search.h,
// SearchStats::budget_hit)?
bool BudgetSpent(const SynthesisRequest& r, const SearchStats& s) { return s.expanded >= r.max_expansions; }

// When the walk ends (synthesis.h "When the walk ends"): end_frame, min_frames, max_frames.
void SetWalkEnd(const MotionGraph& graph, const SynthesisRequest& r, int max_total, int last_constrained,
                SearchProblem* pb) {
  const double dt = graph.database().frame_time;
  if (r.duration_s) {
    pb->end_frame = static_cast<int>(std::lround(*r.duration_s / dt)) + 1;
    pb->max_frames = pb->end_frame;
  } else if (pb->path.valid()) {
    int max_loc = -1;
    for (const LocationTarget& t : pb->locations) max_loc = std::max(max_loc, t.frame);
    pb->min_frames = max_loc + 1;
    const double v = MeanClipStep(graph);
    const double cap = v > 0 ? 3 * pb->path.length() / v + 10.0 / dt + pb->min_frames : max_total;
    pb->max_frames = static_cast<int>(std::min<double>(max_total, std::max<double>(cap, last_constrained + 2)));
  } else {
    pb->end_frame = std::min(last_constrained + 1, max_total);
    pb->max_frames = pb->end_frame;
  }
}

}  // namespace


Result<ResolvedSynthesis> ResolveStage(const ServingGraph& serving, const SynthesisRequest& r,
                                       const SynthesisOptions& so, const std::atomic<bool>* cancel) {
  const MotionGraph& graph = serving.graph();
  const MotionDatabase& db = graph.database();
  const double dt = db.frame_time;
  const double bl = db.skeleton ? db.skeleton->CharacteristicLength() : 1.0;
  ResolvedSynthesis out;
  SearchProblem& pb = out.problem;
  if (r.path.size() >= 2) pb.path = SearchPath(serving, r.path);
  auto start = ResolveStartOn(graph, r, pb.path);
  if (!start.ok()) return start.error();
  pb.start_node = start->node;
  pb.start = start->transform;

  // Poses: placed on the graph, tabulated over the time-expanded graph.
  const OutputLimit lim = LimitOf(graph, r, so);
  const int max_total = lim.max_total;
  if (r.duration_s && std::lround(*r.duration_s / dt) + 1 > max_total)
    return Invalid("constraints.duration_s", core::General(*r.duration_s) + " s is longer than the limit of " + lim.text);
  for (size_t i = 0; i < r.locations.size(); ++i)
    if (std::lround(r.locations[i].time_s / dt) >= max_total)
      return Invalid("constraints.locations[" + std::to_string(i) + "].time_s", core::General(r.locations[i].time_s) +
                     " s is after the limit of " + lim.text);

  auto targets = ResolvePoseTargets(graph, r.poses);
  if (!targets.ok()) return targets.error();
  out.targets = std::move(targets).value();
  int last_constrained = -1;
  MG_RETURN_IF_ERROR(SchedulePoses(graph, r, lim, cancel, &out, &last_constrained));
  for (const LocationConstraint& l : r.locations) {
    LocationTarget t;
    t.frame = static_cast<int>(std::lround(l.time_s / dt));
    t.position = l.position;
    t.facing = l.facing_rad;
    pb.locations.push_back(t);
    last_constrained = std::max(last_constrained, t.frame);
    out.location_tolerance.push_back(l.tolerance < 0 ? 0.25 * bl : l.tolerance);
  }
  SetWalkEnd(graph, r, max_total, last_constrained, &pb);
  return out;
}

Result<SearchedWalk> SearchStage(const ServingGraph& serving, const SynthesisRequest& r, const ResolvedSynthesis& resolved,
                                 const SynthesisOptions& so, std::chrono::steady_clock::time_point t_request,
                                 const std::atomic<bool>* cancel) {
  const MotionGraph& graph = serving.graph();
  if (cancel && cancel->load()) return MakeError(ErrorCode::kCancelled, "synthesis: cancelled");
  const SearchProblem& pb = resolved.problem;
  const bool has_path = pb.path.valid();
  PathSearchOptions po = so.search;
  static_cast<SearchControls&>(po) = r;  // the request's search controls
  const long long before_search_ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - t_request).count();
  po.deadline_ms = static_cast<int>(std::max<long long>(1, r.deadline_ms - before_search_ms));
  // Location constraints are hard, but the search weighs them against the path
  // (w_l * squared distance, path_search.h). When a walk misses one while a path
  // pulls elsewhere, the search runs again with w_l ten times higher (at most
  // so.location_retries times, within what is left of the deadline and the
  // expansion budget); the first walk that meets every location is kept, else
  // the one closest to them. The report's search statistics sum the runs.
  const auto t0 = t_request;
  std::optional<SearchOutcome> kept;
  std::vector<ConstraintError> kept_checks;
  double kept_miss = std::numeric_limits<double>::infinity();
  SearchStats total;
  for (int attempt = 0;; ++attempt) {
    auto found = SearchWalk(graph, serving.search_tables(), pb, po, cancel);
    if (!found.ok()) return found.error();
    total.expanded += found->stats.expanded;
    total.greedy_steps += found->stats.greedy_steps;
    total.replans += found->stats.replans;
    total.backtracks += found->stats.backtracks;
    total.narrowed_rounds += found->stats.narrowed_rounds;
    total.seconds += found->stats.seconds;
    total.rounds += found->stats.rounds;
    total.deadline_hit = total.deadline_hit || found->stats.deadline_hit;
    total.budget_hit = total.budget_hit || found->stats.budget_hit;
    auto checks = CheckConstraints(graph, found->walk, found->frames, resolved.targets, r.poses, r.locations,
                                   resolved.location_tolerance, r.duration_s);
    double miss = 0;  // location and facing errors beyond their tolerances
    for (const ConstraintError& ce : checks)
      if (!ce.satisfied && (ce.kind == ConstraintKind::kLocation || ce.kind == ConstraintKind::kFacing)) miss += std::max(ce.error, 1e-9);
    if (miss < kept_miss) {
      kept = std::move(found.value());
      kept_checks = std::move(checks);
      kept_miss = miss;
    }
    if (kept_miss == 0 || !has_path || pb.locations.empty() || attempt >= so.location_retries) break;
    const long long used_ms = std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - t0).count();
    if (r.deadline_ms > 0) {
      if (used_ms >= r.deadline_ms) break;
      po.deadline_ms = static_cast<int>(r.deadline_ms - used_ms);
    }
    if (r.max_expansions > 0) {
      if (total.expanded >= r.max_expansions) break;
      po.max_expansions = r.max_expansions - total.expanded;
    }
    po.location_weight *= 10;
  }
  return SearchedWalk{std::move(*kept), std::move(kept_checks), total};
}

namespace {

RenderOptions RenderOptionsFor(const SynthesisRequest& r, int frames, const std::atomic<bool>* cancel) {
  RenderOptions ro;
  ro.cancel = cancel;
  ro.fps = r.fps;
  ro.foot_cleanup = r.foot_cleanup;
  ro.max_frames = frames;
  ro.transitions = r.transitions;
  return ro;
}

}  // namespace

Result<RenderedWalk> RenderStage(const MotionGraph& graph, const SynthesisRequest& r, const SearchedWalk& searched,
                                 const std::atomic<bool>* cancel) {
  return RenderStitched(graph, searched.outcome.walk, RenderOptionsFor(r, searched.outcome.frames, cancel));
}

Result<std::optional<PathFitting>> FitStage(const MotionGraph& graph, const SynthesisRequest& r,
                                            const ResolvedSynthesis& resolved, const SearchedWalk& searched,
                                            const SynthesisOptions& so, RenderedWalk* rendered,
                                            double source_acceleration) {
  // Path fitting: per-frame corrections bending the walk toward the path.
  if (!resolved.problem.path.valid() || !r.path_fitting) return std::optional<PathFitting>();
  const MotionDatabase& db = graph.database();
  const SearchOutcome& oc = searched.outcome;
  std::vector<FloorSample> samples = WalkFloorSamples(graph, oc.walk);
  if (static_cast<int>(samples.size()) > oc.frames) samples.resize(oc.frames);
  PathFittingOptions fo = so.fitting;
  // No output floor step beyond the largest of the graph's clip edges (the sources' steps).
  // (1e-6 below it, so rounding in the renderer or the resampler cannot push a step over it).
  if (fo.max_step <= 0) fo.max_step = LargestClipStep(graph) * (1 - 1e-6);
  std::vector<int> pinned;  // location constraints stay where the search met them
  for (const LocationTarget& t : resolved.problem.locations) pinned.push_back(t.frame);
  const double bl = db.skeleton ? db.skeleton->CharacteristicLength() : 1.0;
  if (source_acceleration > 0) fo.acceleration_cap = source_acceleration;
  // The guard's joints: the rendered walk before the corrections (graph rate, one frame per sample).
  std::vector<Eigen::Vector3d> joints;
  WalkJoints walk_joints;
  if (rendered && fo.limit_acceleration && rendered->motion.num_frames() == static_cast<int>(samples.size())) {
    joints = core::GlobalPositions(rendered->motion);
    walk_joints = WalkJoints{&joints, rendered->motion.num_joints()};
  }
  auto fr = FitPath(samples, r.path, db.frame_time, bl, fo, pinned, walk_joints);
  if (!fr.ok()) return fr.error();
  if (rendered) MG_RETURN_IF_ERROR(ApplyFloorCorrections(fr->corrections, &rendered->motion));
  return std::optional<PathFitting>(std::move(fr).value());
}

Status CleanupStage(const MotionGraph& graph, const SynthesisRequest& r, RenderedWalk* rendered,
                    const std::atomic<bool>* cancel, double source_acceleration) {
  // RenderOptionsFor's max_frames is not used by FinishRender.
  RenderOptions ro = RenderOptionsFor(r, -1, cancel);
  if (source_acceleration > 0) ro.cleanup.acceleration_cap = source_acceleration;
  return FinishRender(graph, ro, rendered);
}

namespace {

// The walk's segments, cut at its end; consecutive clip edges that continue the same
// clip are one piece of it (dense graphs have a node on nearly every frame).
void AddSegments(const MotionGraph& graph, const SearchOutcome& oc, SynthesisReport* rep) {
  const MotionDatabase& db = graph.database();
  int f = 0;
  for (int e : oc.walk.edges) {
    if (f >= oc.frames) break;
    const Edge& ed = graph.edge(e);
    const int used = std::min(ed.num_frames, oc.frames - f);
    SegmentInfo si;
    si.clip = db.sources[ed.clip].name;
    si.begin = ed.begin;
    si.end = ed.begin + used;
    si.transition = ed.kind == EdgeKind::kTransition;
    rep->transitions_used += si.transition;
    f += ed.num_frames;
    SegmentInfo* last = rep->segments.empty() ? nullptr : &rep->segments.back();
    if (!si.transition && last && !last->transition && last->clip == si.clip && last->end == si.begin) {
      last->end = si.end;
      continue;
    }
    rep->segments.push_back(si);
  }
  AddSourceFrames(db, &rep->segments);
}

}  // namespace

void SetPathFigures(const PathDeviation& pd, double bl, SynthesisReport* rep) {
  rep->path_error_mean = pd.mean;
  rep->path_error_max = pd.max;
  rep->path_error_mean_bl = pd.mean / bl;
  rep->path_error_max_bl = pd.max / bl;
  rep->final_distance = pd.final_distance;
  rep->progress = pd.progress;
  rep->arc_error_mean = pd.arc_mean;
  rep->arc_error_max = pd.arc_max;
  rep->arc_error_sum_sq = pd.arc_sum_sq;
  rep->arc_error_mean_bl = pd.arc_mean / bl;
  rep->arc_error_max_bl = pd.arc_max / bl;
}

namespace {

// The path figures of the output (or of the fitted walk samples when not rendered),
// the path constraint and its warning.
void MeasurePath(const MotionGraph& graph, const SynthesisRequest& r, const ResolvedSynthesis& resolved,
                 const SearchOutcome& oc, const std::optional<PathFitting>& fit, const core::Motion* motion,
                 SynthesisReport* rep) {
  const MotionDatabase& db = graph.database();
  const double dt = db.frame_time;
  const double bl = db.skeleton ? db.skeleton->CharacteristicLength() : 1.0;
  const SearchProblem& pb = resolved.problem;
  std::vector<Eigen::Vector2d> pos;
  if (motion) {
    const core::FloorTrajectory tr = core::ComputeFloorTrajectory(*motion, db.travel);
    pos = tr.position;
  } else {
    const auto s = WalkFloorSamples(graph, oc.walk);
    for (int i = 0; i < oc.frames && i < static_cast<int>(s.size()); ++i)
      pos.push_back(fit ? core::Apply(fit->corrections[i], s[i].position) : s[i].position);
  }
  const PathDeviation pd = MeasurePathDeviation(pos, r.path, bl);
  SetPathFigures(pd, bl, rep);
  // Satisfied only within the stated tolerance (graph/path_constraint.h), not
  // when the search's own stop rule (walked length >= path length) fired.
  const ConstraintError ce = CheckPathConstraint(pd, bl);
  rep->constraints.push_back(ce);
  std::string reason;
  if (oc.capped && !oc.covered) reason = "not covered within " + core::Fixed(pb.max_frames * dt, 1) + " s of motion";
  else if (r.duration_s && !oc.covered) reason = "not covered within duration_s " + core::General(*r.duration_s) + " s";
  else if (oc.stats.budget_hit) {
    const std::string budget = "(max_expansions " + std::to_string(r.max_expansions) + ")";
    reason = BudgetSpent(r, rep->search) ? "the search's expansion budget " + budget + " was spent"
                                         : "the search's rounds were held to their share of the expansion budget " + budget;
  }
  else if (oc.stats.deadline_hit) reason = "the search's deadline of " + std::to_string(r.deadline_ms) + " ms was reached";
  else if (!pb.locations.empty()) reason = "the location constraints pulled it off the path";
  if (auto w = PathStopsShortWarning(ce, pd, bl, reason)) rep->warnings.push_back(*w);
}

}  // namespace

Result<SynthesisResult> MeasureStage(const MotionGraph& graph, const ValidatedRequest& validated,
                                     const ResolvedSynthesis& resolved, SearchedWalk searched,
                                     const std::optional<PathFitting>& fit, RenderedWalk* rendered) {
  const SynthesisRequest& r = validated.request;
  const double dt = graph.database().frame_time;
  const SearchOutcome& oc = searched.outcome;
  SynthesisResult res;
  res.walk = oc.walk;
  SynthesisReport& rep = res.report;
  rep.search = searched.stats;
  AddSegments(graph, oc, &rep);
  rep.constraints = std::move(searched.checks);
  for (ConstraintError& ce : rep.constraints)
    if (ce.kind == ConstraintKind::kPose && ce.index >= 0 && ce.index < static_cast<int>(validated.matched.size()) &&
        validated.matched[ce.index])
      ce.detail = "nearest graph frame to the given pose: clip '" + r.poses[ce.index].clip + "' frame " +
                  std::to_string(r.poses[ce.index].frame) + " (RMS distance " + core::Fixed(validated.matched[ce.index]->cost, 3) +
                  " body lengths); " + ce.detail;
  if (fit) rep.fitting = fit->report;
  if (rendered) {
    res.motion = std::move(rendered->motion);
    rep.frames = res.motion.num_frames();
    rep.fps = res.motion.fps();
    rep.duration_s = res.motion.duration();
  } else {
    rep.frames = oc.frames;
    rep.fps = 1.0 / dt;
    rep.duration_s = (oc.frames - 1) * dt;
  }
  if (resolved.problem.path.valid())
    MeasurePath(graph, r, resolved, oc, fit, rendered ? &res.motion : nullptr, &rep);
  if (oc.stats.deadline_hit)
    rep.warnings.push_back("search: deadline of " + std::to_string(r.deadline_ms) + " ms reached; the walk is the best found in time");
  if (oc.stats.budget_hit && BudgetSpent(r, rep.search))
    rep.warnings.push_back("search: expansion budget of " + std::to_string(r.max_expansions) +
                           " reached; the walk is the best found within it");
  else if (oc.stats.budget_hit)
    rep.warnings.push_back("search: rounds stopped at their share of the expansion budget (max_expansions " +
                           std::to_string(r.max_expansions) + ", spread over the rounds the path needs at the graph's mean clip speed; " +
                           std::to_string(rep.search.expanded) + " expanded in all); the walk is the best found within them: a larger "
                           "max_expansions searches them fully");

  // Hard constraints not met: say which and the best error reached.
  for (const ConstraintError& ce : rep.constraints) {
    if (ce.satisfied || ce.kind == ConstraintKind::kPath) continue;
    const bool pose = ce.kind == ConstraintKind::kPose, duration = ce.kind == ConstraintKind::kDuration;
    const bool facing = ce.kind == ConstraintKind::kFacing, location = ce.kind == ConstraintKind::kLocation;
    std::string field = pose ? "constraints.poses" : duration ? "constraints.duration_s" : "constraints.locations";
    if (!duration) field += "[" + std::to_string(ce.index) + "]";
    if (facing) field += ".facing_rad";
    return MakeFieldError(ErrorCode::kUnsatisfiable, field, "not met: " + ce.detail + " (best error " + core::Fixed(ce.error, 3) +
                                                    (facing ? " rad)" : location ? " units)" : " s)"));
  }
  return res;
}

namespace {

// Synthesize in the graph's canonical frame (Y up; requests and output in it):
// motion matching, or the stages of synthesis_stages.h.
Result<SynthesisResult> SynthesizeCanonical(const ServingGraph& serving, const SynthesisRequest& given,
                                            const SynthesisOptions& so, const std::atomic<bool>* cancel) {
  const MotionGraph& graph = serving.graph();
  if (given.method == SynthesisMethod::kMotionMatching) {
    auto by_source = ResolveSourcePositions(graph, given);
    if (!by_source.ok()) return by_source.error();
    return SynthesizeMotionMatching(serving, *by_source ? **by_source : given, cancel);
  }
  auto valid = ValidateStage(graph, given, cancel);
  if (!valid.ok()) return valid.error();
  const SynthesisRequest& r = valid->request;
  auto resolved = ResolveStage(serving, r, so, cancel);
  if (!resolved.ok()) return resolved.error();
  auto searched = SearchStage(serving, r, *resolved, so, valid->start, cancel);
  if (!searched.ok()) return searched.error();
  if (cancel && cancel->load()) return MakeError(ErrorCode::kCancelled, "synthesis: cancelled");
  std::optional<RenderedWalk> rendered;
  if (so.render) {
    auto stitched = RenderStage(graph, r, *searched, cancel);
    if (!stitched.ok()) return stitched.error();
    rendered = std::move(stitched).value();
  }
  auto fit = FitStage(graph, r, *resolved, *searched, so, rendered ? &*rendered : nullptr, serving.source_acceleration());
  if (!fit.ok()) return fit.error();
  if (rendered) MG_RETURN_IF_ERROR(CleanupStage(graph, r, &*rendered, cancel, serving.source_acceleration()));
  return MeasureStage(graph, *valid, *resolved, std::move(searched).value(), *fit, rendered ? &*rendered : nullptr);
}

}  // namespace

Result<SynthesisResult> Synthesize(const ServingGraph& serving, const SynthesisRequest& request,
                                   const SynthesisOptions& so, const std::atomic<bool>* cancel) {
  const core::SourceLayout& layout = serving.graph().database().layout;
  if (!layout.source || layout.identity) return SynthesizeCanonical(serving, request, so, cancel);
  // The request speaks the source files' floor coordinates; the graph is canonical.
  SynthesisRequest r = request;
  for (Eigen::Vector2d& p : r.path) p = core::SourceFloorToCanonical(layout, p);
  if (r.start_position) r.start_position = core::SourceFloorToCanonical(layout, *r.start_position);
  if (r.start_heading_rad) r.start_heading_rad = core::SourceHeadingToCanonical(layout, *r.start_heading_rad);
  for (LocationConstraint& l : r.locations) {
    l.position = core::SourceFloorToCanonical(layout, l.position);
    if (l.facing_rad) l.facing_rad = core::SourceHeadingToCanonical(layout, *l.facing_rad);
  }
  auto result = SynthesizeCanonical(serving, r, so, cancel);
  if (!result.ok() || result->motion.num_frames() == 0) return result;
  auto source = core::FromCanonical(result->motion, layout);
  if (!source.ok()) return MakeError(ErrorCode::kInternal, "synthesis: output layout: " + source.error().message);
  result->motion = std::move(source).value();
  return result;
}

Result<SynthesisResult> Synthesize(const MotionGraph& graph, const SynthesisRequest& request,
                                   const SynthesisOptions& so, const std::atomic<bool>* cancel) {
  // Not owned: the bundle lives for this call only, and `graph` outlives it.
  const MotionGraphPtr unowned(MotionGraphPtr(), &graph);
  const ServingGraphPtr serving = request.method == SynthesisMethod::kMotionMatching ? ServingGraph::Make(unowned)
                                                                                      : ServingGraph::ForSearch(unowned);
  return Synthesize(*serving, request, so, cancel);
}

}  // namespace mg::graph
