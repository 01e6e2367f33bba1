// Shared fixtures of the core tests: small skeletons, random rotations and poses, pose
// comparison. Header-only; everything lives in mg::test. Units are whatever the skeleton
// says (these toy skeletons use unit-ish bone lengths), angles in radians.
//
// The random helpers draw from the caller's engine in a fixed order, so a test that seeds
// its engine gets the same inputs on every run.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <memory>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "core/motion.h"
#include "core/rotation.h"
#include "core/skeleton.h"

namespace mg::test {

// A joint with the rotation channels named by `rotation` in that order ("ZYX" =
// Zrotation Yrotation Xrotation; "" = none), preceded by Xposition Yposition Zposition
// when `translated`.
inline core::Joint TestJoint(const std::string& name, int parent, const Eigen::Vector3d& offset,
                             bool translated = false, std::string_view rotation = "ZYX") {
  core::Joint j;
  j.name = name;
  j.parent = parent;
  j.offset = offset;
  if (translated) j.channels = {core::Channel::kXposition, core::Channel::kYposition, core::Channel::kZposition};
  for (char a : rotation) j.channels.push_back(static_cast<core::Channel>(3 + (a - 'X')));  // kXrotation + axis
  return j;
}

// Skeleton::Create; an invalid skeleton fails the current test and gives nullptr.
inline core::SkeletonPtr MakeSkeleton(std::vector<core::Joint> joints) {
  auto s = core::Skeleton::Create(std::move(joints));
  EXPECT_TRUE(s.ok()) << s.error().message;
  return s.ok() ? std::make_shared<const core::Skeleton>(std::move(s).value()) : nullptr;
}

// root (translated) - spine (0, 1, 0); root - leg (0.2, -1, 0) - shin (0, -1, 0). ZYX.
inline core::SkeletonPtr FourJointSkeleton() {
  return MakeSkeleton({TestJoint("root", -1, {0, 0, 0}, true), TestJoint("spine", 0, {0, 1, 0}),
                       TestJoint("leg", 0, {0.2, -1, 0}), TestJoint("shin", 2, {0, -1, 0})});
}

// root (translated) - spine (0, 1, 0) - head (0, 1, 0); root - leg (0.2, -1, 0) - shin
// (0, -1, 0), the shin with position channels too when `translated_shin`. ZYX.
inline core::SkeletonPtr FiveJointSkeleton(bool translated_shin = false) {
  return MakeSkeleton({TestJoint("root", -1, {0, 0, 0}, true), TestJoint("spine", 0, {0, 1, 0}),
                       TestJoint("head", 1, {0, 1, 0}), TestJoint("leg", 0, {0.2, -1, 0}),
                       TestJoint("shin", 3, {0, -1, 0}, translated_shin)});
}

// A random unit vector (normalised standard normal 3-vector: uniform on the sphere).
inline Eigen::Vector3d RandomUnit(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector3d v(n(rng), n(rng), n(rng));
  return v.normalized();
}

// A uniformly random rotation (normalised standard normal 4-vector).
inline Eigen::Quaterniond RandomRotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  return q.normalized();
}

// A pose of `sk` with uniformly random rotations and standard normal translations.
inline core::Pose RandomPose(const core::Skeleton& sk, std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  core::Pose p;
  for (int j = 0; j < sk.num_joints(); ++j)
    p.rotations.push_back(Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized());
  for (size_t s = 0; s < sk.translated_joints().size(); ++s) p.translations.emplace_back(n(rng), n(rng), n(rng));
  return p;
}

// Largest difference between two poses of one skeleton: the larger of the largest joint
// rotation angle between them (radians) and the largest translation distance (file units).
inline double PoseDiff(const core::Pose& a, const core::Pose& b) {
  double d = 0;
  for (size_t j = 0; j < a.rotations.size(); ++j) d = std::max(d, core::AngleBetween(a.rotations[j], b.rotations[j]));
  for (size_t s = 0; s < a.translations.size(); ++s) d = std::max(d, (a.translations[s] - b.translations[s]).norm());
  return d;
}

}  // namespace mg::test
