#include "core/rotation.h"

#include <algorithm>
#include <cctype>
#include <cmath>

namespace mg::core {
namespace {
constexpr double kPi = 3.14159265358979323846;

// +1 when (i, j, k) is a cyclic permutation of (0, 1, 2).
int Parity(int i, int j) { return ((j - i + 3) % 3) == 1 ? 1 : -1; }
}  // namespace

std::optional<EulerOrder> EulerOrder::Parse(std::string_view s) {
  if (s.size() != 3) return std::nullopt;
  EulerOrder o;
  for (int k = 0; k < 3; ++k) {
    char c = static_cast<char>(std::toupper(static_cast<unsigned char>(s[k])));
    if (c < 'X' || c > 'Z') return std::nullopt;
    o.axes[k] = c - 'X';
  }
  if (o.axes[0] == o.axes[1] || o.axes[1] == o.axes[2]) return std::nullopt;
  return o;
}

std::array<char, 4> EulerOrder::Name() const {
  return {static_cast<char>('X' + axes[0]), static_cast<char>('X' + axes[1]), static_cast<char>('X' + axes[2]), 0};
}

Eigen::Matrix3d AxisRotation(int axis, double angle) {
  return Eigen::AngleAxisd(angle, Eigen::Vector3d::Unit(axis)).toRotationMatrix();
}

Eigen::Matrix3d EulerToMatrix(const Eigen::Vector3d& a, const EulerOrder& o) {
  return AxisRotation(o.axes[0], a[0]) * AxisRotation(o.axes[1], a[1]) * AxisRotation(o.axes[2], a[2]);
}

Eigen::Quaterniond EulerToQuaternion(const Eigen::Vector3d& a, const EulerOrder& o) {
  Eigen::Quaterniond q = Eigen::AngleAxisd(a[0], Eigen::Vector3d::Unit(o.axes[0])) *
                         Eigen::AngleAxisd(a[1], Eigen::Vector3d::Unit(o.axes[1])) *
                         Eigen::AngleAxisd(a[2], Eigen::Vector3d::Unit(o.axes[2]));
  return q.normalized();
}

Eigen::Vector3d MatrixToEuler(const Eigen::Matrix3d& R, const EulerOrder& o) {
  const int i = o.axes[0], j = o.axes[1];
  const double eps = 1e-9;
  if (!o.proper()) {
    const int k = o.axes[2];
    const double s = Parity(i, j);
    const double sb = std::clamp(s * R(i, k), -1.0, 1.0);
    const double b = std::asin(sb);
    if (std::abs(sb) < 1.0 - eps) {
      return {std::atan2(-s * R(j, k), R(k, k)), b, std::atan2(-s * R(i, j), R(i, i))};
    }
    // Gimbal lock: R = R_i(a) R_j(b) with c = 0.
    return {std::atan2(s * R(k, j), R(j, j)), b, 0.0};
  }
  // Proper Euler (i, j, i): k is the remaining axis.
  const int k = 3 - i - j;
  const double s = Parity(i, j);
  const double cb = std::clamp(R(i, i), -1.0, 1.0);
  const double b = std::acos(cb);
  if (std::abs(cb) < 1.0 - eps) {
    return {std::atan2(R(j, i), -s * R(k, i)), b, std::atan2(R(i, j), s * R(i, k))};
  }
  // b = 0 or pi: R = R_i(a) R_j(b), c = 0.
  return {std::atan2(-s * R(j, k), R(j, j)), b, 0.0};
}

double WrapAngle(double a) {
  a = std::fmod(a + kPi, 2 * kPi);
  if (a <= 0) a += 2 * kPi;
  return a - kPi;
}

Eigen::Vector3d MatrixToEulerNear(const Eigen::Matrix3d& R, const EulerOrder& o, const Eigen::Vector3d& prev) {
  Eigen::Vector3d e1 = MatrixToEuler(R, o);
  // The other solution: (a + pi, pi - b, c + pi) for Tait-Bryan, (a + pi, -b, c + pi) for proper.
  Eigen::Vector3d e2 = o.proper() ? Eigen::Vector3d(e1[0] + kPi, -e1[1], e1[2] + kPi)
                                  : Eigen::Vector3d(e1[0] + kPi, kPi - e1[1], e1[2] + kPi);
  auto unwrap = [&](Eigen::Vector3d e) {
    for (int k = 0; k < 3; ++k) e[k] = prev[k] + WrapAngle(e[k] - prev[k]);
    return e;
  };
  e1 = unwrap(e1);
  e2 = unwrap(e2);
  return (e1 - prev).squaredNorm() <= (e2 - prev).squaredNorm() ? e1 : e2;
}

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

Eigen::Matrix3d ExpMap(const Eigen::Vector3d& v) {
  const double theta = v.norm();
  const Eigen::Matrix3d K = Skew(v);
  if (theta < 1e-8) return Eigen::Matrix3d::Identity() + K + 0.5 * K * K;  // Taylor, exact to O(theta^3)
  return Eigen::Matrix3d::Identity() + (std::sin(theta) / theta) * K +
         ((1 - std::cos(theta)) / (theta * theta)) * K * K;
}

Eigen::Vector3d LogMap(const Eigen::Matrix3d& R) {
  // Modern Robotics algorithm 3.2.3.3, with the branches chosen by precision
  // rather than exact equality: tr R = 3 -> 0; tr R = -1 (theta = pi) -> axis from
  // the symmetric part (eqs. 3.63-3.65, the best-conditioned column); otherwise
  // theta from atan2 of the antisymmetric and symmetric parts (no acos precision loss).
  const Eigen::Vector3d w(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));  // 2 sin(theta) axis
  const double sin_t = 0.5 * w.norm();
  const double cos_t = std::clamp(0.5 * (R.trace() - 1.0), -1.0, 1.0);
  const double theta = std::atan2(sin_t, cos_t);
  if (theta < 1e-7) return 0.5 * w;  // first order: R ~ I + [v]
  if (theta < kPi - 1e-4) return (theta / (2.0 * sin_t)) * w;
  // Near pi: (R + R^T)/2 = cos(theta) I + (1 - cos(theta)) u u^T.
  int c = 0;
  R.diagonal().maxCoeff(&c);
  Eigen::Vector3d u = (0.5 * (R + R.transpose())).col(c);
  u[c] -= cos_t;
  u.normalize();
  if (u.dot(w) < 0) u = -u;  // sign from the antisymmetric part (irrelevant exactly at pi)
  return theta * u;
}

