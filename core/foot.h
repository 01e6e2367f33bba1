// The two feet of a skeleton: which joints touch the floor. Found from the animated
// frames (core/body_analysis.h, attached to the skeleton as BodyFacts::feet) or, for a
// skeleton nobody measured, from its rest pose (core::DetectFootJoints).
#pragma once

#include <vector>

namespace mg::core {

struct Foot {
  int leg_root = -1;         // first joint of the leg's subtree (child of the branching joint)
  std::vector<int> joints;   // the foot's contact joints, top (ankle) to bottom (toe), >= 1
  bool toe_end_site = false; // the last joint's End Site is a contact point too
  int ankle() const { return joints.front(); }
  int toe() const { return joints.back(); }
};

// The two feet. Read from the frames (BodyFacts::feet): feet[0] is the left foot,
// feet[1] the right one (left = up x forward, from geometry). From the rest pose
// alone (no facts): ordered by leg_root index, left/right not decided.
struct FootJoints {
  Foot feet[2];
};

}  // namespace mg::core
