// Inertialization (Bollo 2016; Holden's "dead blending" / spring form): at a
// switch from one source pose to another, the difference between where the old
// source would have gone and where the new one starts is kept as an offset that
// decays to zero with a critically damped spring of a given half-life. Output =
// new source + offset, so positions and velocities are continuous at the switch
// while the new source plays unchanged once the offset has decayed.
//
// Critically damped spring with half-life h (seconds): y = 2 ln 2 / h,
//   x(t) = e^{-y t} (x0 + (v0 + y x0) t),  v(t) = e^{-y t} (v0 - y (v0 + y x0) t)
// (exact, any dt). Offsets are per joint rotation (a quaternion o, decayed as its
// rotation vector log(o), with an angular velocity in rad/s) and per translation
// slot (a 3-vector in file units with a velocity in units/s), on a core::Pose
// (local rotations, local translations: motion.h). Rotation outputs are o * q.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "core/motion.h"

namespace mg::core {

// One exact step of the critically damped spring towards 0 (x, v updated in place).
void DecaySpring(Eigen::Vector3d* x, Eigen::Vector3d* v, double halflife_s, double dt);

class Inertializer {
 public:
  Inertializer() = default;
  explicit Inertializer(const Skeleton& skeleton);

  // A switch. src_prev / src_next: the old source's pose one frame before and
  // at the switch frame (what would have played); dst_prev / dst_next: the new
  // source's pose one frame before its first played frame and that frame. The
  // velocities are the backward differences over dt. The current offsets are
  // folded in, so a switch during a decay stays continuous.
  void Transition(const Pose& src_prev, const Pose& src_next, const Pose& dst_prev, const Pose& dst_next, double dt);
  // The output for the new source's pose `pose` this frame (offsets applied),
  // then the offsets decay by dt for the next frame.
  Pose Apply(const Pose& pose, double halflife_s, double dt);
  // Largest remaining offset: rotation angle (radians) and translation (file units).
  double max_rotation_offset() const;
  double max_translation_offset() const;

 private:
  std::vector<Eigen::Quaterniond> rot_;
  std::vector<Eigen::Vector3d> ang_vel_;
  std::vector<Eigen::Vector3d> pos_, vel_;
};

}  // namespace mg::core
