#include "graph/pose_match.h"

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "core/kinematics.h"
#include "graph/pose_cloud.h"

namespace mg::graph {
namespace {

// Points of frame f of m (world = the motion's frame, file units).
void FramePoints(const core::Motion& m, const PointSet& ps, const std::vector<Eigen::Vector3d>& pos,
                 const std::vector<Eigen::Quaterniond>& ori, int f, std::vector<Eigen::Vector3d>* out) {
  const int nj = m.num_joints();
  out->resize(ps.size());
  for (int p = 0; p < ps.size(); ++p) {
    const int j = ps.joint[p];
    const size_t idx = static_cast<size_t>(f) * nj + j;
    Eigen::Vector3d x = pos[idx];
    if (ps.end_site[p] && m.skeleton().joint(j).end_site) x += ori[idx] * *m.skeleton().joint(j).end_site;
    (*out)[p] = x;
  }
}

// The closed form of window_distance.h for one frame: D between point sets a, b.
double AlignedDistanceSq(const PointSet& ps, const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  double ax = 0, az = 0, bx = 0, bz = 0;
  for (int p = 0; p < ps.size(); ++p) {
    ax += ps.weight[p] * a[p].x();
    az += ps.weight[p] * a[p].z();
    bx += ps.weight[p] * b[p].x();
    bz += ps.weight[p] * b[p].z();
  }
  double H = 0, H2 = 0, A = 0, B = 0, Y = 0;
  for (int p = 0; p < ps.size(); ++p) {
    const double w = ps.weight[p];
    const double x1 = a[p].x() - ax, z1 = a[p].z() - az, x2 = b[p].x() - bx, z2 = b[p].z() - bz;
    H += w * (x1 * x1 + z1 * z1);
    H2 += w * (x2 * x2 + z2 * z2);
    A += w * (x1 * x2 + z1 * z2);
    B += w * (x1 * z2 - z1 * x2);
    const double dy = a[p].y() - b[p].y();
    Y += w * dy * dy;
  }
  return std::max(0.0, H + H2 - 2 * std::sqrt(A * A + B * B) + Y);
}

}  // namespace

Status CheckPose(const MotionGraph& graph, const core::Motion& pose, int pose_frame) {
  const MotionDatabase& db = graph.database();
  if (!db.skeleton) return MakeError(ErrorCode::kFailedPrecondition, "pose: the graph has no skeleton");
  const core::Skeleton& sk = *db.skeleton;
  if (pose.num_frames() == 0 || pose.num_joints() == 0) return MakeError(ErrorCode::kInvalidArgument, "pose: no frames");
  if (pose_frame < 0 || pose_frame >= pose.num_frames())
    return MakeError(ErrorCode::kInvalidArgument, "pose: frame " + std::to_string(pose_frame) + " outside the pose's motion (0.." +
                                                      std::to_string(pose.num_frames() - 1) + ")");
  const core::Skeleton& ps = pose.skeleton();
  if (ps.num_joints() != sk.num_joints())
    return MakeError(ErrorCode::kInvalidArgument, "pose: the skeleton has " + std::to_string(ps.num_joints()) +
                                                      " joints, the graph's has " + std::to_string(sk.num_joints()));
  for (int j = 0; j < sk.num_joints(); ++j) {
    if (ps.joint(j).name != sk.joint(j).name)
      return MakeError(ErrorCode::kInvalidArgument, "pose: joint " + std::to_string(j) + " is '" + ps.joint(j).name +
                                                        "', the graph's skeleton has '" + sk.joint(j).name + "'");
    if (ps.parent(j) != sk.parent(j))
      return MakeError(ErrorCode::kInvalidArgument, "pose: joint '" + ps.joint(j).name + "' has another parent than in the graph's skeleton");
  }
  return Status::Ok();
}

Result<PoseMatch> NearestKeptFrame(const MotionGraph& graph, const core::Motion& pose, int pose_frame) {
  MG_RETURN_IF_ERROR(CheckPose(graph, pose, pose_frame));
  const MotionDatabase& db = graph.database();
  const core::Skeleton& sk = *db.skeleton;
  const PointSet points = SelectPoints(sk);
  std::vector<Eigen::Quaterniond> ori;
  std::vector<Eigen::Vector3d> query, cand;
  {
    const std::vector<Eigen::Vector3d> pos = core::GlobalPositions(pose, &ori);
    FramePoints(pose, points, pos, ori, pose_frame, &query);
  }
  PoseMatch best;
  double best_d = std::numeric_limits<double>::infinity();
  for (int c = 0; c < db.num_clips(); ++c) {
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
      FramePoints(m, points, pos, ori, f, &cand);
      const double d = AlignedDistanceSq(points, query, cand);
      if (d < best_d) {
        best_d = d;
        best = {c, f, 0.0};
      }
    }
  }
  if (best.clip < 0) return MakeError(ErrorCode::kUnsatisfiable, "pose: the graph keeps no frame");
  best.cost = std::sqrt(best_d) / sk.CharacteristicLength();
  return best;
}

}  // namespace mg::graph
