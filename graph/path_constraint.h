// When a walk has followed its floor path: the path constraint's tolerance and
// check, shared by the graph search (synthesis.cc) and motion matching
// (motion_matching.cc), so that `satisfied` means one thing in every report.
//
// The path constraint is satisfied when the walk ends near the path's end AND
// has covered it: both the final distance (last floor position to the last path
// point) and the arc length of the path still ahead of the walk's end, (1 -
// progress) * L, are at most kPathEndToleranceBl body lengths (bl, the body
// length of core/body_analysis.h: the standing height read from the frames,
// Skeleton::CharacteristicLength). Both are needed: on a closed path (a circle)
// the end is near the start, and a walk that wandered off the path can still
// have walked its length. A walk that fails it "stops short": the report gets a
// warning saying by how much (PathStopsShortWarning).
#pragma once

#include <optional>
#include <string>

#include "graph/motion_quality.h"
#include "graph/synthesis_request.h"

namespace mg::graph {

// Body lengths (bl); a quarter of a stride on either side of a typical step.
inline constexpr double kPathEndToleranceBl = 0.5;

// The report's "path" constraint for a measured walk: error = 1 - progress,
// satisfied as defined above, detail = "progress 0.402 (717.6 units of the path
// left), final distance 989.97 units (5.63 bl; tolerance 0.5 bl = 88.0 units)"
// after `prefix` (may be empty). `body_length` in file units, > 0.
ConstraintError CheckPathConstraint(const PathDeviation& pd, double body_length, const std::string& prefix = "");

// "path: the walk stops short: progress 0.402, it ends 989.97 units (5.63 bl)
// from the path's end (tolerance 0.5 bl)" + "; " + reason when reason is not
// empty; nullopt when the constraint is satisfied.
std::optional<std::string> PathStopsShortWarning(const ConstraintError& path, const PathDeviation& pd,
                                                 double body_length, const std::string& reason);

}  // namespace mg::graph
