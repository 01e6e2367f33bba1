// The rotation that makes one set of bones point where another set does.
//
// Used wherever the same motion is moved onto joint frames that differ by a constant
// rotation per joint: retargeting onto another actor's skeleton (graph/build_stages.cc
// JointAlignment) and left-right mirroring (core/mirror.h). Vectors are bone offsets
// (a joint's child OFFSETs and End Site), all in the joint's own frame; units cancel.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <utility>
#include <vector>

namespace mg::core {

// R with R * a ~ b for every pair (a, b): Kabsch on the unit directions, weighted by
// |a|, when the bones span more than a line; the smallest rotation taking the longest a
// onto its b when they lie on one line. Pairs where either vector is shorter than
// `tiny` are skipped. The identity when no pair is left or every pair already points
// the same way (within 1e-9 in direction), so agreeing frames stay bit-exact.
Eigen::Quaterniond AlignBones(const std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>& a_to_b, double tiny);

}  // namespace mg::core
