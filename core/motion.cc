#include "core/motion.h"

#include <algorithm>

namespace mg::core {

Motion::Motion(SkeletonPtr skeleton, double frame_time_s, int num_frames)
    : skeleton_(std::move(skeleton)), frame_time_(frame_time_s), num_frames_(std::max(0, num_frames)) {
  rotations_.assign(static_cast<size_t>(num_frames_) * num_joints(), Eigen::Quaterniond::Identity());
  translations_.resize(static_cast<size_t>(num_frames_) * num_slots());
  const auto& tj = skeleton_->translated_joints();
  for (int f = 0; f < num_frames_; ++f)
    for (int s = 0; s < num_slots(); ++s) translation(f, s) = skeleton_->joint(tj[s]).offset;
}

bool Motion::ReplaceSkeleton(SkeletonPtr skeleton) {
  if (!skeleton || !skeleton_ || skeleton->num_joints() != skeleton_->num_joints() ||
      skeleton->translated_joints() != skeleton_->translated_joints())
    return false;
  skeleton_ = std::move(skeleton);
  return true;
}

Eigen::Vector3d Motion::LocalTranslation(int f, int j) const {
  int s = skeleton_->translation_slot(j);
  return s >= 0 ? translation(f, s) : skeleton_->joint(j).offset;
}

Pose Motion::GetPose(int f) const {
  Pose p;
  const int nj = num_joints(), ns = num_slots();
  p.rotations.assign(rotations_.begin() + static_cast<size_t>(f) * nj, rotations_.begin() + static_cast<size_t>(f + 1) * nj);
  p.translations.assign(translations_.begin() + static_cast<size_t>(f) * ns,
                        translations_.begin() + static_cast<size_t>(f + 1) * ns);
  return p;
}

void Motion::SetPose(int f, const Pose& p) {
  std::copy(p.rotations.begin(), p.rotations.end(), rotations_.begin() + static_cast<size_t>(f) * num_joints());
  std::copy(p.translations.begin(), p.translations.end(), translations_.begin() + static_cast<size_t>(f) * num_slots());
}

void Motion::AppendPose(const Pose& p) {
  rotations_.insert(rotations_.end(), p.rotations.begin(), p.rotations.end());
  translations_.insert(translations_.end(), p.translations.begin(), p.translations.end());
  ++num_frames_;
}

void Motion::Reserve(int frames) {
  rotations_.reserve(static_cast<size_t>(frames) * num_joints());
  translations_.reserve(static_cast<size_t>(frames) * num_slots());
}

Motion Motion::Slice(int begin, int end) && {
  begin = std::clamp(begin, 0, num_frames_);
  end = std::clamp(end, begin, num_frames_);
  const size_t nj = num_joints(), ns = num_slots();
  rotations_.erase(rotations_.begin() + end * nj, rotations_.end());
  rotations_.erase(rotations_.begin(), rotations_.begin() + begin * nj);
  translations_.erase(translations_.begin() + end * ns, translations_.end());
  translations_.erase(translations_.begin(), translations_.begin() + begin * ns);
  num_frames_ = end - begin;
  return std::move(*this);
}

Motion Motion::Slice(int begin, int end) const& {
  begin = std::clamp(begin, 0, num_frames_);
  end = std::clamp(end, begin, num_frames_);
  Motion m;
  m.skeleton_ = skeleton_;
  m.frame_time_ = frame_time_;
  m.num_frames_ = end - begin;
  m.name_ = name_;
  const size_t nj = num_joints(), ns = num_slots();
  m.rotations_.assign(rotations_.begin() + begin * nj, rotations_.begin() + end * nj);
  m.translations_.assign(translations_.begin() + begin * ns, translations_.begin() + end * ns);
  return m;
}

}  // namespace mg::core
