// Left-right mirroring of clips, from the skeleton's own symmetry (no joint names, no
// assumption that the rest pose stands up or is itself symmetric).
//
// Pairing. A mirror pairs every joint j with a partner p(j): p(p(j)) = j, p(root) =
// root, parent(p(j)) = p(parent(j)). Joints pair when their subtrees have the same
// shape (the tree below them) and their bones the same lengths (OFFSET and End Site
// lengths within `tolerance` x the skeleton's CharacteristicLength): lengths, not
// OFFSET vectors, so layouts whose joint frames are not aligned with the world in the
// rest pose (bones along local X, joint orients baked in) pair the same. Under a
// self-paired joint (root, spine) two same-shape, same-length children pair with each
// other and a lone one pairs with itself. Where several candidates remain (three or
// more alike, as fingers), the candidate that sits among its siblings as the limb does
// among its own wins (the sorted distances between the parent's child OFFSETs: the same
// in every joint frame, so bones along local X pair the fingers as a standing layout
// does); where that ties (and under a self-paired joint) the rest pose decides: the
// candidate whose subtree centroid is nearest the mirror image (across the rest pose's
// own symmetry plane, when it has one) wins, then sibling order.
//
// The mirror. S = I - 2 n n^T, a reflection across the vertical plane through the
// origin with unit normal n (the rest pose's own plane when it has one and it is
// vertical for `up`, else the horizontal axis up x Z, or up x X). Any vertical plane
// gives the same mirrored motion up to a rotation about up. Per joint a constant
// rotation A_j (core/bone_alignment.h) makes j's bones point where S puts its
// partner's: A_j offset(c) ~ S offset(p(c)) over j's children c and End Site (the
// identity when the rest pose is symmetric about n). Mirroring a clip, every frame:
//   rotation'(j)    = A_parent(j)^-1 (S rotation(p(j)) S) A_j      (A_parent(root) = I)
//   translation'(j) = A_parent(j)^-1 S translation(p(j))           (root: world, reflected)
// where S q S for a quaternion (w, v) is (w, -S v). Every joint's world position in
// the mirrored clip is then S applied to its partner's world position in the original
// (exactly for a symmetric skeleton; within its bone-length asymmetry otherwise): a
// left turn becomes a right turn.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "core/motion.h"
#include "core/result.h"
#include "core/skeleton.h"

namespace mg::core {

struct MirrorMap {
  Eigen::Vector3d normal{1, 0, 0};  // n, unit, world frame of the clips (= rest frame of the root's parent)
  std::vector<int> partner;         // per joint: p(j) (the joint itself when self-paired)
  std::vector<Eigen::Quaterniond> align;  // A_j per joint (identity for a skeleton symmetric about n)
  double max_error = 0;             // largest |A_j offset(c) - S offset(p(c))| over bones, file units
  int pairs = 0;                    // pairs of joints that are each other's partner (self-paired ones excepted)
};

// `up`: unit, the clips' up axis in the world frame. Errors (kFailedPrecondition): no
// pair of sibling subtrees of the same shape and bone lengths (nothing to mirror), or a
// joint whose children cannot be paired within tolerance (the message names the joint).
Result<MirrorMap> FindMirror(const Skeleton& skeleton, const Eigen::Vector3d& up, double tolerance = 0.03);

// The mirrored clip (same skeleton, frame time; name + suffix). Errors
// (kInvalidArgument): a map of the wrong size, a translated joint whose partner is not.
Result<Motion> MirrorMotion(const Motion& motion, const MirrorMap& map, const std::string& name_suffix = "_mirror");

}  // namespace mg::core
