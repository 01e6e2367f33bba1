// PoseCloud: every frame of a MotionDatabase as a weighted cloud of global points,
// the input of the window distance (Kovar, Gleicher, Pighin 2002).
//
// Points. The global positions (forward kinematics, world = each clip's own frame,
// file units, Y up) of the joints and, by default, of the End Sites (head top, hand
// and toe tips: the extremities carry much of what a viewer sees). A point that
// coincides with its parent for every possible pose carries no information and
// would silently double the weight of that place, so it is left out: a non-root
// joint without position channels whose OFFSET is zero (CMU has ten of these:
// LHipJoint, LowerBack, Neck, ...), and End Sites with a zero offset.
//
// Weights. The skeleton as a stick figure of uniform density: every bone (rest
// pose, between a kept point and the nearest kept point above it) gives half its
// length to each of its two end points; weights are normalised to sum 1 per frame
// (so over a window of k frames each point-frame weighs w_p / k and the window's
// weights sum to 1). This does not depend on how finely a skeleton is cut into
// joints: 15 short finger joints weigh about what one hand-length bone does, and
// splitting a bone in two moves little weight. The window distance is then a
// weighted *mean* squared point distance, and sqrt(distance) /
// characteristic_length is an RMS point distance relative to the body size:
// unit-free and independent of the joint count. (A skeleton whose bones all have
// zero length gets uniform weights.)
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "core/motion.h"
#include "core/result.h"
#include "core/skeleton.h"
#include "graph/motion_database.h"

namespace mg::graph {

struct PoseCloudOptions {
  bool include_end_sites = true;
};

// Which points of a skeleton are used and their weights (see the file comment).
struct PointSet {
  std::vector<int> joint;          // joint of each point
  std::vector<uint8_t> end_site;   // 1 = the point is that joint's End Site
  std::vector<double> weight;      // per point, sum 1 (bone-length weights, see above)
  int size() const { return static_cast<int>(joint.size()); }
};
PointSet SelectPoints(const core::Skeleton& skeleton, const PoseCloudOptions& options = {});

struct PoseCloud {
  PointSet points;
  int num_frames = 0;                 // global frames (all clips)
  std::vector<double> positions;      // num_frames x num_points x 3 (x, y, z), clip world frame, file units
  std::vector<int> clip_offset;       // as MotionDatabase::clip_offset (size clips + 1)
  std::vector<int> frame_clip;        // clip of each global frame
  double characteristic_length = 1;   // Skeleton::CharacteristicLength(), file units

  int num_points() const { return points.size(); }
  int num_clips() const { return static_cast<int>(clip_offset.size()) - 1; }
  // Point p of global frame f: positions.data() + (f * num_points + p) * 3.
  const double* point(int f, int p) const {
    return positions.data() + (static_cast<size_t>(f) * num_points() + p) * 3;
  }
  // True when the k frames starting at global frame `start` lie inside one clip.
  bool WindowInside(int start, int k) const {
    if (start < 0 || k < 1 || start + k > num_frames) return false;
    return frame_clip[start] == frame_clip[start + k - 1];
  }
};

// The points of frame f of `m` (world = the motion's frame, file units): out[3 p
// .. 3 p + 2] = point p of `points` (a joint, or its End Site). pos / ori: m's
// core::GlobalPositions (and orientations). The skeleton must have the joints
// `points` was selected on (an End Site it lacks gives the joint itself).
void FramePoints(const core::Motion& m, const PointSet& points, const std::vector<Eigen::Vector3d>& pos,
                 const std::vector<Eigen::Quaterniond>& ori, int f, double* out);

// FK of every frame of every clip. Fails (kInvalidArgument) on an empty database
// or one that was not finalized (clip_offset missing).
Result<PoseCloud> BuildPoseCloud(const MotionDatabase& db, const PoseCloudOptions& options = {});

}  // namespace mg::graph
