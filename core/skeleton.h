// Skeleton: the joint hierarchy of a clip, shared (immutable) by every Motion that
// uses it. Joints are stored in topological order: parent(j) < j, root at 0.
//
// Frames and units: a joint's OFFSET is its rest translation expressed in the
// parent joint's frame, in the file's length units (CMU: ~0.0564 m, Daz: cm).
// Y is up. A joint's "default frame" is the parent frame translated by the
// offset (or by the joint's position channels, when it has them); the joint's
// local rotation is expressed in that default frame.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/result.h"

namespace mg::core {

enum class Channel : unsigned char { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };

const char* ChannelName(Channel c);                 // "Xposition", ...
bool IsRotation(Channel c);
int ChannelAxis(Channel c);                          // 0 = X, 1 = Y, 2 = Z

struct Joint {
  std::string name;
  int parent = -1;                                   // -1 only for the root (joint 0)
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // parent frame, file units
  std::vector<Channel> channels;                     // as listed in the file, 0..6 of them
  std::optional<Eigen::Vector3d> end_site;           // End Site offset in this joint's frame
};

class Skeleton {
 public:
  // Validates: at least one joint, joint 0 is the only root, parent(j) < j,
  // unique non-empty names, at most one of each channel per joint, finite offsets.
  static Result<Skeleton> Create(std::vector<Joint> joints);

  int num_joints() const { return static_cast<int>(joints_.size()); }
  const Joint& joint(int j) const { return joints_[j]; }
  const std::vector<Joint>& joints() const { return joints_; }
  int parent(int j) const { return joints_[j].parent; }
  const std::vector<int>& children(int j) const { return children_[j]; }
  int Find(std::string_view name) const;             // -1 when absent

  // Joints with at least one position channel, ascending; translation slot s
  // holds joint translated_joints()[s]. translation_slot(j) is -1 for the others.
  const std::vector<int>& translated_joints() const { return translated_; }
  int translation_slot(int j) const { return slot_[j]; }
  int num_channels() const { return num_channels_; }  // total channels per frame row

  // Rotation channel axes of joint j in listed order, e.g. "ZYX" ("" when none).
  std::string RotationOrder(int j) const;

  // Rest pose (all rotations identity, translations = offsets): global joint
  // positions, file units.
  std::vector<Eigen::Vector3d> RestPositions() const;
  // A length scale for unit-free thresholds: the largest extent of the rest
  // pose's bounding box (joints and End Sites), file units. A T-pose gives
  // about the body height (arm span ~ height). Never 0 (falls back to 1).
  double CharacteristicLength() const;

  // Same joints, names, parents and offsets (channel layouts may differ).
  bool SameTopology(const Skeleton& other, double offset_tolerance = 1e-6) const;

 private:
  std::vector<Joint> joints_;
  std::vector<std::vector<int>> children_;
  std::vector<int> translated_;
  std::vector<int> slot_;
  int num_channels_ = 0;
};

using SkeletonPtr = std::shared_ptr<const Skeleton>;

}  // namespace mg::core
