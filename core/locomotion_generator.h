// A built-in, procedurally generated locomotion set: enough walking to build and
// test a motion graph without any mocap files.
//
// Skeleton (LocomotionSkeleton): 21 joints, centimetres, Y up, the character faces
// +Z in the rest pose (a T-pose: legs straight, arms out along +-X, left = +X):
//   Hips (root: Xposition Yposition Zposition Zrotation Xrotation Yrotation)
//     LeftUpLeg - LeftLeg (knee) - LeftFoot (ankle) - LeftToe - End Site
//     RightUpLeg - RightLeg - RightFoot - RightToe - End Site
//     Spine - Chest - Neck - Head - End Site
//                   - LeftShoulder - LeftArm - LeftForeArm - LeftHand - End Site
//                   - RightShoulder - RightArm - RightForeArm - RightHand - End Site
// Other joints: Zrotation Xrotation Yrotation. Standing with straight legs puts the
// hips 97 cm and the toe joints 0 cm above the floor; the head top is at 174 cm.
//
// Gait (shared by every clip so a motion graph can connect them: same period,
// same stride, same phase convention): phase phi = t / gait_period (mod 1); the
// left foot is planted for phi in [-0.3, 0.3] (centred on phi = 0), the right for
// [0.2, 0.8]: duty factor 0.6 with two double-support phases. Footprints are laid
// from the planned body path (under the body at mid-stance, 8 cm either side),
// and the legs reach them by analytic two-bone IK, so a planted foot does not move
// at all (the hips height gives way where a foot would be out of reach). The swing
// foot lifts up to 11 cm; the hips bob (lowest in double support) and sway, the
// pelvis turns and rolls with the legs, the chest counter-rotates, arms swing
// opposite to the legs with some elbow bend, and the chest breathes (so no two
// frames are ever identical, even standing still).
// Everything is deterministic (no random numbers).
#pragma once

#include <string>
#include <vector>

#include "core/motion.h"

namespace mg::core {

struct LocomotionOptions {
  double fps = 30.0;                                  // frames per second of every clip
  double clip_seconds = 4.0;                          // straight and turning clips
  double start_stop_seconds = 5.0;                    // the start/stop clip
  double gait_period_s = 1.0;                         // one full cycle = two steps
  double stride_cm = 120.0;                           // distance per cycle at cruise: speed = stride / period
  std::vector<double> turn_rates_deg_s = {15, 30, 60};  // each gives a left and a right turning clip
  bool include_start_stop = true;                     // false: the set has no "walk_start_stop"
};

// One clip of the set. turn_rate_deg_s > 0 turns left (heading increases, towards
// +X), < 0 right. start_stop: stand, speed up, walk, slow down, stand.
struct WalkSpec {
  std::string name;            // the clip's name (Motion::name)
  double turn_rate_deg_s = 0;  // heading change, degrees per second (> 0 left)
  bool start_stop = false;     // the start/stop profile instead of a constant speed
  double seconds = 4.0;        // duration, seconds (frames: max(2, round(seconds x fps) + 1))
};

SkeletonPtr LocomotionSkeleton();

// One walk clip on LocomotionSkeleton(). Starts at the origin facing +Z.
Motion GenerateWalk(const WalkSpec& spec, const LocomotionOptions& options = {});

// The set: "walk_straight", then "walk_left_<r>" and "walk_right_<r>" for each
// rate r (degrees/s, integer-formatted when whole), then "walk_start_stop".
// Options that are not finite and > 0 are replaced by the defaults; large ones are
// clamped (fps <= 1000, seconds <= 600, period 0.4..4 s, stride <= 250 cm), so
// the set never needs more than a bounded amount of memory.
std::vector<Motion> GenerateLocomotionSet(const LocomotionOptions& options = {});

}  // namespace mg::core