Eigen::Quaterniond ExpQuat(const Eigen::Vector3d& v) {
  const double theta = v.norm();
  if (theta < 1e-8) return Eigen::Quaterniond(1.0, 0.5 * v.x(), 0.5 * v.y(), 0.5 * v.z()).normalized();
  const Eigen::Vector3d a = v / theta;
  const double s = std::sin(0.5 * theta);
  return Eigen::Quaterniond(std::cos(0.5 * theta), s * a.x(), s * a.y(), s * a.z());
}

Eigen::Vector3d LogQuat(const Eigen::Quaterniond& qin) {
  Eigen::Quaterniond q = qin.normalized();
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // q and -q: same rotation, pick theta in [0, pi]
  const Eigen::Vector3d v = q.vec();
  const double s = v.norm();
  if (s < 1e-12) return 2.0 * v;
  const double theta = 2.0 * std::atan2(s, q.w());
  return (theta / s) * v;
}

Eigen::Quaterniond Slerp(const Eigen::Quaterniond& a, const Eigen::Quaterniond& bin, double t) {
  Eigen::Quaterniond b = bin;
  double d = a.dot(b);
  if (d < 0) {  // shortest arc
    b.coeffs() = -b.coeffs();
    d = -d;
  }
  if (d > 0.9995) {
    Eigen::Quaterniond r;
    r.coeffs() = (1 - t) * a.coeffs() + t * b.coeffs();
    return r.normalized();
  }
  const double phi = std::acos(std::clamp(d, -1.0, 1.0));
  const double s = std::sin(phi);
  Eigen::Quaterniond r;
  r.coeffs() = (std::sin((1 - t) * phi) / s) * a.coeffs() + (std::sin(t * phi) / s) * b.coeffs();
  return r.normalized();
}

Eigen::Matrix3d SlerpMatrix(const Eigen::Matrix3d& R1, const Eigen::Matrix3d& R2, double t) {
  return R1 * ExpMap(t * LogMap(R1.transpose() * R2));
}

double AngleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  const double d = std::min(1.0, std::abs(a.normalized().dot(b.normalized())));
  return 2.0 * std::acos(d);
}

Eigen::Quaterniond YawRotation(double yaw) { return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY())); }

std::optional<double> YawOf(const Eigen::Quaterniond& q, const Eigen::Vector3d& forward) {
  const Eigen::Vector3d f = q * forward;
  if (std::hypot(f.x(), f.z()) < 1e-9) return std::nullopt;
  return std::atan2(f.x(), f.z());
}

}  // namespace mg::core
