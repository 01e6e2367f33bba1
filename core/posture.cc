#include "core/posture.h"

#include <cassert>
#include <string>

#include "core/rotation.h"

namespace mg::core {
namespace {

Eigen::Quaterniond ScaleRotation(double c, const Eigen::Quaterniond& q) { return ExpQuat(c * LogQuat(q)); }

Error LayoutError(const char* what, const Motion& a, const Motion& b) {
  return MakeError(ErrorCode::kInvalidArgument,
                   std::string(what) + ": clips '" + a.name() + "' and '" + b.name() +
                       "' have different skeleton layouts (joints " + std::to_string(a.num_joints()) + " vs " +
                       std::to_string(b.num_joints()) + ", translation slots " + std::to_string(a.num_slots()) +
                       " vs " + std::to_string(b.num_slots()) + ")");
}

}  // namespace

bool SameLayout(const Skeleton& a, const Skeleton& b) {
  if (&a == &b) return true;
  if (a.num_joints() != b.num_joints() || a.translated_joints() != b.translated_joints()) return false;
  for (int j = 0; j < a.num_joints(); ++j)
    if (a.parent(j) != b.parent(j)) return false;
  return true;
}

PoseDelta IdentityDelta(int num_joints, int num_slots) {
  PoseDelta d;
  d.translations.assign(num_slots, Eigen::Vector3d::Zero());
  d.rotations.assign(num_joints, Eigen::Quaterniond::Identity());
  return d;
}

PoseDelta IdentityDelta(const Skeleton& skeleton) {
  return IdentityDelta(skeleton.num_joints(), static_cast<int>(skeleton.translated_joints().size()));
}

void Add(const Pose& o, const PoseDelta& d, Pose* out) {
  assert(o.rotations.size() == d.rotations.size() && o.translations.size() == d.translations.size());
  out->rotations.resize(o.rotations.size());
  out->translations.resize(o.translations.size());
  for (size_t j = 0; j < o.rotations.size(); ++j) out->rotations[j] = (o.rotations[j] * d.rotations[j]).normalized();
  for (size_t s = 0; s < o.translations.size(); ++s) out->translations[s] = o.translations[s] + d.translations[s];
}

Pose Add(const Pose& o, const PoseDelta& d) {
  Pose out;
  Add(o, d, &out);
  return out;
}

void Subtract(const Pose& o2, const Pose& o1, PoseDelta* out) {
  assert(o1.rotations.size() == o2.rotations.size() && o1.translations.size() == o2.translations.size());
  out->rotations.resize(o1.rotations.size());
  out->translations.resize(o1.translations.size());
  for (size_t j = 0; j < o1.rotations.size(); ++j)
    out->rotations[j] = (o1.rotations[j].conjugate() * o2.rotations[j]).normalized();
  for (size_t s = 0; s < o1.translations.size(); ++s) out->translations[s] = o2.translations[s] - o1.translations[s];
}

PoseDelta Subtract(const Pose& o2, const Pose& o1) {
  PoseDelta d;
  Subtract(o2, o1, &d);
  return d;
}

PoseDelta Scale(double c, const PoseDelta& d) {
  PoseDelta out;
  out.translations.resize(d.translations.size());
  out.rotations.resize(d.rotations.size());
  for (size_t s = 0; s < d.translations.size(); ++s) out.translations[s] = c * d.translations[s];
  for (size_t j = 0; j < d.rotations.size(); ++j) out.rotations[j] = ScaleRotation(c, d.rotations[j]);
  return out;
}

PoseDelta Compose(const PoseDelta& d1, const PoseDelta& d2) {
  assert(d1.rotations.size() == d2.rotations.size() && d1.translations.size() == d2.translations.size());
  PoseDelta out;
  out.translations.resize(d1.translations.size());
  out.rotations.resize(d1.rotations.size());
  for (size_t s = 0; s < d1.translations.size(); ++s) out.translations[s] = d1.translations[s] + d2.translations[s];
  for (size_t j = 0; j < d1.rotations.size(); ++j) out.rotations[j] = (d1.rotations[j] * d2.rotations[j]).normalized();
  return out;
}

PoseDeltaLog LogDelta(const PoseDelta& d) {
  PoseDeltaLog out;
  out.translations = d.translations;
  out.rotvecs.resize(d.rotations.size());
  for (size_t j = 0; j < d.rotations.size(); ++j) out.rotvecs[j] = LogQuat(d.rotations[j]);
  return out;
}

void AddScaled(const PoseDeltaLog& d, double c, Eigen::Quaterniond* rotations, Eigen::Vector3d* translations) {
  if (c == 0.0) return;  // exact identity, and the common case outside a transition
  for (size_t j = 0; j < d.rotvecs.size(); ++j) rotations[j] = (rotations[j] * ExpQuat(c * d.rotvecs[j])).normalized();
  for (size_t s = 0; s < d.translations.size(); ++s) translations[s] += c * d.translations[s];
}

void AddScaled(const PoseDeltaLog& d, double c, Motion* motion, int f) {
  assert(static_cast<int>(d.rotvecs.size()) == motion->num_joints());
  assert(static_cast<int>(d.translations.size()) == motion->num_slots());
  if (c == 0.0) return;
  for (int j = 0; j < motion->num_joints(); ++j)
    motion->rotation(f, j) = (motion->rotation(f, j) * ExpQuat(c * d.rotvecs[j])).normalized();
  for (int s = 0; s < motion->num_slots(); ++s) motion->translation(f, s) += c * d.translations[s];
}

void SubtractFrames(const Motion& m2, int f2, const Motion& m1, int f1, PoseDelta* out) {
  assert(m1.num_joints() == m2.num_joints() && m1.num_slots() == m2.num_slots());
  out->rotations.resize(m1.num_joints());
  out->translations.resize(m1.num_slots());
  for (int j = 0; j < m1.num_joints(); ++j)
    out->rotations[j] = (m1.rotation(f1, j).conjugate() * m2.rotation(f2, j)).normalized();
  for (int s = 0; s < m1.num_slots(); ++s) out->translations[s] = m2.translation(f2, s) - m1.translation(f1, s);
}

MotionDelta::MotionDelta(int num_frames, int num_joints, int num_slots)
    : num_frames_(num_frames), num_joints_(num_joints), num_slots_(num_slots) {
  rotations_.assign(static_cast<size_t>(num_frames) * num_joints, Eigen::Quaterniond::Identity());
  translations_.assign(static_cast<size_t>(num_frames) * num_slots, Eigen::Vector3d::Zero());
}

PoseDelta MotionDelta::Frame(int f) const {
  PoseDelta d;
  d.rotations.assign(rotations_.begin() + static_cast<size_t>(f) * num_joints_,
                     rotations_.begin() + static_cast<size_t>(f + 1) * num_joints_);
  d.translations.assign(translations_.begin() + static_cast<size_t>(f) * num_slots_,
                        translations_.begin() + static_cast<size_t>(f + 1) * num_slots_);
  return d;
}

Result<MotionDelta> Subtract(const Motion& m2, const Motion& m1) {
  if (m1.num_joints() == 0 || m2.num_joints() == 0)
    return MakeError(ErrorCode::kInvalidArgument, "motion difference: a clip has no skeleton");
  if (!SameLayout(m1.skeleton(), m2.skeleton())) return LayoutError("motion difference", m2, m1);
  if (m1.num_frames() != m2.num_frames())
    return MakeError(ErrorCode::kInvalidArgument, "motion difference: expected equal frame counts, got " +
                                                      std::to_string(m2.num_frames()) + " and " +
                                                      std::to_string(m1.num_frames()));
  MotionDelta d(m1.num_frames(), m1.num_joints(), m1.num_slots());
  for (int f = 0; f < m1.num_frames(); ++f) {
    for (int j = 0; j < m1.num_joints(); ++j)
      d.rotation(f, j) = (m1.rotation(f, j).conjugate() * m2.rotation(f, j)).normalized();
    for (int s = 0; s < m1.num_slots(); ++s) d.translation(f, s) = m2.translation(f, s) - m1.translation(f, s);
  }
  return d;
}

Result<Motion> Add(const Motion& m, const MotionDelta& d) {
  if (m.num_joints() != d.num_joints() || m.num_slots() != d.num_slots())
    return MakeError(ErrorCode::kInvalidArgument,
                     "motion add: expected a difference with " + std::to_string(m.num_joints()) + " joints and " +
                         std::to_string(m.num_slots()) + " slots, got " + std::to_string(d.num_joints()) + " and " +
                         std::to_string(d.num_slots()));
  if (m.num_frames() != d.num_frames())
    return MakeError(ErrorCode::kInvalidArgument, "motion add: expected equal frame counts, got " +
                                                      std::to_string(m.num_frames()) + " and " +
                                                      std::to_string(d.num_frames()));
  Motion out = m;
  for (int f = 0; f < m.num_frames(); ++f) {
    for (int j = 0; j < m.num_joints(); ++j) out.rotation(f, j) = (m.rotation(f, j) * d.rotation(f, j)).normalized();
    for (int s = 0; s < m.num_slots(); ++s) out.translation(f, s) = m.translation(f, s) + d.translation(f, s);
  }
  return out;
}

MotionDelta Scale(double c, const MotionDelta& d) {
  MotionDelta out(d.num_frames(), d.num_joints(), d.num_slots());
  for (int f = 0; f < d.num_frames(); ++f) {
    for (int j = 0; j < d.num_joints(); ++j) out.rotation(f, j) = ScaleRotation(c, d.rotation(f, j));
    for (int s = 0; s < d.num_slots(); ++s) out.translation(f, s) = c * d.translation(f, s);
  }
  return out;
}

}  // namespace mg::core
