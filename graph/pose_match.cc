#include "graph/pose_match.h"

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "core/kinematics.h"
#include "core/source_layout.h"
#include "graph/build_stages.h"
#include "graph/pose_cloud.h"
#include "graph/window_distance.h"

namespace mg::graph {

Status CheckPose(const MotionGraph& graph, const core::Motion& pose, int pose_frame) {
  const MotionDatabase& db = graph.database();
  if (!db.skeleton) return MakeError(ErrorCode::kFailedPrecondition, "the graph has no skeleton");
  // Poses come in the layout of the graph's source files.
  const bool source_layout = db.layout.source && !db.layout.identity;
  const core::Skeleton& sk = source_layout ? *db.layout.source : *db.skeleton;
  if (pose.num_frames() == 0 || pose.num_joints() == 0) return MakeError(ErrorCode::kInvalidArgument, "no frames");
  if (pose_frame < 0 || pose_frame >= pose.num_frames())
    return MakeError(ErrorCode::kInvalidArgument, "frame " + std::to_string(pose_frame) + " outside the pose's motion (0.." +
                                                      std::to_string(pose.num_frames() - 1) + ")");
  const core::Skeleton& ps = pose.skeleton();
  if (ps.num_joints() != sk.num_joints())
    return MakeError(ErrorCode::kInvalidArgument, "the skeleton has " + std::to_string(ps.num_joints()) +
                                                      " joints, the graph's has " + std::to_string(sk.num_joints()));
  for (int j = 0; j < sk.num_joints(); ++j) {
    if (ps.joint(j).name != sk.joint(j).name)
      return MakeError(ErrorCode::kInvalidArgument, "joint " + std::to_string(j) + " is '" + ps.joint(j).name +
                                                        "', the graph's skeleton has '" + sk.joint(j).name + "'");
    if (ps.parent(j) != sk.parent(j))
      return MakeError(ErrorCode::kInvalidArgument, "joint '" + ps.joint(j).name + "' has another parent than in the graph's skeleton");
  }
  return Status::Ok();
}

Result<PoseMatch> NearestKeptFrame(const MotionGraph& graph, const core::Motion& source_pose, int source_frame,
                                   const std::atomic<bool>* cancel) {
  MG_RETURN_IF_ERROR(CheckPose(graph, source_pose, source_frame));
  const auto cancelled = [cancel] { return cancel && cancel->load(std::memory_order_relaxed); };
  const Error cancelled_error = MakeError(ErrorCode::kCancelled, "cancelled");
  const MotionDatabase& db = graph.database();
  const core::Skeleton& sk = *db.skeleton;
  // The pose in the graph's canonical form (core/source_layout.h).
  core::Motion canonical;
  const core::Motion* posep = &source_pose;
  int pose_frame = source_frame;
  if (db.layout.source && !db.layout.identity) {
    auto c = core::ToCanonicalWithLayout(source_pose.Slice(source_frame, source_frame + 1), db.layout, db.skeleton);
    if (!c.ok()) return MakeError(ErrorCode::kInvalidArgument, c.error().message);
    canonical = std::move(c).value();
    posep = &canonical;
    pose_frame = 0;
  }
  // Another actor of the graph's rig: retargeted as the build retargets its clips.
  if (posep->skeleton_ptr() != db.skeleton) {
    canonical = RetargetOnto(posep->Slice(pose_frame, pose_frame + 1), db.skeleton);
    posep = &canonical;
    pose_frame = 0;
  }
  const core::Motion& pose = *posep;
  const PointSet points = SelectPoints(sk);
  std::vector<Eigen::Quaterniond> ori;
  std::vector<double> query(3 * static_cast<size_t>(points.size())), cand(query.size());
  {
    const std::vector<Eigen::Vector3d> pos = core::GlobalPositions(pose, &ori);
    FramePoints(pose, points, pos, ori, pose_frame, query.data());
  }
  PoseMatch best;
  double best_d = std::numeric_limits<double>::infinity();
  int compared = 0;
  for (int c = 0; c < db.num_clips(); ++c) {
    if (cancelled()) return cancelled_error;
    // Frames of this clip on clip edges (the frames a walk can pass through).
    std::vector<uint8_t> kept(db.clips[c].num_frames(), 0);
    bool any = false;
    for (int e = 0; e < graph.num_edges(); ++e) {
      const Edge& ed = graph.edge(e);
      if (ed.kind != EdgeKind::kClip || ed.clip != c) continue;
      for (int f = ed.begin; f < ed.end && f < static_cast<int>(kept.size()); ++f) kept[f] = any = 1;
    }
    if (!any) continue;
    const core::Motion& m = db.clips[c];
    const std::vector<Eigen::Vector3d> pos = core::GlobalPositions(m, &ori);
    for (int f = 0; f < m.num_frames(); ++f) {
      if (!kept[f]) continue;
      if (++compared % 256 == 0 && cancelled()) return cancelled_error;
      FramePoints(m, points, pos, ori, f, cand.data());
      const double d = ClosedFormWindowDistance(query.data(), cand.data(), points.weight, 1);
      if (d < best_d) {
        best_d = d;
        best = {c, f, 0.0};
      }
    }
  }
  if (best.clip < 0) return MakeError(ErrorCode::kUnsatisfiable, "the graph keeps no frame");
  best.cost = std::sqrt(best_d) / sk.CharacteristicLength();
  return best;
}

}  // namespace mg::graph
