#include "core/kinematics.h"

namespace mg::core {

void ForwardKinematics(const Skeleton& sk, const Eigen::Quaterniond* rot, const Eigen::Vector3d* trans,
                       Eigen::Vector3d* pos, Eigen::Quaterniond* ori) {
  const int n = sk.num_joints();
  for (int j = 0; j < n; ++j) {
    const int s = sk.translation_slot(j);
    const Eigen::Vector3d& t = s >= 0 ? trans[s] : sk.joint(j).offset;
    const int p = sk.parent(j);
    if (p < 0) {
      ori[j] = rot[j];
      pos[j] = t;
    } else {
      ori[j] = ori[p] * rot[j];
      pos[j] = pos[p] + ori[p] * t;
    }
  }
}

GlobalPose ForwardKinematics(const Skeleton& sk, const Pose& pose) {
  GlobalPose g;
  g.positions.resize(sk.num_joints());
  g.orientations.resize(sk.num_joints());
  ForwardKinematics(sk, pose.rotations.data(), pose.translations.data(), g.positions.data(), g.orientations.data());
  return g;
}

GlobalPose ForwardKinematics(const Motion& m, int f) {
  GlobalPose g;
  g.positions.resize(m.num_joints());
  g.orientations.resize(m.num_joints());
  ForwardKinematics(m.skeleton(), m.rotations_data() + static_cast<size_t>(f) * m.num_joints(),
                    m.translations_data() + static_cast<size_t>(f) * m.num_slots(), g.positions.data(),
                    g.orientations.data());
  return g;
}

std::vector<Eigen::Vector3d> GlobalPositions(const Motion& m, std::vector<Eigen::Quaterniond>* orientations) {
  const size_t nj = m.num_joints(), ns = m.num_slots();
  std::vector<Eigen::Vector3d> pos(static_cast<size_t>(m.num_frames()) * nj);
  std::vector<Eigen::Quaterniond> local_ori;
  std::vector<Eigen::Quaterniond>* ori = orientations ? orientations : &local_ori;
  ori->resize(pos.size());
  for (int f = 0; f < m.num_frames(); ++f)
    ForwardKinematics(m.skeleton(), m.rotations_data() + f * nj, m.translations_data() + f * ns, pos.data() + f * nj,
                      ori->data() + f * nj);
  return pos;
}

Eigen::Vector3d EndSitePosition(const Skeleton& sk, int j, const GlobalPose& pose) {
  const auto& es = sk.joint(j).end_site;
  return es ? Eigen::Vector3d(pose.positions[j] + pose.orientations[j] * *es) : pose.positions[j];
}

}  // namespace mg::core
