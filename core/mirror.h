// Left-right mirroring of clips, from the skeleton's own symmetry (no joint names,
// no assumption about the rest pose beyond being left-right symmetric).
//
// Symmetry. In the rest pose every joint frame is aligned with the root's parent
// frame (BVH), so all offsets live in one frame. A mirror is a reflection
// S = I - 2 n n^T (n a unit vector) and a pairing partner(j) of the joints with
//   partner(partner(j)) = j, partner(root) = root, parent(partner(j)) = partner(parent(j)),
//   S offset(j) = offset(partner(j))   (and the same for End Sites)
// within `tolerance` x the skeleton's CharacteristicLength. FindMirror takes n
// from pairs of sibling subtrees of the same shape (sign-aligned and averaged,
// weighted by subtree size: legs and arms)
// (the differences of their rest-pose subtree centroids, so limbs whose first
// joint has offset 0 count), then pairs every joint's children with its
// partner's children of the same subtree shape whose offsets mirror within
// tolerance, by the smallest |S centroid(c) - centroid(c')| (2 x tolerance at
// most; a spine child pairs with itself). n must be horizontal (at most 0.1 off) in the up
// axis given, so the mirror plane is vertical.
//
// Mirroring a clip (every frame, every joint, j' = partner(j)):
//   rotation'(j)    = S rotation(j') S      (quaternion (w, v) -> (w, -S v))
//   translation'(j) = S translation(j')     (root: the world position reflected)
// Then every joint's world position in the mirrored clip is S applied to its
// partner's world position in the original (the reflection across the vertical
// plane through the origin with normal n): a left turn becomes a right turn.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/motion.h"
#include "core/result.h"
#include "core/skeleton.h"

namespace mg::core {

struct MirrorMap {
  Eigen::Vector3d normal{1, 0, 0};  // n, unit, rest frame
  std::vector<int> partner;         // per joint
  double max_error = 0;             // largest |S offset(j) - offset(partner(j))|, file units
  int pairs = 0;                    // joints whose partner is another joint
};

// Errors (kFailedPrecondition): no pair of sibling subtrees to take the mirror
// plane from, a plane that is not vertical for `up` (unit, the rest frame's up
// axis), or a joint whose children cannot be paired within tolerance (the
// message names the joint).
Result<MirrorMap> FindMirror(const Skeleton& skeleton, const Eigen::Vector3d& up, double tolerance = 0.03);

// The mirrored clip (same skeleton, frame time; name + suffix). Errors
// (kInvalidArgument): a map of the wrong size, a translated joint whose partner is not.
Result<Motion> MirrorMotion(const Motion& motion, const MirrorMap& map, const std::string& name_suffix = "_mirror");

}  // namespace mg::core
