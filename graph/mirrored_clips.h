// The build's mirror option (BuildParams::mirror): left-right mirrored copies of the
// database's pieces, so that a turn the capture has to one side only can be played to
// the other side too.
#pragma once

#include <vector>

#include "graph/build_report.h"
#include "graph/motion_database.h"
#include "graph/motion_graph.h"

namespace mg::graph {

// Appends to `db` (not yet finalized; every clip on db->skeleton, canonical: +Y up) one
// mirrored copy of each clip (core::FindMirror / MirrorMotion on db->skeleton), named
// "<name>_mirror" (made unique), with the original's source record otherwise, so
// source frames map as the original's do. The mirrored pieces are the last
// report->mirrored_clips clips. When the skeleton has no left-right symmetry nothing is
// added and report->notes says why. report may be null.
void AddMirroredClips(MotionDatabase* db, BuildReport* report);

// Transitions of `graph` with an end in one of the last `mirrored_clips` clips of its
// database (report field mirror_transitions).
int CountMirrorTransitions(const MotionGraph& graph, int mirrored_clips);

}  // namespace mg::graph
