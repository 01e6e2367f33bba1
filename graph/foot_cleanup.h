// Foot-skate cleanup: hold planted feet in place with the core's two-bone limb
// IK (core/limb_ik.h), blending the correction in and out at the ends of each
// contact phase (Kovar, Schreiner, Gleicher 2002, "Footskate cleanup", in its
// simplest form).
//
// Per foot (core::FootJoints: ankle ... toe joints, maybe a toe End Site; the
// leg's limb chain hip -> knee -> ankle from core::FindLimbChain(ankle)):
//  1. Contact phases: maximal runs of frames where the foot is labelled in
//     contact (core::FootContacts). The labels come from the caller (the renderer
//     carries the source clips' labels through the walk, see walk_renderer.h) or
//     from core::DetectContacts on the motion itself.
//  2. Pivot: a foot rolls (heel strike, flat, heel off), so no single joint is
//     still for the whole phase. Each contact point i (foot joints, toe End Site)
//     gets a per-frame weight w_i(f) = exp(-(h_i(f) - min_k h_k(f)) / (pivot_height L)),
//     normalised over i, with h_i its height above its own floor (the 5% height
//     quantile over the clip, as core::DetectContacts judges it) and L the
//     skeleton's CharacteristicLength(): the lowest point carries the foot.
//  3. Planted target per phase and point: T_i = the w_i-weighted mean of the
//     point's horizontal (x, z) position over the phase. The horizontal
//     correction of frame f is d(f) = sum_i w_i(f) (T_i - x_i(f)): it holds the
//     weighted pivot at one floor spot for the whole phase and leaves the foot's
//     own roll and heights alone. Outside the phase, in the ramps, d is the value
//     at the nearest phase frame.
//  4. IK: the ankle goal is ankle(f) + d(f); core::LimbIk reaches it keeping the
//     ankle's world orientation (the whole foot translates by d). The corrected
//     local rotations of hip, knee and ankle are slerped with the uncorrected
//     ones by a weight: 1 inside the phase, falling as 1 - smoothstep to 0 over
//     `blend_s` before and after it, so the foot eases into and out of its
//     planted spot. Two phases' ramps never overlap: a short swing gap is split
//     between them.
//  5. Root height: a goal out of the leg's reach (hip to goal longer than 0.98
//     of the leg) is met by lowering the character: the carrier joint (the
//     shallowest joint with position channels) moves down by the missing length,
//     at most max_root_drop body lengths, widened and smoothed over `blend_s`
//     (running max, then moving average) so it never pops; done before the IK.
//     The floor trajectory (x, z) of every joint above the legs is unchanged.
//  6. Acceleration guard: the cleanup must not raise the motion's largest
//     joint acceleration (second difference of the world positions, file
//     units / s^2, over all joints and interior frames: what
//     motion_quality.h's MeasureJointAcceleration reports). Where a joint of
//     the result accelerates beyond the input's largest (slack
//     acceleration_slack, 3 %, but not past acceleration_cap, the sources'
//     largest, unless the input already is), the IK
//     weights of the foot whose leg holds it (both feet for a joint outside the
//     legs, which only the root drop moves) are lowered around that frame
//     (halved there, eased back to 1 over `blend_s` either side, 2 `blend_s`
//     for the root drop's reach) and steps 5-4 run again on the input: 6
//     halving rounds, then 4 that zero every foot's weight over the root
//     drop's reach (2 blend_s + 1 frame either side); what is left
//     then is kept (guard_gave_up). The foot skates there a little instead of
//     jumping between two held spots (label flicker carried through a
//     transition's blend, contact phases too close to move between, a
//     standing shuffle). A per-joint or per-leg limit was tried and is too
//     strict (docs/quality.md, "The foot cleanup's acceleration guard").
//
// Frames: world = the motion's frame (file units, Y up). Only the local rotations
// of hip, knee and ankle and the carrier's translation change; skeleton, frame
// count, frame time and channel layout are kept.
#pragma once

#include <vector>

#include "core/foot_contact.h"
#include "core/motion.h"
#include "core/result.h"

namespace mg::graph {

struct FootCleanupOptions {
  double blend_s = 0.2;          // ramp in / out around each phase, seconds
  bool adjust_root_height = true;
  double max_root_drop = 0.05;   // largest lowering of the character, body lengths (CharacteristicLength)
  double pivot_height = 0.02;    // sigma of the pivot weights (step 2), body lengths; > 0
  bool limit_acceleration = true;  // the acceleration guard (step 6)
  // Relative: the guard lets the largest acceleration rise this much (>= 0). 3 %: on the
  // cmu/ suite (seeds 11-15) 0.1 % raised the largest skate 1.63 -> 1.81 u/s (over the
  // sources' 1.79) for peaks 1.008x the input's; 3 % keeps cmu/'s skate as without the
  // guard and still removes cmu_daz/'s pops (docs/quality.md).
  double acceleration_slack = 0.03;
  // The slack never lifts the limit past this (u/s^2; motion_quality.h AllowedAcceleration:
  // max(input's largest, min(input's largest x (1 + slack), cap))); <= 0: no cap.
  // Synthesize passes the sources' largest joint acceleration (ServingGraph::
  // source_acceleration): on cmu_max/ the 3 % slack took walks 2.7 % past it.
  double acceleration_cap = 0;
};

struct FootCleanupReport {
  int feet = 0;                  // feet with a usable limb chain
  int phases = 0;                // contact phases held
  int frames_corrected = 0;      // (foot, frame) pairs with weight > 0
  double max_correction = 0;     // largest |d(f)| inside a phase, file units
  double max_root_drop = 0;      // largest lowering applied, file units
  double max_residual = 0;       // largest |ankle - goal| left after IK at full weight, file units
  int guard_rounds = 0;          // step 6: rounds that lowered weights (0: nothing accelerated beyond its limit)
  int guard_weights = 0;         // (foot, frame) weights lowered, summed over the rounds
  bool guard_gave_up = false;    // the last round still left a joint over its limit (that result is kept)
};

// Cleans `motion` in place with the given labels (contacts.num_frames must equal
// the motion's frame count). A foot without a two-bone chain above its ankle is
// left alone. Errors (kInvalidArgument): null or empty motion, labels of the wrong
// length, foot joints out of range, options out of range (blend_s < 0 or not
// finite, max_root_drop < 0).
Result<FootCleanupReport> CleanupFootSkate(core::Motion* motion, const core::FootJoints& feet,
                                           const core::FootContacts& contacts, const FootCleanupOptions& options = {});

// Same with core::DetectFootJoints / core::DetectContacts on the motion itself.
// A skeleton without detectable legs is returned unchanged (zero report).
Result<FootCleanupReport> CleanupFootSkate(core::Motion* motion, const FootCleanupOptions& options = {});

}  // namespace mg::graph
