// The build's first step after loading: every clip re-expressed in the canonical form
// (core/source_layout.h: Y up, the travel joint as root, bones as OFFSETs), with the
// facts about its body read from the frames (core/body_analysis.h). Clips are grouped
// by joint structure (names and parents, the same rule the database uses to pick one
// skeleton), and each group is analysed as a whole, so every clip of one actor gets the
// same up axis, travel joint, feet and body length.
#pragma once

#include <string>
#include <vector>

#include "core/motion.h"
#include "core/result.h"
#include "core/source_layout.h"
#include "core/up_axis.h"

namespace mg::graph {

// What CanonicalizeClips did: one line per structure group: "layout: 31 joints (root
// 'Hips', 86 clips): up +Y (auto: ...), travel joint 'Hips', body length 30.2 units (17.8
// units/m), feet 'LeftFoot' (left) and 'RightFoot' (right)". Each canonical clip's skeleton
// carries its facts and the way back to its file (BodyFacts::source_layout).
struct CanonicalClips {
  std::vector<std::string> notes;
};

// Replaces every clip with at least one frame by its canonical form. Errors: a group's
// analysis failing (kInvalidArgument, naming the group's first clip).
Result<CanonicalClips> CanonicalizeClips(std::vector<core::Motion>* clips, core::UpAxis up);

// The layout the graph's output is written in: the source layout the database's
// reference skeleton carries (BodyFacts::source_layout), else an identity layout on it.
core::SourceLayout OutputLayout(const core::SkeletonPtr& skeleton);

}  // namespace mg::graph
