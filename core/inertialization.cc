#include "core/inertialization.h"

#include <algorithm>
#include <cmath>

#include "core/rotation.h"

namespace mg::core {

void DecaySpring(Eigen::Vector3d* x, Eigen::Vector3d* v, double halflife_s, double dt) {
  const double y = 2.0 * std::log(2.0) / std::max(halflife_s, 1e-5);
  const Eigen::Vector3d j1 = *v + y * *x;
  const double e = std::exp(-y * dt);
  *x = e * (*x + j1 * dt);
  *v = e * (*v - j1 * (y * dt));
}

Inertializer::Inertializer(const Skeleton& sk)
    : rot_(sk.num_joints(), Eigen::Quaterniond::Identity()),
      ang_vel_(sk.num_joints(), Eigen::Vector3d::Zero()),
      pos_(sk.translated_joints().size(), Eigen::Vector3d::Zero()),
      vel_(sk.translated_joints().size(), Eigen::Vector3d::Zero()) {}

void Inertializer::Transition(const Pose& sp, const Pose& sn, const Pose& dp, const Pose& dn, double dt) {
  for (size_t j = 0; j < rot_.size(); ++j) {
    const Eigen::Vector3d w_src = LogQuat(sn.rotations[j] * sp.rotations[j].conjugate()) / dt;
    const Eigen::Vector3d w_dst = LogQuat(dn.rotations[j] * dp.rotations[j].conjugate()) / dt;
    Eigen::Quaterniond o = (rot_[j] * sn.rotations[j]) * dn.rotations[j].conjugate();
    if (o.w() < 0) o.coeffs() = -o.coeffs();
    rot_[j] = o.normalized();
    ang_vel_[j] = (ang_vel_[j] + w_src) - w_dst;
  }
  for (size_t s = 0; s < pos_.size(); ++s) {
    const Eigen::Vector3d v_src = (sn.translations[s] - sp.translations[s]) / dt;
    const Eigen::Vector3d v_dst = (dn.translations[s] - dp.translations[s]) / dt;
    pos_[s] = (pos_[s] + sn.translations[s]) - dn.translations[s];
    vel_[s] = (vel_[s] + v_src) - v_dst;
  }
}

Pose Inertializer::Apply(const Pose& pose, double halflife_s, double dt) {
  Pose out = pose;
  for (size_t j = 0; j < rot_.size(); ++j) {
    out.rotations[j] = (rot_[j] * pose.rotations[j]).normalized();
    Eigen::Vector3d x = LogQuat(rot_[j]);
    DecaySpring(&x, &ang_vel_[j], halflife_s, dt);
    rot_[j] = ExpQuat(x);
  }
  for (size_t s = 0; s < pos_.size(); ++s) {
    out.translations[s] = pose.translations[s] + pos_[s];
    DecaySpring(&pos_[s], &vel_[s], halflife_s, dt);
  }
  return out;
}

double Inertializer::max_rotation_offset() const {
  double m = 0;
  for (const auto& q : rot_) m = std::max(m, LogQuat(q).norm());
  return m;
}

double Inertializer::max_translation_offset() const {
  double m = 0;
  for (const auto& p : pos_) m = std::max(m, p.norm());
  return m;
}

}  // namespace mg::core
