#include "graph/walk_renderer.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>

#include "core/floor_transform.h"
#include "core/foot_contact.h"
#include "core/inertialization.h"
#include "core/interpolation.h"
#include "core/posture.h"
#include "core/rotation.h"
#include "core/time_warp.h"
#include "core/travel.h"
#include "graph/render_steps.h"
#include "graph/transition.h"

namespace mg::graph {
namespace {

// The floor frame of a sample: maps the floor origin facing heading 0 onto the
// sample's position and heading.
core::FloorTransform FrameOf(const Eigen::Vector2d& position, double heading) {
  return core::FloorTransform{heading, position.x(), position.y()};
}

// World transform of one joint of a pose, walking its ancestor chain only.
class ChainFk {
 public:
  ChainFk(const core::Skeleton& sk, int joint) : sk_(sk) {
    for (int k = joint; k >= 0; k = sk.parent(k)) chain_.insert(chain_.begin(), k);
  }
  // World position / orientation of the chain's last joint (upto = chain size) or
  // of its parent (upto = chain size - 1; identity for the root).
  void World(const core::Pose& pose, size_t upto, Eigen::Vector3d* p, Eigen::Quaterniond* q) const {
    *p = Eigen::Vector3d::Zero();
    *q = Eigen::Quaterniond::Identity();
    for (size_t n = 0; n < upto; ++n) {
      const int k = chain_[n];
      const int s = sk_.translation_slot(k);
      *p += *q * (s >= 0 ? pose.translations[s] : sk_.joint(k).offset);
      *q = *q * pose.rotations[k];
    }
    q->normalize();
  }
  size_t size() const { return chain_.size(); }

 private:
  const core::Skeleton& sk_;
  std::vector<int> chain_;
};

// Travel-joint floor sample of a pose, as core::ComputeFloorTrajectory defines it.
struct TravelSampler {
  ChainFk fk;
  Eigen::Vector3d forward;
  FloorSample Sample(const core::Pose& pose, double fallback_heading) const {
    Eigen::Vector3d p;
    Eigen::Quaterniond q;
    fk.World(pose, fk.size(), &p, &q);
    const std::optional<double> yaw = core::YawOf(q, forward);
    return FloorSample{Eigen::Vector2d(p.x(), p.z()), yaw ? *yaw : fallback_heading};
  }
};

// Blends two poses that are each expressed in their own floor frame (travel joint
// at the floor origin, heading 0). See walk_renderer.h, step 2.
class PoseBlender {
 public:
  PoseBlender(const core::Skeleton& sk, int travel_joint) : fk_(sk, travel_joint), travel_(travel_joint) {
    slot_ = sk.translation_slot(travel_joint);
    world_blend_ = slot_ >= 0 && sk.parent(travel_joint) >= 0;
  }
  void Blend(const core::Pose& a, const core::Pose& b, double t, core::Pose* out) const {
    core::InterpolatePose(a, b, t, out);
    if (!world_blend_) return;
    Eigen::Vector3d pa, pb, pp;
    Eigen::Quaterniond qa, qb, qp;
    fk_.World(a, fk_.size(), &pa, &qa);
    fk_.World(b, fk_.size(), &pb, &qb);
    fk_.World(*out, fk_.size() - 1, &pp, &qp);  // blended parent
    const Eigen::Vector3d p = (1 - t) * pa + t * pb;
    const Eigen::Quaterniond q = core::Slerp(qa, qb, t);
    const Eigen::Quaterniond inv = qp.conjugate();
    out->translations[slot_] = inv * (p - pp);
    out->rotations[travel_] = (inv * q).normalized();
  }

