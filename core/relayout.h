// Relayout: the same motion re-expressed in another BVH skeleton layout, every world
// joint position (End Sites included) unchanged, up to a known global change of the
// world frame for the kinds that ask for one (z-up, scale). It is how the project makes
// the layout variants of issue 10 (a static ROOT, 6 channels per joint, bones along
// local X, Z up, other units, mixed Euler orders, meaningless names) from clips it
// knows, and how a user feeds a tool that wants one particular layout
// (`mograph convert IN OUT --relayout KIND[,KIND...]`).
//
// Conventions (core/motion.h): a joint's position channels are its whole local
// translation (OFFSET ignored on those axes, the Blender / MotionBuilder reading); a
// joint without position channels is placed by its OFFSET. Nothing here depends on
// joint names or on what the rest pose looks like.
//
// Kinds (applied in the order given; each is exact up to floating point):
//   static-root    a new ROOT joint above the current root, at the world origin, with 6
//                  channels whose values never change (all 0); the old root becomes its
//                  child and keeps its channels (the travel).
//   all-channels   6 channels on every joint (Xposition Yposition Zposition first, then the
//                  joint's rotation axes, completed to 3); OFFSET = the first frame's local
//                  translation (what the position channels say at frame 0), so OFFSET and
//                  channels agree at frame 0 and the channels carry the translation.
//   bone-x         per joint j a constant frame change C_j whose X axis points along the
//                  bone to j's first child (or its End Site; a joint with neither gets an
//                  arbitrary one), twisted about that axis by a seeded random angle (like a
//                  Maya joint orient). New local rotations R'_j = C_parent^-1 R_j C_j
//                  (C of the world = identity), translations / OFFSETs t'_j = C_parent^-1 t_j,
//                  End Sites C_j^-1 e_j. Every OFFSET is then along +X, and the all-zero
//                  pose no longer stands.
//   z-up           the world rotated by +90 degrees about X, so that the old +Y (up) is +Z
//                  and the old +Z is -Y: the root's rotation and translation premultiplied.
//   scale=F        every length (OFFSETs, translations, End Sites) times F (finite, > 0):
//                  other units (scale=2.54: a clip in inches becomes one in cm).
//   orders=random  a seeded random Euler order per joint (one of the 6 Tait-Bryan orders;
//                  joints with 2 rotation channels get 3) and the position channels
//                  shuffled (their axis order, and before or after the rotations).
//   rename         every joint renamed to a meaningless name ("x" + a number, numbered in a
//                  seeded random order).
//   standard       the reverse, a cmu/-like layout: the motion's canonical form
//                  (core/source_layout.h, from core::AnalyzeBody on this clip): Y up (the
//                  world turned by the detected up axis), the travel joint as ROOT with 6
//                  channels, static joints above it folded away, constant position
//                  channels made OFFSETs (the bone), varying ones kept as translation.
//                  Each joint keeps its local frame, so the rest pose stands only when
//                  the input's did (a per-clip frame change would make clips of one
//                  actor disagree in joint twist). Fails when the body analysis does
//                  (no joint moves).
// Joints whose new layout cannot hold their motion with their current channels gain
// channels: 1 or 2 rotation channels (or none) become 3 where the rotation changes
// (bone-x, z-up on the root, orders=random for 2), and position channels on only some
// axes become all three where the translation's axes mix (bone-x, z-up on the root).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/motion.h"
#include "core/result.h"

namespace mg::core {

enum class RelayoutKind { kStaticRoot, kAllChannels, kBoneX, kZUp, kScale, kOrdersRandom, kRename, kStandard };

struct RelayoutStep {
  RelayoutKind kind = RelayoutKind::kRename;
  double scale = 1.0;  // kScale only
};

// Parses "static-root,all-channels,scale=2.54" (kinds separated by commas, blanks
// around them ignored). Errors name the offending item and list the known kinds.
Result<std::vector<RelayoutStep>> ParseRelayoutSpec(std::string_view spec);
std::string RelayoutStepName(const RelayoutStep& step);  // "scale=2.54", "bone-x", ...
std::string RelayoutSpecName(std::span<const RelayoutStep> steps);  // comma-separated

struct RelayoutOptions {
  uint64_t seed = 1;  // bone-x twists, orders=random, rename numbering
};

struct RelayoutResult {
  Motion motion;  // same frames, frame time and name as the input
  // Per joint of `motion`: the input joint at the same world position, or -1 for a joint
  // the relayout added (static-root). A joint's End Site corresponds to its source's.
  std::vector<int> source_joint;
  // The known change of the world frame: for joint j at every frame,
  //   world_out(j) = world_scale * world_rotation * world_in(source_joint[j]).
  Eigen::Matrix3d world_rotation = Eigen::Matrix3d::Identity();
  double world_scale = 1.0;
};

// Applies the steps in order. Fails (kInvalidArgument) only on a motion without a
// skeleton or a bad scale factor.
Result<RelayoutResult> Relayout(const Motion& motion, std::span<const RelayoutStep> steps,
                                const RelayoutOptions& options = {});

// The check of a relayout: the largest distance, over frames, joints and End Sites,
// between where `relayouted` puts a joint and where the relayout promised it
// (world_scale * world_rotation * the source joint's world position in `original`),
// in `original`'s units. `relayouted` is result.motion or a re-read of its BVH file
// (joints matched to result.motion's by name). Fails when the frame counts or the
// joints do not match.
Result<double> MaxRelayoutError(const Motion& original, const RelayoutResult& result, const Motion& relayouted);

// The body size relayout errors are quoted against: the largest, over frames, of the
// bounding-box extent of the world joint and End Site positions (file units). From the
// frames, so the same for every layout of a motion (times world_scale); 1 when the clip
// has no frames or no extent.
double MaxFrameExtent(const Motion& motion);

}  // namespace mg::core
