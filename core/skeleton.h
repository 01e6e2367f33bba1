// Skeleton: the joint hierarchy of a clip, shared (immutable) by every Motion that
// uses it. Joints are stored in topological order: parent(j) < j, root at 0.
//
// Frames and units: a joint's OFFSET is its rest translation expressed in the
// parent joint's frame, in the file's length units (CMU: ~0.0564 m, Daz: cm).
// Inside the graph pipeline Y is up (clips are canonicalized on load,
// core/source_layout.h); a skeleton as read from a file may have any up axis.
// A joint's "default frame" is the parent frame translated by the offset (or by the
// joint's position channels, when it has them); the joint's local rotation is
// expressed in that default frame.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/foot.h"
#include "core/result.h"

namespace mg::core {

struct SourceLayout;  // core/source_layout.h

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

// Facts about the body read from the animated frames (core/body_analysis.h), carried
// by the skeleton so that every stage (hygiene, contacts, distances, search, cleanup,
// reports) agrees on them. A skeleton nobody measured has none, and the rest-pose
// fallbacks apply (CharacteristicLength, DetectFootJoints).
struct BodyFacts {
  // Standing height, file units: median over frames of the vertical extent of the
  // moving joints and their End Sites. The "body length" (bl) every unit-free
  // threshold and figure is relative to.
  double body_length = 0;
  // Estimated file units per metre (core/body_analysis.h says how): the leg bones over
  // kNominalLegChainM when feet are found, else body_length / kNominalBodyLengthM.
  double units_per_metre = 0;
  // The source file's up axis as detected or stated: "+Y", "+Z", "-X", ...
  std::string up_axis = "+Y";
  // The joint that carries the travel (0 on a canonical skeleton) and its local axis
  // pointing where the character faces.
  int travel_joint = 0;
  Eigen::Vector3d forward_local{0, 0, 1};
  // Feet with feet[0] = left, feet[1] = right; absent when no pair of legs was found.
  std::optional<FootJoints> feet;
  // On a canonical skeleton (core/source_layout.h): how to go back to the layout of the
  // file the clip came from. Null elsewhere.
  std::shared_ptr<const SourceLayout> source_layout;
};

// Nominal body length in metres, used only to report units per metre when no feet
// are found: the median vertical extent of a mocap skeleton's joints and End Sites
// while it moves, for an adult of about 1.70 m (shorter than the stature: why, and what
// it gives on the shared sets, in docs/core.md, "Nominal body length").
inline constexpr double kNominalBodyLengthM = 1.50;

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
  // A length scale for unit-free thresholds, file units: the measured body length
  // (BodyFacts::body_length) when the skeleton carries facts; otherwise the largest
  // extent of the rest pose's bounding box (joints and End Sites; a T-pose gives
  // about the body height). Never 0 (falls back to 1).
  double CharacteristicLength() const;

  // Facts read from the frames, or null (see BodyFacts).
  const BodyFacts* body() const { return body_.get(); }
  // The same skeleton carrying `facts` (replacing any it had).
  Skeleton WithBody(BodyFacts facts) const;

  // Same joints, names, parents and offsets (channel layouts may differ).
  bool SameTopology(const Skeleton& other, double offset_tolerance = 1e-6) const;

 private:
  std::vector<Joint> joints_;
  std::vector<std::vector<int>> children_;
  std::vector<int> translated_;
  std::vector<int> slot_;
  int num_channels_ = 0;
  std::shared_ptr<const BodyFacts> body_;
};

using SkeletonPtr = std::shared_ptr<const Skeleton>;

}  // namespace mg::core
