// Motion: a clip as flat contiguous frame data (frames x joints), sharing an
// immutable Skeleton.
//
// Per frame f and joint j: the local rotation of j relative to its default frame
// (see skeleton.h), a unit quaternion. Per frame f and translation slot s (one
// per joint with position channels, Skeleton::translated_joints()): the joint's
// local translation in its parent's frame, file units. It *replaces* the joint's
// OFFSET on the axes that have a position channel (how Blender reads the root;
// three.js BVHLoader adds OFFSET instead, which is why the writer puts 0 in
// OFFSET on those axes); joints without position channels use their OFFSET.
//
// Time: frame f is at f * frame_time() seconds; duration() = (n - 1) * frame_time().
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "core/skeleton.h"

namespace mg::core {

// One frame's local data, same layout as one row of a Motion.
struct Pose {
  std::vector<Eigen::Quaterniond> rotations;     // one per joint, local (default frame)
  std::vector<Eigen::Vector3d> translations;     // one per translation slot, parent frame, file units
};

class Motion {
 public:
  Motion() = default;
  // All rotations identity, translations equal to the joints' offsets.
  Motion(SkeletonPtr skeleton, double frame_time_s, int num_frames);

  const Skeleton& skeleton() const { return *skeleton_; }
  const SkeletonPtr& skeleton_ptr() const { return skeleton_; }
  int num_frames() const { return num_frames_; }
  int num_joints() const { return skeleton_ ? skeleton_->num_joints() : 0; }
  int num_slots() const { return skeleton_ ? static_cast<int>(skeleton_->translated_joints().size()) : 0; }
  double frame_time() const { return frame_time_; }   // seconds per frame
  double fps() const { return 1.0 / frame_time_; }
  double duration() const { return num_frames_ > 0 ? (num_frames_ - 1) * frame_time_ : 0.0; }
  void set_frame_time(double seconds) { frame_time_ = seconds; }

  Eigen::Quaterniond& rotation(int f, int j) { return rotations_[static_cast<size_t>(f) * num_joints() + j]; }
  const Eigen::Quaterniond& rotation(int f, int j) const {
    return rotations_[static_cast<size_t>(f) * num_joints() + j];
  }
  Eigen::Vector3d& translation(int f, int slot) { return translations_[static_cast<size_t>(f) * num_slots() + slot]; }
  const Eigen::Vector3d& translation(int f, int slot) const {
    return translations_[static_cast<size_t>(f) * num_slots() + slot];
  }
  // Local translation of joint j at frame f: its position channels, else its offset.
  Eigen::Vector3d LocalTranslation(int f, int j) const;

  // Contiguous rows: frame f's rotations start at rotations_data() + f * num_joints().
  const Eigen::Quaterniond* rotations_data() const { return rotations_.data(); }
  const Eigen::Vector3d* translations_data() const { return translations_.data(); }

  Pose GetPose(int f) const;
  void SetPose(int f, const Pose& pose);   // pose must have this skeleton's sizes
  void AppendPose(const Pose& pose);
  void Reserve(int frames);

  // The same frame data on another skeleton with the same joints and translation slots
  // (e.g. the same skeleton carrying BodyFacts). Returns false, changing nothing, when
  // the joint count or the translated joints differ.
  bool ReplaceSkeleton(SkeletonPtr skeleton);

  // Frames [begin, end) as a new clip sharing the skeleton. Clamped to the clip.
  Motion Slice(int begin, int end) const&;
  // The same from a clip no longer needed: its frames are cut in place (no copy).
  Motion Slice(int begin, int end) &&;

  // Name of the clip (file stem), used in reports and errors.
  const std::string& name() const { return name_; }
  void set_name(std::string n) { name_ = std::move(n); }

 private:
  SkeletonPtr skeleton_;
  double frame_time_ = 1.0 / 30.0;
  int num_frames_ = 0;
  std::vector<Eigen::Quaterniond> rotations_;   // num_frames x num_joints
  std::vector<Eigen::Vector3d> translations_;   // num_frames x num_slots
  std::string name_;
};

}  // namespace mg::core
