#include "graph/pose_cloud.h"

#include <string>

#include "core/kinematics.h"

namespace mg::graph {

PointSet SelectPoints(const core::Skeleton& skeleton, const PoseCloudOptions& options) {
  PointSet set;
  // "Zero" relative to the body: offsets written as -0.0000 or 1e-15 count as zero.
  const double eps = 1e-6 * skeleton.CharacteristicLength();
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    const core::Joint& joint = skeleton.joint(j);
    const bool coincides = j > 0 && skeleton.translation_slot(j) < 0 && joint.offset.norm() <= eps;
    if (!coincides) {
      set.joint.push_back(j);
      set.end_site.push_back(0);
    }
    if (options.include_end_sites && joint.end_site && joint.end_site->norm() > eps) {
      set.joint.push_back(j);
      set.end_site.push_back(1);
    }
  }
  if (set.joint.empty()) {  // a single root joint without anything else: keep it
    set.joint.push_back(0);
    set.end_site.push_back(0);
  }
  set.weight.assign(set.joint.size(), 1.0 / static_cast<double>(set.joint.size()));
  return set;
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
    const int nj = m.num_joints();
    for (int f = 0; f < m.num_frames(); ++f) {
      const int g = db.clip_offset[c] + f;
      cloud.frame_clip[g] = c;
      double* out = cloud.positions.data() + static_cast<size_t>(g) * np * 3;
      for (int p = 0; p < np; ++p) {
        const int j = cloud.points.joint[p];
        const size_t idx = static_cast<size_t>(f) * nj + j;
        Eigen::Vector3d x = pos[idx];
        if (cloud.points.end_site[p]) x += orientations[idx] * *m.skeleton().joint(j).end_site;
        out[3 * p + 0] = x.x();
        out[3 * p + 1] = x.y();
        out[3 * p + 2] = x.z();
      }
    }
  }
  return cloud;
}

}  // namespace mg::graph
