// Foot joints and foot-ground contacts, found from topology, rest pose and motion
// (never from joint names, so any skeleton, unit and frame rate works).
// World frame: Y up, floor = XZ plane (core/skeleton.h). Heights and speeds are in file
// units (per second); thresholds are fractions of Skeleton::CharacteristicLength().
#pragma once

#include <cstdint>
#include <vector>

#include "core/foot.h"
#include "core/motion.h"
#include "core/result.h"

namespace mg::core {



// A skeleton carrying BodyFacts (read from the frames, core/body_analysis.h) gives its
// facts' feet (feet[0] left), or kNotFound when the frames showed no legs. Otherwise,
// from the rest pose:
// Legs: the highest joint (closest to the root) with two child subtrees that both reach
// the floor in the rest pose (their lowest point, End Sites included, within 10% of the
// characteristic length of the skeleton's lowest point); the two lowest such subtrees
// are the legs. Foot: in each leg, the path to its lowest point (joint or End Site); the
// foot joints are the joints on that path within 10% of the characteristic length of that
// lowest point (ankle, toe; the knee sits far higher), plus the End Site when it is the
// lowest point. Error kNotFound when no such pair of legs exists (e.g. a single chain).
Result<FootJoints> DetectFootJoints(const Skeleton& skeleton);

// The leg search behind DetectFootJoints on given heights (file units, up = +Y) of every
// joint and End Site (end_site_height[j]: joint j's End Site, ignored when it has none):
// the rest pose's, or typical heights above the floor read from the frames
// (core/body_analysis.h). Only joints in the subtree of `top` count; "reaching the floor"
// means a subtree's lowest point is within `tolerance` of the lowest point under `top`.
Result<FootJoints> FindLegs(const Skeleton& skeleton, const std::vector<double>& joint_height,
                            const std::vector<double>& end_site_height, int top, double tolerance);

struct ContactOptions {
  // A contact point (foot joint or toe End Site) is planted when its height above its
  // floor estimate is below height_fraction * L and its horizontal (XZ) speed is below
  // speed_fraction * L per second, L = CharacteristicLength() (~ body height). A foot is
  // in contact when any of its points is planted. Why 4% and 30%: docs/core.md
  // ("Foot contacts").
  double height_fraction = 0.04;
  double speed_fraction = 0.30;
  // Horizontal speed is the displacement over [f - k, f + k] (clamped to the clip) divided
  // by its duration, k = max(1, round(speed_window_s / frame_time)): the same time window
  // at any frame rate, so marker jitter averages out instead of growing with the rate.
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
