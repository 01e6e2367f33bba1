#include "graph/motion_matching.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include "core/foot_contact.h"
#include "core/format.h"
#include "core/rotation.h"
#include "core/time_warp.h"
#include "graph/foot_cleanup.h"
#include "graph/motion_quality.h"
#include "graph/path_constraint.h"
#include "graph/polyline.h"
#include "graph/source_frames.h"
#include "graph/synthesis.h"
#include "graph/synthesis_stages.h"

namespace mg::graph {
namespace {

// Arc length of the point of `pl` nearest x among the segments overlapping
// [lo, hi] (arc lengths), tracked: the caller passes a window around the last one.
double ProjectOnWindow(const Polyline& pl, const Eigen::Vector2d& x, double lo, double hi) {
  const auto& pts = pl.points();
  const auto& arc = pl.arc_lengths();
  double best_d = std::numeric_limits<double>::infinity(), best_s = std::clamp(lo, 0.0, pl.length());
  for (size_t i = 0; i + 1 < pts.size(); ++i) {
    if (arc[i + 1] < lo || arc[i] > hi) continue;
    const Eigen::Vector2d d = pts[i + 1] - pts[i];
    const double len = arc[i + 1] - arc[i];
    double u = len > 0 ? (x - pts[i]).dot(d) / (len * len) : 0;
    u = std::clamp(u, std::max(0.0, (lo - arc[i]) / std::max(len, 1e-12)), std::min(1.0, (hi - arc[i]) / std::max(len, 1e-12)));
    const double dist = (pts[i] + u * d - x).norm();
    if (dist < best_d) {
      best_d = dist;
      best_s = arc[i] + u * len;
    }
  }
  return best_s;
}

}  // namespace

Status ValidateMotionMatchingOptions(const MotionMatchingOptions& o, const std::string& field) {
  auto bad = [&](const char* member, const std::string& detail) {
    return MakeFieldError(ErrorCode::kInvalidArgument, field + "." + member, detail);
  };
  if (o.weights) MG_RETURN_IF_ERROR(ValidateWeights(*o.weights, field + ".weights"));
  if (!std::isfinite(o.search_interval_s) || o.search_interval_s <= 0 || o.search_interval_s > 10)
    return bad("search_interval_s", "expected (0, 10] s, got " + core::General(o.search_interval_s));
  if (!std::isfinite(o.halflife_s) || o.halflife_s < 0 || o.halflife_s > 10)
    return bad("halflife_s", "expected [0, 10] s, got " + core::General(o.halflife_s));
  if (!std::isfinite(o.ignore_near_s) || o.ignore_near_s < 0 || o.ignore_near_s > 10)
    return bad("ignore_near_s", "expected [0, 10] s, got " + core::General(o.ignore_near_s));
  return Status::Ok();
}

Result<MotionMatcher> MotionMatcher::Create(const ServingGraph& serving, int clip, int frame,
                                            const core::FloorTransform& placement, const MotionMatchingOptions& options) {
  MG_RETURN_IF_ERROR(ValidateMotionMatchingOptions(options));
  const MatchingTables* t = serving.matching();
  if (!t) return MakeError(ErrorCode::kFailedPrecondition, "motion matching: " + serving.matching_error());
  const MotionGraph& graph = serving.graph();
  const MotionDatabase& db = graph.database();
  if (clip < 0 || clip >= db.num_clips())
    return MakeError(ErrorCode::kInvalidArgument, "motion matching: clip " + std::to_string(clip) + " out of range");
  if (frame < 0 || frame >= db.clips[clip].num_frames())
    return MakeError(ErrorCode::kInvalidArgument, "motion matching: frame " + std::to_string(frame) + " outside clip '" +
                                                      db.sources[clip].name + "'");
  MotionMatcher m;
  m.graph_ = &graph;
  m.tables_ = t;
  m.options_ = options;
  m.w2_ = FeatureIndex::SquaredWeights(options.weights ? *options.weights : t->features.default_weights);
  m.clip_ = clip;
  m.frame_ = frame;
  m.W_ = placement;
  m.inertializer_ = core::Inertializer(*db.skeleton);
  m.interval_frames_ = std::max(1, static_cast<int>(std::lround(options.search_interval_s / db.frame_time)));
  m.ignore_near_frames_ = static_cast<int>(std::lround(options.ignore_near_s / db.frame_time));
  return m;
}

core::Pose MotionMatcher::Placed(int clip, int frame, const core::FloorTransform& W) const {
  const MotionDatabase& db = graph_->database();
  core::Pose p = db.clips[clip].GetPose(frame);
  (void)core::ApplyFloorTransform(p, *db.skeleton, W);  // the skeleton has a carrier (checked by the graph build)
  return p;
}

Eigen::Vector2d MotionMatcher::position() const {
  return core::ApplyXZ(W_, graph_->database().floor[clip_].position[frame_]);
}

double MotionMatcher::heading() const {
  return core::ApplyToHeading(W_, graph_->database().floor[clip_].heading[frame_]);
}

double MotionMatcher::speed() const {
  const float* r = tables_->features.row(graph_->database().clip_offset[clip_] + frame_) + GroupInfo(kTravelVelocity).begin;
  return std::hypot(r[0], r[2]);
}

core::Pose MotionMatcher::Current() const { return Placed(clip_, frame_, W_); }

core::Pose MotionMatcher::Step(const DesiredTrajectory& desired) {
  const MotionDatabase& db = graph_->database();
  const FeatureDatabase& fd = tables_->features;
  const double dt = db.frame_time;
  switched_ = false;
  const int n = db.clips[clip_].num_frames();
  const int next = frame_ + 1;
  const int g_next = db.clip_offset[clip_] + next;
  const bool next_ok = next < n && fd.candidate[g_next];
  ++since_search_;
  if (!next_ok || since_search_ >= interval_frames_) {
    since_search_ = 0;
    const auto t0 = std::chrono::steady_clock::now();
    // Query: the played frame's pose features, the desired trajectory in its floor frame.
    float q[kFeatureDims];
    std::copy(fd.row(db.clip_offset[clip_] + frame_), fd.row(db.clip_offset[clip_] + frame_) + kFeatureDims, q);
    const Eigen::Vector2d origin = position();
    const double h = heading();
    const Eigen::Quaterniond to_local = core::YawRotation(-h);
    for (int k = 0; k < kTrajectorySamples; ++k) {
      const Eigen::Vector2d d = desired.position[k] - origin;
      const Eigen::Vector3d l = to_local * Eigen::Vector3d(d.x(), 0, d.y());
      q[GroupInfo(kTrajectoryPosition).begin + 2 * k] = static_cast<float>(l.x());
      q[GroupInfo(kTrajectoryPosition).begin + 2 * k + 1] = static_cast<float>(l.z());
      q[GroupInfo(kTrajectoryFacing).begin + 2 * k] = static_cast<float>(std::sin(desired.heading[k] - h));
      q[GroupInfo(kTrajectoryFacing).begin + 2 * k + 1] = static_cast<float>(std::cos(desired.heading[k] - h));
    }
    float z[kFeatureDims];
    fd.Normalize(q, z);
    // Carrying on costs C(next); only a cheaper candidate can win (the search's bound).
    float continue_cost = std::numeric_limits<float>::infinity();
    if (next_ok) {
      float zn[kFeatureDims];
      fd.Normalize(fd.row(g_next), zn);
      continue_cost = FeatureCost(zn, z, w2_);
    }
    const FeatureMatch best = tables_->index.Nearest(z, w2_, continue_cost);
    ++searches_;
    search_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const int bc = best.frame >= 0 ? db.ClipOfGlobalFrame(best.frame) : -1;
    const int bf = bc >= 0 ? best.frame - db.clip_offset[bc] : -1;
    const bool near = bc == clip_ && std::abs(bf - next) <= ignore_near_frames_;
    const bool take = best.frame >= 0 && (!next_ok || (!near && best.cost < continue_cost));
    if (take) {
      // Where the old clip's next frame would have been (the last frame held at a clip end).
      const int an = std::min(next, n - 1);
      const core::FloorTrajectory& fa = db.floor[clip_];
      const core::FloorTrajectory& fb = db.floor[bc];
      const core::FloorTransform W2 = core::AlignFloor(fb.position[bf], fb.heading[bf], core::ApplyXZ(W_, fa.position[an]),
                                                       core::ApplyToHeading(W_, fa.heading[an]));
      if (options_.halflife_s > 0)
        inertializer_.Transition(Placed(clip_, frame_, W_), Placed(clip_, an, W_), Placed(bc, bf - 1, W2),
                                 Placed(bc, bf, W2), dt);
      clip_ = bc;
      frame_ = bf;
      W_ = W2;
      switched_ = true;
      ++switches_;
    } else {
      frame_ = std::min(next, n - 1);
    }
  } else {
    frame_ = next;
  }
  const core::Pose p = Placed(clip_, frame_, W_);
  if (options_.halflife_s <= 0) return p;
  return inertializer_.Apply(p, options_.halflife_s, dt);
}

namespace {

// v_ref: mean floor speed of the moving candidate frames (file units / s).
double ReferenceSpeed(const FeatureDatabase& fd, double bl) {
  double vsum = 0;
  long long vn = 0;
  for (int g = 0; g < fd.num_frames; ++g) {
    if (!fd.candidate[g]) continue;
    const float* v = fd.row(g) + GroupInfo(kTravelVelocity).begin;
    const double s = std::hypot(v[0], v[2]);
    if (s > 0.1 * bl) {
      vsum += s;
      ++vn;
    }
  }
  return vn > 0 ? vsum / vn : bl;
}

// The trajectory asked of the matcher at arc length s along the path, at speed v
// (file units / s): the path's points at the feature database's future frames.
DesiredTrajectory Want(const Polyline& pl, double s, double v, double dt, double bl, const FeatureDatabase& fd,
                       double heading) {
  const double L = pl.length();
  DesiredTrajectory want;
  int seg = 0;
  Eigen::Vector2d prev = pl.At(s, &seg);
  double prev_heading = heading;
  for (int k = 0; k < kTrajectorySamples; ++k) {
    const Eigen::Vector2d p = pl.At(std::min(L, s + v * fd.future_frames[k] * dt), &seg);
    const Eigen::Vector2d d = p - prev;
    want.position[k] = p;
    // Facing along the chord from the previous sample (rounds the corners); near the end, unchanged.
    want.heading[k] = d.norm() > 0.05 * bl ? std::atan2(d.x(), d.y()) : prev_heading;
    // Keep headings continuous with the character's (no 2 pi jumps).
    want.heading[k] = heading + core::WrapAngle(want.heading[k] - heading);
    prev = p;
    prev_heading = want.heading[k];
  }
  return want;
}

// The played (clip, frame) per output frame as report segments (runs of one clip).
std::vector<SegmentInfo> Segments(const MotionDatabase& db, const std::vector<std::pair<int, int>>& origin) {
  std::vector<SegmentInfo> segments;
  for (size_t f = 0; f < origin.size(); ++f) {
    const auto [c, fr] = origin[f];
    SegmentInfo* last = segments.empty() ? nullptr : &segments.back();
    if (last && last->clip == db.sources[c].name && last->end == fr) {
      last->end = fr + 1;
      continue;
    }
    segments.push_back(SegmentInfo{db.sources[c].name, fr, fr + 1, false});
  }
  AddSourceFrames(db, &segments);
  return segments;
}

// Foot locking from the played clips' contact labels, then the limb IK (foot_cleanup.h).
Status CleanFeet(const MotionDatabase& db, const std::vector<std::pair<int, int>>& origin, core::Motion* out) {
  auto feet = core::DetectFootJoints(*db.skeleton);
  if (!feet.ok()) return Status::Ok();
  std::vector<std::optional<core::FootContacts>> per_clip(db.num_clips());
  core::FootContacts labels;
  labels.num_frames = out->num_frames();
  for (auto& c : labels.contact) c.assign(out->num_frames(), 0);
  for (size_t f = 0; f < origin.size(); ++f) {
    const int c = origin[f].first;
    if (!per_clip[c]) {
      auto d = core::DetectContacts(db.clips[c], *feet);
      if (!d.ok()) return d.error();
      per_clip[c] = std::move(d).value();
    }
    for (int k = 0; k < 2; ++k) labels.contact[k][f] = per_clip[c]->contact[k][origin[f].second];
  }
  auto cleaned = CleanupFootSkate(out, *feet, labels);
  if (!cleaned.ok()) return cleaned.error();
  return Status::Ok();
}

}  // namespace

Result<SynthesisResult> SynthesizeMotionMatching(const ServingGraph& serving, const SynthesisRequest& r,
                                                 const std::atomic<bool>* cancel) {
  const MotionGraph& graph = serving.graph();
  MG_RETURN_IF_ERROR(ValidateRequest(graph, r));
  auto unsupported = [](const std::string& what) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "method: motion_matching follows a path only; " + what + " need \"method\": \"graph_search\"");
  };
  if (!r.poses.empty()) return unsupported("constraints.poses");
  if (!r.locations.empty()) return unsupported("constraints.locations");
  if (r.duration_s) return unsupported("constraints.duration_s");
  const MotionDatabase& db = graph.database();
  const double dt = db.frame_time;
  const double bl = db.skeleton->CharacteristicLength();
  auto start = ResolveStart(serving, r);
  if (!start.ok()) return start.error();
  const Node nd = graph.node(start->node);
  auto mm = MotionMatcher::Create(serving, nd.clip, nd.frame, start->transform, r.matching);
  if (!mm.ok()) return mm.error();
  MotionMatcher& m = mm.value();
  const FeatureDatabase& fd = m.tables().features;

  const double v_ref = ReferenceSpeed(fd, bl);

  const Polyline pl(r.path);
  const double L = pl.length();
  const int cap = static_cast<int>(std::min(kMaxSynthesisSeconds / dt, (3 * L / v_ref + 10.0) / dt)) + 1;

  SynthesisResult res;
  SynthesisReport& rep = res.report;
  res.walk.start_node = start->node;
  res.walk.start = start->transform;
  core::Motion out(db.skeleton, dt, 0);
  out.Reserve(cap);
  std::vector<std::pair<int, int>> origin;  // (clip, frame) per output frame
  out.AppendPose(m.Current());
  origin.push_back({m.clip(), m.frame()});
  double s = 0;
  bool covered = false;
  while (out.num_frames() < cap) {
    if (cancel && cancel->load()) return MakeError(ErrorCode::kCancelled, "synthesis: cancelled");
    const Eigen::Vector2d x = m.position();
    const double v = std::clamp(m.speed(), v_ref, 2 * v_ref);
    s = ProjectOnWindow(pl, x, s - 0.5 * bl, s + v * dt * 2 + bl);
    if (s >= L - 0.5 * bl && (x - pl.points().back()).norm() < 0.25 * bl) {
      covered = true;
      break;
    }
    out.AppendPose(m.Step(Want(pl, s, v, dt, bl, fd, m.heading())));
    origin.push_back({m.clip(), m.frame()});
  }
  rep.search.seconds = m.search_seconds();  // time in the feature searches
  rep.search.rounds = m.searches();
  rep.search.expanded = m.searches();
  rep.transitions_used = m.switches();
  rep.segments = Segments(db, origin);
  if (r.foot_cleanup) MG_RETURN_IF_ERROR(CleanFeet(db, origin, &out));
  if (r.fps > 0 && std::abs(r.fps * dt - 1.0) > 1e-9) {
    auto rs = core::Resample(out, r.fps);
    if (!rs.ok()) return rs.error();
    out = std::move(rs).value();
  }
  out.set_name("synthesized");
  res.motion = std::move(out);
  rep.frames = res.motion.num_frames();
  rep.fps = res.motion.fps();
  rep.duration_s = res.motion.duration();

  const core::FloorTrajectory tr = core::ComputeFloorTrajectory(res.motion, db.travel);
  const PathDeviation pd = MeasurePathDeviation(tr.position, r.path, bl);
  SetPathFigures(pd, bl, &rep);
  const ConstraintError ce = CheckPathConstraint(
      pd, bl, "motion matching: " + std::to_string(m.switches()) + " switches in " + std::to_string(m.searches()) + " searches; ");
  rep.constraints.push_back(ce);
  if (auto w = PathStopsShortWarning(ce, pd, bl, covered ? "" : "not covered within " + core::Fixed(cap * dt, 1) + " s of motion"))
    rep.warnings.push_back(*w);
  return res;
}

}  // namespace mg::graph
