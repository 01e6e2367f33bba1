// The graph frame nearest a given pose, for pose constraints given as a pose
// rather than a clip frame ("pass through the frame nearest to a given pose").
//
// The pose is frame `pose_frame` of a motion on the graph skeleton's topology:
// the same joints, names and parents in the same order (offsets may differ:
// another actor). Every frame the graph keeps (the frames of its clip edges) is
// compared with it by the transitions' aligned point-cloud distance with one
// frame (window_distance.h with k = 1; points and weights from the graph's
// skeleton, pose_cloud.h), so where the pose stands and which way it faces do
// not matter:
//   D = min over theta, tx, tz of sum_p w_p |p - T(q)|^2   (file units^2),
//   cost = sqrt(D) / CharacteristicLength()                 (unit-free RMS).
// Ties go to the lower (clip, frame).
#pragma once

#include <atomic>

#include "core/motion.h"
#include "core/result.h"
#include "graph/motion_graph.h"

namespace mg::graph {

struct PoseMatch {
  int clip = -1;    // database clip index
  int frame = -1;   // frame of that clip (graph frame rate)
  double cost = 0;  // sqrt(D) / body length
};

// Errors (kInvalidArgument): an empty motion, pose_frame outside it, a skeleton
// whose joints differ from the graph's ("joint 3 is 'LeftUpLeg', expected
// 'LHipJoint'"); kUnsatisfiable when the graph keeps no frame; kCancelled
// ("cancelled") once *cancel is true (may be null; polled before each clip
// and every 256 compared frames, so a stop is seen within a few milliseconds
// whatever the database's size). Messages name no field: the caller puts its own
// in front (synthesis: "constraints.poses[i].bvh: ...").
Result<PoseMatch> NearestKeptFrame(const MotionGraph& graph, const core::Motion& pose, int pose_frame,
                                   const std::atomic<bool>* cancel = nullptr);
// The input checks of NearestKeptFrame alone (same errors), cheap.
Status CheckPose(const MotionGraph& graph, const core::Motion& pose, int pose_frame);

}  // namespace mg::graph
