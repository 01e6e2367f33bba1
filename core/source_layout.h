// The canonical form clips take inside the graph pipeline, and the way back to the
// layout of the file they came from.
//
// Canonical form (what every stage after loading assumes):
// - world: Y up, floor = XZ plane: the source world rotated by BodyAnalysis::to_y_up;
// - joint 0 is the canonical root (the joint carrying the travel, or its shallowest
//   moving ancestor) with 3 position channels and its rotation channels; static joints
//   above it are folded into it (their constant transform becomes part of its world
//   transform), joints outside its subtree are left out;
// - below it, each joint keeps its rotation channels and local frame; position channels
//   that never change are bones (OFFSET = their value, channels dropped), changing ones
//   stay as 3 position channels (real translation);
// - names, End Sites and the order of joints are kept;
// - the skeleton carries the BodyFacts (core/skeleton.h), in canonical joint indices.
// Re-expressing never moves a joint: every canonical joint's world position is
// to_y_up * its source world position.
//
// Floor coordinates of the source. Requests (paths, locations, facings) come in the
// source's own floor coordinates: the two source world axes other than the up axis, in
// X, Y, Z order ((x, z) for a Y-up file, (x, y) for a Z-up one), and headings as
// atan2(first, second) of a floor direction in those coordinates. SourceFloorToCanonical
// and the functions below map them to the canonical floor (x, z) and back.
#pragma once

#include <vector>

#include "core/body_analysis.h"
#include "core/motion.h"
#include "core/result.h"

namespace mg::core {

struct SourceLayout {
  SkeletonPtr source;                               // the skeleton as read from the file
  Eigen::Quaterniond to_y_up = Eigen::Quaterniond::Identity();  // v_canonical = to_y_up * v_source
  int up_axis = 1;                                  // source world axis that is up (0 X, 1 Y, 2 Z)
  std::vector<int> source_of;                       // per canonical joint: its source joint
  std::vector<int> canonical_of;                    // per source joint: canonical joint, -1 when left out
  // Per source joint: the local rotation and translation written where the canonical
  // form has none of its own (joints left out, position channels that are bones):
  // the values of the source's first frame.
  std::vector<Eigen::Quaterniond> fixed_rotation;
  std::vector<Eigen::Vector3d> fixed_translation;

  // True when the canonical form is the source itself (same joints and channels, Y up):
  // both conversions then copy.
  bool identity = false;
};

struct CanonicalClip {
  Motion motion;        // canonical, skeleton carrying `analysis.body` remapped
  SourceLayout layout;  // how to go back
};

// A layout that maps `skeleton` to itself (clips already canonical; graphs saved before
// layouts were stored): identity = true, fixed values = the skeleton's offsets.
SourceLayout IdentityLayout(const SkeletonPtr& skeleton);

// Re-expresses `source` in the canonical form decided by `analysis` (AnalyzeBody over
// clips of the same structure). Errors (kInvalidArgument): joint counts differ.
Result<CanonicalClip> ToCanonical(const Motion& source, const BodyAnalysis& analysis);

// The same re-expression for another clip of the layout's source skeleton (a pose
// given as BVH text), onto `canonical` (the graph's skeleton: the layout's canonical
// joints). Errors (kInvalidArgument): joint counts differ.
Result<Motion> ToCanonicalWithLayout(const Motion& source, const SourceLayout& layout, const SkeletonPtr& canonical);

// Back to the source layout: every source joint's local data from the canonical
// clip's (joints left out and bones from SourceLayout's fixed values). The canonical
// clip must be on a skeleton with layout.source_of's joints (the one ToCanonical made
// or the same joints). Errors (kInvalidArgument): joint counts differ.
Result<Motion> FromCanonical(const Motion& canonical, const SourceLayout& layout);

// Floor points and headings between the source's floor coordinates and the canonical
// floor (x, z) (see above). Exact copies when layout.identity.
Eigen::Vector2d SourceFloorToCanonical(const SourceLayout& layout, const Eigen::Vector2d& uv);
Eigen::Vector2d CanonicalFloorToSource(const SourceLayout& layout, const Eigen::Vector2d& xz);
double SourceHeadingToCanonical(const SourceLayout& layout, double heading);
double CanonicalHeadingToSource(const SourceLayout& layout, double heading);

}  // namespace mg::core
