// Rotations (Eigen, double precision). Conventions:
// - Matrices act on column vectors: v_parent = R * v_child.
// - Euler angles are intrinsic, composed in the listed (BVH channel) order:
//   order "ZYX" with angles (a, b, c) means R = Rz(a) * Ry(b) * Rx(c).
//   All 12 orders are supported: 6 Tait-Bryan (XYZ ...) and 6 proper (XYX ...).
// - Angles in radians unless a name says _deg.
// - Rotation vector v = theta * axis (axis unit, theta in [0, pi]); Exp maps it
//   to a rotation, Log back (the lecture's algorithm, robust at theta = 0 and pi).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <optional>
#include <string_view>

namespace mg::core {

// Three axes (0 = X, 1 = Y, 2 = Z), no axis twice in a row.
struct EulerOrder {
  std::array<int, 3> axes{2, 1, 0};
  static std::optional<EulerOrder> Parse(std::string_view s);  // "ZYX", "xyx", ...
  std::array<char, 4> Name() const;                              // NUL-terminated "ZYX"
  bool proper() const { return axes[0] == axes[2]; }
};

Eigen::Matrix3d AxisRotation(int axis, double angle);
Eigen::Matrix3d EulerToMatrix(const Eigen::Vector3d& angles, const EulerOrder& order);
Eigen::Quaterniond EulerToQuaternion(const Eigen::Vector3d& angles, const EulerOrder& order);
// Middle angle in [-pi/2, pi/2] (Tait-Bryan) or [0, pi] (proper); others in (-pi, pi].
// At gimbal lock the third angle is set to 0.
Eigen::Vector3d MatrixToEuler(const Eigen::Matrix3d& R, const EulerOrder& order);
// The Euler solution (of the two equivalent ones, plus 2*pi multiples) nearest to
// `previous`, so that angle curves written to files stay continuous.
Eigen::Vector3d MatrixToEulerNear(const Eigen::Matrix3d& R, const EulerOrder& order, const Eigen::Vector3d& previous);

// Exp: rotation vector -> rotation (Rodrigues). Log: rotation -> rotation vector,
// |result| in [0, pi]. For theta = pi either of +-axis is valid.
Eigen::Matrix3d ExpMap(const Eigen::Vector3d& rotvec);
Eigen::Vector3d LogMap(const Eigen::Matrix3d& R);
Eigen::Quaterniond ExpQuat(const Eigen::Vector3d& rotvec);
Eigen::Vector3d LogQuat(const Eigen::Quaterniond& q);       // q and -q give the same rotation vector

Eigen::Matrix3d Skew(const Eigen::Vector3d& v);              // [v]x, Skew(a) * b = a x b

// Shortest-arc spherical interpolation; t = 0 gives a, t = 1 gives b (or -b).
// Falls back to normalised lerp when a and b are nearly equal (no 0/0).
Eigen::Quaterniond Slerp(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b, double t);
// The lecture's matrix form: R1 * exp(t * log(R1^T R2)).
Eigen::Matrix3d SlerpMatrix(const Eigen::Matrix3d& R1, const Eigen::Matrix3d& R2, double t);

// Angle of the rotation between two orientations, radians in [0, pi].
double AngleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

// Rotation about +Y (up) by `yaw` radians: the floor-plane rotation used by 2-D
// alignment. Convention: Ry(yaw) maps +Z towards +X for positive yaw.
Eigen::Quaterniond YawRotation(double yaw);
// The yaw of q's "forward" vector: the rotated `forward` axis projected on the
// floor, angle atan2(x, z). Returns nullopt when it is vertical.
std::optional<double> YawOf(const Eigen::Quaterniond& q, const Eigen::Vector3d& forward);

// Wrap an angle to (-pi, pi].
double WrapAngle(double a);

}  // namespace mg::core
