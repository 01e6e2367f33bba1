// Forward kinematics. Global = the clip's world frame (file units, Y up).
//   orientation(j) = orientation(parent) * local_rotation(j)
//   position(j)    = position(parent) + orientation(parent) * local_translation(j)
// with local_translation = position channels or OFFSET (see motion.h).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "core/motion.h"

namespace mg::core {

struct GlobalPose {
  std::vector<Eigen::Vector3d> positions;       // per joint, world, file units
  std::vector<Eigen::Quaterniond> orientations; // per joint, world
};

// One frame from raw local data: local_rotations[num_joints] (each joint's default
// frame), local_translations[num_slots] (Skeleton::translated_joints' slots, parent
// frame, file units). Writes num_joints world positions and orientations; neither
// output may be null.
void ForwardKinematics(const Skeleton& skeleton, const Eigen::Quaterniond* local_rotations,
                       const Eigen::Vector3d* local_translations, Eigen::Vector3d* positions_out,
                       Eigen::Quaterniond* orientations_out);
GlobalPose ForwardKinematics(const Skeleton& skeleton, const Pose& pose);
GlobalPose ForwardKinematics(const Motion& motion, int frame);

// Every frame's world joint positions, positions[f * num_joints + j]; the world
// orientations, same indexing, into *orientations when it is not null.
std::vector<Eigen::Vector3d> GlobalPositions(const Motion& motion,
                                             std::vector<Eigen::Quaterniond>* orientations = nullptr);

// World position of joint j's End Site, from the frame's global pose; a joint without
// an End Site gives its own position.
Eigen::Vector3d EndSitePosition(const Skeleton& skeleton, int j, const GlobalPose& pose);

}  // namespace mg::core