 private:
  ChainFk fk_;
  int travel_ = 0;
  int slot_ = -1;
  bool world_blend_ = false;
};

Status CheckOptions(const RenderOptions& o) {
  if (!std::isfinite(o.halflife_s) || o.halflife_s <= 0 || o.halflife_s > 10)
    return MakeError(ErrorCode::kInvalidArgument,
                     "render: halflife_s: expected (0, 10] s, got " + std::to_string(o.halflife_s));
  if (!std::isfinite(o.fps) || o.fps < 0)
    return MakeError(ErrorCode::kInvalidArgument,
                     "render: fps: expected 0 (graph rate) or a positive frame rate, got " + std::to_string(o.fps));
  if (o.max_frames < -1)
    return MakeError(ErrorCode::kInvalidArgument,
                     "render: max_frames: expected -1 (all) or >= 0, got " + std::to_string(o.max_frames));
  return Status::Ok();
}

// Contact labels of the rendered frames, carried from the source clips.
Result<core::FootContacts> CarryContacts(const MotionDatabase& db, const core::FootJoints& feet,
                                         const std::vector<FrameOrigin>& origins) {
  std::vector<std::optional<core::FootContacts>> per_clip(db.num_clips());
  core::FootContacts out;
  out.num_frames = static_cast<int>(origins.size());
  for (auto& c : out.contact) c.assign(origins.size(), 0);
  for (size_t f = 0; f < origins.size(); ++f) {
    const FrameOrigin& o = origins[f];
    const bool use_b = o.clip_b >= 0 && o.weight_b >= 0.5;
    const int c = use_b ? o.clip_b : o.clip_a;
    const int frame = use_b ? o.frame_b : o.frame_a;
    if (!per_clip[c]) {
      Result<core::FootContacts> labels = core::DetectContacts(db.clips[c], feet);
      if (!labels.ok()) return labels.error();
      per_clip[c] = std::move(labels).value();
    }
    for (int k = 0; k < 2; ++k) out.contact[k][f] = per_clip[c]->contact[k][frame];
  }
  return out;
}

// The database can be rendered: a skeleton with a joint that has position channels,
// every clip in its channel layout.
Status CheckRenderable(const MotionDatabase& db) {
  if (!db.skeleton) return MakeError(ErrorCode::kFailedPrecondition, "render: graph database has no skeleton");
  const core::Skeleton& sk = *db.skeleton;
  if (core::CarrierJoint(sk) < 0)
    return MakeError(ErrorCode::kFailedPrecondition,
                     "render: skeleton with root '" + sk.joint(0).name +
                         "' has no joint with position channels; the character cannot be placed on the floor");
  for (const core::Motion& m : db.clips)
    if (!core::SameLayout(m.skeleton(), sk))
      return MakeError(ErrorCode::kFailedPrecondition,
                       "render: clip '" + m.name() + "' has a different channel layout than the database skeleton");
  return Status::Ok();
}

}  // namespace

Result<RenderedWalk> RenderStitched(const MotionGraph& graph, const Walk& walk, const RenderOptions& options) {
  MG_RETURN_IF_ERROR(CheckOptions(options));
  MG_RETURN_IF_ERROR(ValidateWalk(graph, walk));
  const MotionDatabase& db = graph.database();
  MG_RETURN_IF_ERROR(CheckRenderable(db));
  const core::Skeleton& sk = *db.skeleton;

  const int travel_joint = db.travel.joint >= 0 && db.travel.joint < sk.num_joints() ? db.travel.joint : 0;
  const TravelSampler sampler{ChainFk(sk, travel_joint), db.travel.forward_local};
  const PoseBlender blender(sk, travel_joint);

  std::vector<core::FloorTransform> transforms;
  const std::vector<FloorSample> targets = WalkFloorSamples(graph, walk, &transforms);
  int total = static_cast<int>(targets.size());
  if (options.max_frames >= 0 && options.max_frames < total) total = options.max_frames;

  RenderedWalk out;
  out.motion = core::Motion(db.skeleton, db.frame_time, 0);
  out.motion.Reserve(total);
  out.origins.reserve(total);
  core::Pose a, b, blended;
  int produced = 0;
  const bool inertialize = options.transitions == TransitionStyle::kInertialize;
  core::Inertializer inertializer(sk);
  auto emit = [&](const core::Pose& pose) {
    out.motion.AppendPose(inertialize ? inertializer.Apply(pose, options.halflife_s, db.frame_time) : pose);
  };
  auto cancelled = [&] { return options.cancel && options.cancel->load(std::memory_order_relaxed); };
  for (size_t n = 0; n < walk.edges.size() && produced < total; ++n) {
    if (cancelled()) return MakeError(ErrorCode::kCancelled, "render: cancelled");
    const Edge& e = graph.edge(walk.edges[n]);
    const core::FloorTransform& W = transforms[n];
    if (e.kind == EdgeKind::kClip) {
      const core::Motion& clip = db.clips[e.clip];
      for (int f = e.begin; f < e.end && produced < total; ++f, ++produced) {
        a = clip.GetPose(f);
        MG_RETURN_IF_ERROR(core::ApplyFloorTransform(a, sk, W));
        emit(a);
        out.origins.push_back(FrameOrigin{e.clip, f, -1, -1, 0.0});
      }
      continue;
    }
    const Transition& t = graph.transitions()[e.transition];
    const int k = t.window;  // this transition's blend frames (transition.h)
    const core::Motion& A = db.clips[t.from_clip];
    const core::Motion& B = db.clips[t.to_clip];
    const core::FloorTrajectory& fa = db.floor[t.from_clip];
    const core::FloorTrajectory& fb = db.floor[t.to_clip];
    if (inertialize) {
      // B's frames placed by W o align; A's would-be frame against B's first one.
      const core::FloorTransform WB = core::Compose(W, t.align);
      for (int p = 0; p < k && produced < total; ++p, ++produced) {
        const int ib = t.to_frame - k + 1 + p;
        b = B.GetPose(ib);
        MG_RETURN_IF_ERROR(core::ApplyFloorTransform(b, sk, WB));
        if (p == 0) {
          core::Pose sp = A.GetPose(std::max(0, t.from_frame - 1)), sn = A.GetPose(t.from_frame);
          core::Pose dp = B.GetPose(std::max(0, ib - 1));
          MG_RETURN_IF_ERROR(core::ApplyFloorTransform(sp, sk, W));
          MG_RETURN_IF_ERROR(core::ApplyFloorTransform(sn, sk, W));
          MG_RETURN_IF_ERROR(core::ApplyFloorTransform(dp, sk, WB));
          inertializer.Transition(sp, sn, dp, b, db.frame_time);
        }
        emit(b);
        out.origins.push_back(FrameOrigin{t.to_clip, ib, -1, -1, 0.0});
      }
      continue;
    }
    for (int p = 0; p < k && produced < total; ++p, ++produced) {
      const int ia = t.from_frame + p, ib = t.to_frame - k + 1 + p;
      // Step 1: each pose in its own floor frame (source-clip samples; the placement
      // W or W o align cancels out).
      a = A.GetPose(ia);
      b = B.GetPose(ib);
      MG_RETURN_IF_ERROR(core::ApplyFloorTransform(a, sk, core::Inverse(FrameOf(fa.position[ia], fa.heading[ia]))));
      MG_RETURN_IF_ERROR(core::ApplyFloorTransform(b, sk, core::Inverse(FrameOf(fb.position[ib], fb.heading[ib]))));
      // Step 2: Kovar's blend, weight alpha on A.
      const double weight_b = 1.0 - KovarAlpha(p, k);
      blender.Blend(a, b, weight_b, &blended);
      // Step 3: onto the walk's floor sample for this frame.
      const FloorSample own = sampler.Sample(blended, 0.0);
      const FloorSample& target = targets[produced];
      const core::FloorTransform place =
          core::Compose(FrameOf(target.position, target.heading), core::Inverse(FrameOf(own.position, own.heading)));
      MG_RETURN_IF_ERROR(core::ApplyFloorTransform(blended, sk, place));
      emit(blended);
      out.origins.push_back(FrameOrigin{t.from_clip, ia, t.to_clip, ib, weight_b});
    }
  }

  if (cancelled()) return MakeError(ErrorCode::kCancelled, "render: cancelled");
  return out;
}

Status ApplyFloorCorrections(const std::vector<core::FloorTransform>& corrections, core::Motion* motion) {
  const core::Skeleton& sk = motion->skeleton();
  const int nc = std::min(motion->num_frames(), static_cast<int>(corrections.size()));
  core::Pose a;
  for (int f = 0; f < nc; ++f) {
    a = motion->GetPose(f);
    MG_RETURN_IF_ERROR(core::ApplyFloorTransform(a, sk, corrections[f]));
    motion->SetPose(f, a);
  }
  return Status::Ok();
}

Status FinishRender(const MotionGraph& graph, const RenderOptions& options, RenderedWalk* rendered) {
  const MotionDatabase& db = graph.database();
  if (!db.skeleton) return MakeError(ErrorCode::kFailedPrecondition, "render: graph database has no skeleton");
  const core::Skeleton& sk = *db.skeleton;
  RenderedWalk& out = *rendered;
  auto cancelled = [&] { return options.cancel && options.cancel->load(std::memory_order_relaxed); };
  if (options.foot_cleanup && out.motion.num_frames() > 0) {
    Result<core::FootJoints> feet = core::DetectFootJoints(sk);
    if (feet.ok()) {
      Result<core::FootContacts> carried = CarryContacts(db, feet.value(), out.origins);
      if (!carried.ok()) return carried.error();
      out.contacts = std::move(carried).value();
      Result<FootCleanupReport> cleaned = CleanupFootSkate(&out.motion, feet.value(), out.contacts, options.cleanup);
      if (!cleaned.ok()) return cleaned.error();
      out.cleanup = cleaned.value();
    }
  }
  if (cancelled()) return MakeError(ErrorCode::kCancelled, "render: cancelled");
  if (options.fps > 0 && out.motion.num_frames() > 0 &&
      std::abs(options.fps * db.frame_time - 1.0) > 1e-9) {
    Result<core::Motion> resampled = core::Resample(out.motion, options.fps);
    if (!resampled.ok()) return resampled.error();
    out.motion = std::move(resampled).value();
  }
  out.motion.set_name("synthesized");
  return Status::Ok();
}

Result<RenderedWalk> RenderWalkDetailed(const MotionGraph& graph, const Walk& walk, const RenderOptions& options) {
  auto out = RenderStitched(graph, walk, options);
  if (!out.ok()) return out;
  if (options.corrections) MG_RETURN_IF_ERROR(ApplyFloorCorrections(*options.corrections, &out->motion));
  MG_RETURN_IF_ERROR(FinishRender(graph, options, &out.value()));
  return out;
}

Result<core::Motion> RenderWalk(const MotionGraph& graph, const Walk& walk, const RenderOptions& options) {
  Result<RenderedWalk> r = RenderWalkDetailed(graph, walk, options);
  if (!r.ok()) return r.error();
  return std::move(r.value().motion);
}

}  // namespace mg::graph
