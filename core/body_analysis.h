// Facts about a body read from its animated frames, never from joint names or from the
// rest pose: which way is up, which joints never move, which joint carries the travel,
// where the feet are (left and right from geometry), which way the character faces, how
// tall it stands and so in which units the file is.
//
// Frames: "source world" is the file's own world frame (any up axis, file units). The
// analysis world is the source world rotated by to_y_up, so that up is +Y and the floor
// is the XZ plane (the convention of everything downstream, core/source_layout.h).
//
// How each fact is read (clips subsampled to at most kMaxAnalysisFrames frames in all):
// - static joints: world position constant (within 1e-6 of the body's extent) over
//   every analysed frame of every clip. They are never part of the body's points.
// - up axis (UpAxis::kAuto): the world axis along which the body is longest (median over
//   frames of the per-frame extent of the moving joints and End Sites: people stand
//   taller than they are wide or deep). Its sign: the floor side is the one whose extreme
//   point stays put - the per-frame minimum along the floor side varies less over the
//   clip, and the point holding it moves less on the floor (planted feet), than on the
//   other side. UpAxis::kY / kZ state +Y / +Z.
// - body length: the median over frames of the vertical extent (standing height).
// - travel joint: among the trunk joints (whose subtree holds at least half of the moving
//   joints), the shallowest whose floor path is at least half of the longest trunk path.
//   The canonical root is the shallowest moving joint on the path from the file's root
//   to it: static joints above it contribute a constant transform only.
// - feet: each joint's and End Site's typical height above the floor, the 20th
//   percentile over frames of (its height - the frame's lowest point); then the leg
//   search of core::FindLegs below the canonical root with a tolerance of 10 % of the
//   body length: two child chains touching the floor in at least a fifth of the frames.
// - facing (forward_local, in the travel joint's local frame): the speed-weighted mean
//   local direction of travel when the clips travel (>= 0.25 body lengths, not
//   cancelling out); otherwise the mean horizontal heel-to-toe direction of the feet.
// - left and right: left = up x forward (right-handed world); the leg whose joints lie
//   further along it on average is feet[0].
// - units per metre (reported only, never used by the pipeline): from the legs when
//   feet are found, the median world length of the bone path from the travel joint to
//   the higher-leg ankle over kNominalLegChainM; otherwise body length / kNominalBodyLengthM.
// - translations: a joint's position channels are a bone when their values never change
//   (within 1e-6 body lengths), real translation otherwise.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/motion.h"
#include "core/result.h"
#include "core/up_axis.h"

namespace mg::core {

inline constexpr int kMaxAnalysisFrames = 6000;

// Nominal length in metres of the bone path from the pelvis (travel) joint down one leg
// to the ankle joint, for an adult of about 1.72 m: pelvis centre to hip joint about
// 0.10 m, thigh 0.43 m, shank 0.42 m (adult segment ratios of about 0.245 and 0.246 of
// stature). Used for units per metre when the feet are found: unlike the vertical
// extent it is the same in every pose and every clip of one skeleton.
inline constexpr double kNominalLegChainM = 0.95;

struct BodyAnalysis {
  // v_analysis = to_y_up * v_source, for world positions and orientations.
  Eigen::Quaterniond to_y_up = Eigen::Quaterniond::Identity();
  std::vector<uint8_t> static_joint;         // per source joint
  std::vector<uint8_t> varying_translation;  // per source joint: position channels that change
  int canonical_root = 0;                    // source joint, see above
  // In source joint indices (travel_joint, feet); forward_local in the travel joint's
  // frame; body_length in file units.
  BodyFacts body;
  std::string up_reason;                     // how the up axis was decided, for reports
  std::string units_reason;                  // what units_per_metre was read from: "legs" or "body length"
};

// Clips must share one joint structure (the first clip's joint count; others are
// skipped). Errors: kInvalidArgument when no clip has frames, or when no joint moves.
Result<BodyAnalysis> AnalyzeBody(const std::vector<const Motion*>& clips, UpAxis up = UpAxis::kAuto);

// The rotation taking axis `axis` (0 = X, 1 = Y, 2 = Z) with sign `sign` (+1 / -1) to +Y:
// a quarter or half turn about X (for Z and -Y) or Z (for X). Identity for +Y.
Eigen::Quaterniond RotationToYUp(int axis, int sign);
// "+X", "-Y", ... for the same arguments.
std::string AxisLabel(int axis, int sign);

}  // namespace mg::core
