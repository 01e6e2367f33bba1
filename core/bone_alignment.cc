#include "core/bone_alignment.h"

#include <Eigen/SVD>

namespace mg::core {

Eigen::Quaterniond AlignBones(const std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>& a_to_b, double tiny) {
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  bool differ = false;
  std::pair<Eigen::Vector3d, Eigen::Vector3d> longest{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  for (const auto& [a, b] : a_to_b) {
    if (a.norm() <= tiny || b.norm() <= tiny) continue;
    const Eigen::Vector3d au = a.normalized(), bu = b.normalized();
    differ = differ || (au - bu).norm() > 1e-9;
    h += a.norm() * au * bu.transpose();
    if (a.norm() > longest.first.norm()) longest = {a, b};
  }
  if (!differ) return Eigen::Quaterniond::Identity();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sv = svd.singularValues();
  if (sv(1) > 1e-6 * sv(0)) {
    Eigen::Matrix3d fix = Eigen::Matrix3d::Identity();
    fix(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
    return Eigen::Quaterniond(Eigen::Matrix3d(svd.matrixV() * fix * svd.matrixU().transpose())).normalized();
  }
  return Eigen::Quaterniond::FromTwoVectors(longest.first, longest.second).normalized();
}

}  // namespace mg::core
