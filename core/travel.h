// Where a character is on the floor and which way it faces, for clips that share
// one skeleton. Motion graphs align clips on the floor (2-D: x, z and a yaw), so
// every graph stage needs one agreed "position" joint and "forward" axis.
//
// Frames: world = the clip's frame (file units, Y up, floor = XZ plane). A heading
// is the yaw of a horizontal forward vector f: atan2(f.x, f.z), radians; heading 0
// faces +Z, positive headings turn towards +X (core::YawRotation convention).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/motion.h"

namespace mg::core {

struct TravelFrame {
  int joint = 0;                               // joint whose floor projection is "the character's position"
  Eigen::Vector3d forward_local{0, 0, 1};      // that joint's local axis pointing where the character faces
};

// When the first clip's skeleton carries BodyFacts (read from the frames,
// core/body_analysis.h), their travel joint and forward axis. Otherwise:
// Over clips sharing one skeleton (clips whose joint count differs from the first
// clip's are ignored; null pointers are skipped):
// - joint: among the trunk joints (those whose subtree holds at least half of all
//   joints: the root, a moving hips under a static root, the lower spine...), the
//   shallowest one whose horizontal (XZ) path length summed over all clips is at
//   least half of the largest trunk path length. A static ROOT with a moving
//   child hips gives the hips. The trunk restriction keeps waving hands of an
//   in-place clip from being taken for the body.
// - forward_local: the normalised speed-weighted mean over frames of
//   R_world(joint)^-1 * horizontal velocity (most mocap travels forward). When the
//   clips barely move (summed travel below a quarter of the skeleton's
//   CharacteristicLength(), or the velocities cancel out), the rest pose decides:
//   the horizontal direction from the root to the centroid of the lowest rest
//   points (toes stick out forward), else +Z.
// No clips (or an empty skeleton) gives the default {0, +Z}.
TravelFrame EstimateTravelFrame(const std::vector<const Motion*>& clips);

struct FloorTrajectory {
  std::vector<Eigen::Vector2d> position;  // per frame (x, z), world, file units
  std::vector<double> heading;            // per frame, radians, yaw of the world forward vector = atan2(fx, fz), unwrapped (continuous)
};

// Per frame: the travel joint's world position projected on the floor and the
// heading of R_world(joint) * forward_local. When that vector is vertical the
// previous frame's heading is kept (0 on frame 0). Headings are unwrapped: each
// differs from the previous one by at most pi. A travel.joint outside the
// skeleton falls back to joint 0.
FloorTrajectory ComputeFloorTrajectory(const Motion& motion, const TravelFrame& travel);

// Summary numbers of a trajectory, file units / radians.
struct TravelStats {
  double path_length = 0;      // sum of per-frame floor displacements, file units
  double net_distance = 0;     // |position(last) - position(first)|, file units
  double heading_change = 0;   // heading(last) - heading(first), radians, unwrapped (any sign, may pass 2 pi)
};
TravelStats SummarizeTrajectory(const FloorTrajectory& trajectory);

}  // namespace mg::core
