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

namespace {
// Below this |cos b| (Tait-Bryan) or |sin b| (proper) the matrix is treated as exactly
// gimbal-locked: only a +- c is defined and the caller chooses c. Above it the
// general branch stays accurate because c is solved from R_i(a)^T R (see below),
// which absorbs any error in the ill-conditioned a.
constexpr double kLockEps = 1e-14;

// The first angle given the third one, for a locked matrix (or any matrix):
// N = R * R_third(c)^T = R_i(a) R_j(b) and column j of R_i(a) R_j(b) is R_i(a) e_j.
double FirstAngleGivenThird(const Eigen::Matrix3d& R, const EulerOrder& o, double c) {
  const int i = o.axes[0], j = o.axes[1], k = 3 - i - j;
  const double s = Parity(i, j);
  const Eigen::Vector3d col = R * AxisRotation(o.axes[2], c).transpose().col(j);
  return std::atan2(s * col[k], col[j]);
}

bool Locked(const Eigen::Matrix3d& R, const EulerOrder& o) {
  const int i = o.axes[0], j = o.axes[1], k = 3 - i - j;
  // Tait-Bryan: |cos b| = |(R(i,i), R(i,j))|; proper: |sin b| = |(R(i,j), R(i,k))|.
  return o.proper() ? std::hypot(R(i, j), R(i, k)) < kLockEps : std::hypot(R(i, i), R(i, j)) < kLockEps;
}
}  // namespace

Eigen::Vector3d MatrixToEuler(const Eigen::Matrix3d& R, const EulerOrder& o) {
  const int i = o.axes[0], j = o.axes[1], k = 3 - i - j;
  const double s = Parity(i, j);
  // b from atan2 of two exact entries (no asin/acos precision loss near the lock).
  const double b = o.proper() ? std::atan2(std::hypot(R(i, j), R(i, k)), R(i, i))
                              : std::atan2(s * R(i, k), std::hypot(R(i, i), R(i, j)));
  if (Locked(R, o)) return {FirstAngleGivenThird(R, o, 0.0), b, 0.0};
  // a from the column that does not depend on c, then c from M = R_i(a)^T R, whose
  // row j is row j of R_third(c) (R_j(b) fixes axis j) whatever the precision of a.
  const double a = o.proper() ? std::atan2(R(j, i), -s * R(k, i)) : std::atan2(-s * R(j, k), R(k, k));
  const Eigen::RowVector3d mj = AxisRotation(i, a).col(j).transpose() * R;  // row j of R_i(a)^T R
  const double c = o.proper() ? std::atan2(-s * mj[k], mj[j]) : std::atan2(s * mj[i], mj[j]);
  return {a, b, c};
}

double WrapAngle(double a) {
  a = std::fmod(a + kPi, 2 * kPi);
  if (a <= 0) a += 2 * kPi;
  return a - kPi;
}

Eigen::Vector3d MatrixToEulerNear(const Eigen::Matrix3d& R, const EulerOrder& o, const Eigen::Vector3d& prev) {
  Eigen::Vector3d e1 = MatrixToEuler(R, o);
  // At an exact lock only a +- c is defined: keep c where it was and solve a.
  if (Locked(R, o)) e1 = {FirstAngleGivenThird(R, o, prev[2]), e1[1], prev[2]};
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
  if (a.dot(b) < 0) b.coeffs() = -b.coeffs();  // shortest arc
  // Arc angle on the unit 3-sphere from atan2 (acos of the dot loses ~1e-8 rad near 0).
  const double phi = 2.0 * std::atan2((a.coeffs() - b.coeffs()).norm(), (a.coeffs() + b.coeffs()).norm());
  Eigen::Quaterniond r;
  if (phi < 1e-9) {  // nlerp is exact to O(phi^3) here and avoids 0/0
    r.coeffs() = (1 - t) * a.coeffs() + t * b.coeffs();
    return r.normalized();
  }
  const double s = std::sin(phi);
  r.coeffs() = (std::sin((1 - t) * phi) / s) * a.coeffs() + (std::sin(t * phi) / s) * b.coeffs();
  return r.normalized();
}

Eigen::Matrix3d SlerpMatrix(const Eigen::Matrix3d& R1, const Eigen::Matrix3d& R2, double t) {
  return R1 * ExpMap(t * LogMap(R1.transpose() * R2));
}

double AngleBetween(const Eigen::Quaterniond& ain, const Eigen::Quaterniond& bin) {
  const Eigen::Vector4d a = ain.coeffs().normalized();
  Eigen::Vector4d b = bin.coeffs().normalized();
  if (a.dot(b) < 0) b = -b;
  // Rotation angle = 2 * (angle between the unit 4-vectors) = 4 * atan2(|a-b|, |a+b|):
  // accurate for tiny angles too (2 acos(dot) is off by ~3e-8 rad there).
  return 4.0 * std::atan2((a - b).norm(), (a + b).norm());
}

Eigen::Quaterniond YawRotation(double yaw) { return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY())); }

std::optional<double> YawOf(const Eigen::Quaterniond& q, const Eigen::Vector3d& forward) {
  const Eigen::Vector3d f = q * forward;
  if (std::hypot(f.x(), f.z()) < 1e-9) return std::nullopt;
  return std::atan2(f.x(), f.z());
}

}  // namespace mg::core
