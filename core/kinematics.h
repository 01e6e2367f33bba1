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

// One frame from raw local data (rotations: num_joints, translations: num_slots).
void ForwardKinematics(const Skeleton& skeleton, const Eigen::Quaterniond* local_rotations,
                       const Eigen::Vector3d* local_translations, Eigen::Vector3d* positions_out,
                       Eigen::Quaterniond* orientations_out);
GlobalPose ForwardKinematics(const Skeleton& skeleton, const Pose& pose);
GlobalPose ForwardKinematics(const Motion& motion, int frame);

// Whole clip, batched: positions[f * num_joints + j]. Orientations optional.
std::vector<Eigen::Vector3d> GlobalPositions(const Motion& motion,
                                             std::vector<Eigen::Quaterniond>* orientations = nullptr);

// World position of joint j's End Site (if it has one) given the joint's global pose.
Eigen::Vector3d EndSitePosition(const Skeleton& skeleton, int j, const GlobalPose& pose);

}  // namespace mg::core
