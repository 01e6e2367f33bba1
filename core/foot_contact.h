// Foot joints and foot-ground contacts, found from topology, rest pose and motion
// (never from joint names, so any skeleton, unit and frame rate works).
// World frame: Y up, floor = XZ plane (core/skeleton.h). Heights and speeds are in file
// units (per second); thresholds are fractions of Skeleton::CharacteristicLength().
#pragma once

#include <cstdint>
#include <vector>

#include "core/motion.h"
#include "core/result.h"

namespace mg::core {

struct Foot {
  int leg_root = -1;         // first joint of the leg's subtree (child of the branching joint)
  std::vector<int> joints;   // the foot's contact joints, top (ankle) to bottom (toe), >= 1
  bool toe_end_site = false; // the last joint's End Site is a contact point too
  int ankle() const { return joints.front(); }
  int toe() const { return joints.back(); }
};

// The two feet, ordered by leg_root index (file order; left/right is not decided).
struct FootJoints {
  Foot feet[2];
};

// Legs: the highest joint (closest to the root) with two child subtrees that both reach
// the floor in the rest pose (their lowest point, End Sites included, within 10% of the
// characteristic length of the skeleton's lowest point); the two lowest such subtrees
// are the legs. Foot: in each leg, the path to its lowest point (joint or End Site); the
// foot joints are the joints on that path within 10% of the characteristic length of that
// lowest point (ankle, toe; the knee sits far higher), plus the End Site when it is the
// lowest point. Error kNotFound when no such pair of legs exists (e.g. a single chain).
Result<FootJoints> DetectFootJoints(const Skeleton& skeleton);

struct ContactOptions {
  // A contact point (foot joint or toe End Site) is planted when its height above its
  // floor estimate is below height_fraction * L and its horizontal (XZ) speed is below
  // speed_fraction * L per second, L = CharacteristicLength() (~ body height). A foot is
  // in contact when any of its points is planted. Defaults: 4% of L (~7 cm for a 1.7 m
  // actor) and 30% of L per second (~0.5 m/s): a swinging foot moves at 2-5 m/s, while
  // planted feet of retargeted clips slide at up to ~0.35 L/s (measured on cmu_daz/07_01),
  // which a 15% threshold would cut into pieces.
  double height_fraction = 0.04;
  double speed_fraction = 0.30;
  // Horizontal speed is the displacement over [f - k, f + k] (clamped to the clip) divided
  // by its duration, with
  // k = max(1, round(speed_window_s / frame_time)): the same time window at any frame
  // rate, and marker jitter averages out instead of being amplified at high rates.
  double speed_window_s = 0.025;
  // Floor estimate per contact point: this quantile of the point's height over the clip
  // (robust to a few glitch frames; the feet must touch the floor at times). Per point, so
  // an ankle that sits above the floor in a flat-foot stance is judged against its own
  // resting height.
  double floor_quantile = 0.05;
  // Hysteresis: once in contact, a foot stays in contact until its thresholds are
  // exceeded by this factor (>= 1), which removes flicker at the threshold.
  double hysteresis = 1.25;
  // Contact and non-contact runs shorter than this many seconds between two runs of the
  // other state are flipped (first short gaps are closed, then short contacts dropped).
  // Runs touching the clip's ends are kept. 0 disables.
  double min_phase_s = 0.05;
};

struct FootContacts {
  int num_frames = 0;
  std::vector<uint8_t> contact[2];  // per foot, per frame: 1 = in contact
  double floor_height[2] = {0, 0};  // per foot: lowest of its points' floor estimates, world Y, file units
  // Share of frames in contact, per foot (0..1).
  double ContactShare(int foot) const;
};

// Per frame per foot contact flags. Errors (kInvalidArgument): empty clip, foot joints
// out of range, options out of range (fractions <= 0, quantile outside [0, 1],
// hysteresis < 1, min_phase_s < 0, speed_window_s < 0).
Result<FootContacts> DetectContacts(const Motion& motion, const FootJoints& feet, const ContactOptions& options = {});

}  // namespace mg::core
