#include "graph/pose_cloud.h"

#include <string>

#include "core/kinematics.h"

namespace mg::graph {

PointSet SelectPoints(const core::Skeleton& skeleton, const PoseCloudOptions& options) {
  PointSet set;
  // "Zero" relative to the body: offsets written as -0.0000 or 1e-15 count as zero.
  const double eps = 1e-6 * skeleton.CharacteristicLength();
  const int nj = skeleton.num_joints();
  std::vector<int> joint_point(nj, -1);  // point index of a kept joint
  std::vector<int> anchor(nj, -1);       // nearest kept joint point at or above j
  std::vector<double> bone(nj, 0.0);     // rest length from anchor(parent) down to j
  std::vector<double> mass;
  for (int j = 0; j < nj; ++j) {
    const core::Joint& joint = skeleton.joint(j);
    const int parent = skeleton.parent(j);
    const bool coincides = j > 0 && skeleton.translation_slot(j) < 0 && joint.offset.norm() <= eps;
    // Length of the (possibly multi-joint, zero-length-padded) bone from the parent's
    // anchor point to j.
    const double length = parent < 0 ? 0.0 : bone[parent] * (joint_point[parent] < 0 ? 1.0 : 0.0) + joint.offset.norm();
    if (!coincides) {
      joint_point[j] = set.size();
      set.joint.push_back(j);
      set.end_site.push_back(0);
      mass.push_back(0.0);
      if (parent >= 0 && anchor[parent] >= 0) {  // a bone from the anchor to this point
        mass[anchor[parent]] += 0.5 * length;
        mass.back() += 0.5 * length;
      }
      anchor[j] = joint_point[j];
      bone[j] = 0.0;
    } else {
      anchor[j] = parent >= 0 ? anchor[parent] : -1;
      bone[j] = length;
    }
    if (options.include_end_sites && joint.end_site && joint.end_site->norm() > eps) {
      const double l = (joint_point[j] < 0 ? bone[j] : 0.0) + joint.end_site->norm();
      set.joint.push_back(j);
      set.end_site.push_back(1);
      mass.push_back(0.5 * l);
      if (anchor[j] >= 0) mass[anchor[j]] += 0.5 * l;
    }
  }
  if (set.joint.empty()) {  // not even a root point (cannot happen: joint 0 is always kept)
    set.joint.push_back(0);
    set.end_site.push_back(0);
    mass.push_back(0.0);
  }
  double total = 0;
  for (double m : mass) total += m;
  set.weight.resize(mass.size());
  for (size_t p = 0; p < mass.size(); ++p)
    set.weight[p] = total > 0 ? mass[p] / total : 1.0 / static_cast<double>(mass.size());
  return set;
}

void FramePoints(const core::Motion& m, const PointSet& points, const std::vector<Eigen::Vector3d>& pos,
                 const std::vector<Eigen::Quaterniond>& ori, int f, double* out) {
  const int nj = m.num_joints();
  for (int p = 0; p < points.size(); ++p) {
    const int j = points.joint[p];
    const size_t idx = static_cast<size_t>(f) * nj + j;
    Eigen::Vector3d x = pos[idx];
    if (points.end_site[p] && m.skeleton().joint(j).end_site) x += ori[idx] * *m.skeleton().joint(j).end_site;
    out[3 * p + 0] = x.x();
    out[3 * p + 1] = x.y();
    out[3 * p + 2] = x.z();
  }
}

Result<PoseCloud> BuildPoseCloud(const MotionDatabase& db, const PoseCloudOptions& options) {
  if (db.clips.empty() || !db.skeleton)
    return MakeError(ErrorCode::kInvalidArgument, "pose cloud: the database has no clips");
  if (db.clip_offset.size() != db.clips.size() + 1)
    return MakeError(ErrorCode::kFailedPrecondition,
                     "pose cloud: the database is not finalized (call MotionDatabase::Finalize first)");
  PoseCloud cloud;
  cloud.points = SelectPoints(*db.skeleton, options);
  cloud.num_frames = db.num_frames();
  cloud.clip_offset = db.clip_offset;
  cloud.characteristic_length = db.skeleton->CharacteristicLength();
  const int np = cloud.num_points();
  cloud.positions.resize(static_cast<size_t>(cloud.num_frames) * np * 3);
  cloud.frame_clip.resize(cloud.num_frames);
  std::vector<Eigen::Quaterniond> orientations;
  for (int c = 0; c < db.num_clips(); ++c) {
    const core::Motion& m = db.clips[c];
    if (m.num_joints() != db.skeleton->num_joints())
      return MakeError(ErrorCode::kInvalidArgument, "pose cloud: clip '" + m.name() + "' has " +
                                                        std::to_string(m.num_joints()) + " joints, expected " +
                                                        std::to_string(db.skeleton->num_joints()));
    const std::vector<Eigen::Vector3d> pos = core::GlobalPositions(m, &orientations);
    for (int f = 0; f < m.num_frames(); ++f) {
      const int g = db.clip_offset[c] + f;
      cloud.frame_clip[g] = c;
      FramePoints(m, cloud.points, pos, orientations, f, cloud.positions.data() + static_cast<size_t>(g) * np * 3);
    }
  }
  return cloud;
}

}  // namespace mg::graph
