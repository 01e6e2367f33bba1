// Test helpers: the same motion in other BVH layouts, made by hand (world positions
// unchanged): the world rotated (another up axis), a static root above the root, bones
// along each joint's local X. Plus a world-position comparison by joint name.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <vector>

#include "core/kinematics.h"
#include "core/motion.h"
#include "tests/core/test_fixtures.h"

namespace mg::test {

using core::GlobalPose;
using core::Joint;
using core::Motion;
using core::Skeleton;

// The same motion with the world rotated by `world` (premultiplied at the root).
inline Motion RotateWorld(const Motion& m, const Eigen::Quaterniond& world) {
  Motion out = m;
  for (int f = 0; f < m.num_frames(); ++f) {
    out.rotation(f, 0) = (world * m.rotation(f, 0)).normalized();
    out.translation(f, 0) = world * m.translation(f, 0);
  }
  return out;
}

// A static "ROOT" joint (no channels, at the origin) above the clip's root.
inline Motion WithStaticRoot(const Motion& m) {
  std::vector<Joint> joints;
  Joint root;
  root.name = "ROOT";
  joints.push_back(root);
  for (Joint j : m.skeleton().joints()) {
    j.parent = j.parent + 1;  // -1 -> 0
    joints.push_back(j);
  }
  auto sk = test::MakeSkeleton(joints);
  Motion out(sk, m.frame_time(), m.num_frames());
  for (int f = 0; f < m.num_frames(); ++f) {
    for (int j = 0; j < m.num_joints(); ++j) out.rotation(f, j + 1) = m.rotation(f, j);
    for (int s = 0; s < m.num_slots(); ++s) out.translation(f, s) = m.translation(f, s);
  }
  return out;
}

// Bones along each joint's local X: per joint a constant frame change C_j (turning +X
// onto its first child's bone), rotations R'_j = C_parent^-1 R_j C_j, offsets and End
// Sites re-expressed. World positions are unchanged; the all-zero pose is no longer a
// standing figure.
inline Motion BoneX(const Motion& m) {
  const Skeleton& sk = m.skeleton();
  const int n = sk.num_joints();
  std::vector<Eigen::Quaterniond> c(n, Eigen::Quaterniond::Identity());
  for (int j = 0; j < n; ++j) {
    Eigen::Vector3d bone = sk.joint(j).end_site.value_or(Eigen::Vector3d::Zero());
    if (!sk.children(j).empty()) bone = sk.joint(sk.children(j).front()).offset;
    if (bone.norm() > 1e-9) c[j] = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitX(), bone);
  }
  std::vector<Joint> joints = sk.joints();
  for (int j = 0; j < n; ++j) {
    const Eigen::Quaterniond cp = sk.parent(j) >= 0 ? c[sk.parent(j)] : Eigen::Quaterniond::Identity();
    joints[j].offset = cp.conjugate() * joints[j].offset;
    if (joints[j].end_site) joints[j].end_site = c[j].conjugate() * *joints[j].end_site;
  }
  auto bsk = test::MakeSkeleton(joints);
  Motion out(bsk, m.frame_time(), m.num_frames());
  for (int f = 0; f < m.num_frames(); ++f) {
    for (int j = 0; j < n; ++j) {
      const Eigen::Quaterniond cp = sk.parent(j) >= 0 ? c[sk.parent(j)] : Eigen::Quaterniond::Identity();
      out.rotation(f, j) = (cp.conjugate() * m.rotation(f, j) * c[j]).normalized();
    }
    for (int s = 0; s < m.num_slots(); ++s) out.translation(f, s) = m.translation(f, s);  // root: parent frame = world
  }
  return out;
}

// Largest distance between the joints of `a` (named as in b) and `b`, after mapping a's
// world by `a_to_b`.
inline double MaxJointDistance(const Motion& a, const Motion& b, const Eigen::Quaterniond& a_to_b = Eigen::Quaterniond::Identity()) {
  double worst = 0;
  for (int f = 0; f < std::min(a.num_frames(), b.num_frames()); ++f) {
    const GlobalPose pa = core::ForwardKinematics(a, f), pb = core::ForwardKinematics(b, f);
    for (int j = 0; j < b.num_joints(); ++j) {
      const int k = a.skeleton().Find(b.skeleton().joint(j).name);  // -1: a joint only b has (a static root)
      if (k >= 0) worst = std::max(worst, (a_to_b * pa.positions[k] - pb.positions[j]).norm());
    }
  }
  return worst;
}


}  // namespace mg::test
