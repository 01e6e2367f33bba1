#include "core/mirror.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "core/bone_alignment.h"

namespace mg::core {
namespace {

using Eigen::Vector3d;

// A subtree's shape, for pairing: its size and the sorted shapes of its children
// (as a canonical string; skeletons are small).
std::vector<std::string> Shapes(const Skeleton& sk) {
  const int n = sk.num_joints();
  std::vector<std::string> shape(n);
  for (int j = n - 1; j >= 0; --j) {
    std::vector<std::string> kids;
    for (int c : sk.children(j)) kids.push_back(shape[c]);
    std::sort(kids.begin(), kids.end());
    std::string s = sk.joint(j).end_site ? "(e" : "(";
    for (const std::string& k : kids) s += k;
    shape[j] = s + ")";
  }
  return shape;
}

Vector3d Reflect(const Vector3d& v, const Vector3d& n) { return v - 2 * v.dot(n) * n; }

// Bone length of joint j's OFFSET (0 for a joint with position channels: its offset
// is not a bone) and of its End Site.
double BoneLength(const Skeleton& sk, int j) { return sk.translation_slot(j) >= 0 ? 0 : sk.joint(j).offset.norm(); }
double EndLength(const Skeleton& sk, int j) { return sk.joint(j).end_site ? sk.joint(j).end_site->norm() : 0; }

// Same shape and every bone of the two subtrees of the same length within tol, the
// children matched in order of their shapes and lengths (a necessary condition for a
// pairing; the pairing itself is made top down).
bool SameSubtree(const Skeleton& sk, const std::vector<std::string>& shape, int a, int b, double tol) {
  if (shape[a] != shape[b]) return false;
  if (std::abs(BoneLength(sk, a) - BoneLength(sk, b)) > tol) return false;
  if (std::abs(EndLength(sk, a) - EndLength(sk, b)) > tol) return false;
  auto key = [&](int c) { return std::make_pair(shape[c], BoneLength(sk, c)); };
  std::vector<int> ka = sk.children(a), kb = sk.children(b);
  auto by_key = [&](int x, int y) { return key(x) < key(y); };
  std::sort(ka.begin(), ka.end(), by_key);
  std::sort(kb.begin(), kb.end(), by_key);
  for (size_t i = 0; i < ka.size(); ++i)
    if (!SameSubtree(sk, shape, ka[i], kb[i], tol)) return false;
  return true;
}

// Where child c sits among its siblings, independent of the parent's joint frame: the
// sorted distances from c's OFFSET to the parent's origin, to its siblings' OFFSETs
// and to the parent's End Site (bones only: a translated child's OFFSET is no bone).
// Invariant under any rotation or reflection of the parent's frame, so it tells alike
// limbs apart (fingers) in any layout, where rest-pose positions do not (bones along
// local X: the all-zero pose is not the body's shape).
std::vector<double> SiblingSignature(const Skeleton& sk, int c) {
  const int j = sk.parent(c);
  std::vector<Vector3d> points = {Vector3d::Zero()};
  for (int s : sk.children(j))
    if (s != c && sk.translation_slot(s) < 0) points.push_back(sk.joint(s).offset);
  if (sk.joint(j).end_site) points.push_back(*sk.joint(j).end_site);
  const Vector3d o = sk.translation_slot(c) < 0 ? sk.joint(c).offset : Vector3d::Zero();
  std::vector<double> d;
  for (const Vector3d& p : points) d.push_back((p - o).norm());
  std::sort(d.begin(), d.end());
  return d;
}

double SignatureDistance(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return std::numeric_limits<double>::infinity();
  double e = 0;
  for (size_t i = 0; i < a.size(); ++i) e += std::abs(a[i] - b[i]);
  return e;
}

// Subtree centroids of the rest pose, relative to the root (size: joints per subtree).
std::vector<Vector3d> SubtreeCentroids(const Skeleton& sk, const std::vector<int>& size) {
  const int n = sk.num_joints();
  const std::vector<Vector3d> rest = sk.RestPositions();
  std::vector<Vector3d> centroid(n, Vector3d::Zero());
  for (int j = n - 1; j >= 0; --j) {
    centroid[j] += rest[j] - rest[0];
    if (j > 0) centroid[sk.parent(j)] += centroid[j];
  }
  for (int j = 0; j < n; ++j) centroid[j] /= size[j];
  return centroid;
}

// The mirror plane's unit normal: the rest pose's plane, when it has one, from pairs of
// alike sibling subtrees whose rest centroids differ horizontally (sign-aligned,
// weighted by subtree size); when that is not clearly vertical, any vertical plane.
// kFailedPrecondition when no two sibling subtrees are alike.
Result<Vector3d> MirrorNormal(const Skeleton& sk, const std::vector<std::string>& shape, const std::vector<int>& size,
                              const std::vector<Vector3d>& centroid, const Vector3d& up, double tol) {
  bool any_pair = false;
  Vector3d normal = Vector3d::Zero();
  Vector3d ref = Vector3d::Zero();
  double best_w = 0;
  std::vector<std::pair<Vector3d, double>> diffs;
  for (int j = 0; j < sk.num_joints(); ++j) {
    const auto& kids = sk.children(j);
    for (size_t a = 0; a < kids.size(); ++a)
      for (size_t b = a + 1; b < kids.size(); ++b) {
        if (!SameSubtree(sk, shape, kids[a], kids[b], tol)) continue;
        any_pair = true;
        Vector3d d = centroid[kids[a]] - centroid[kids[b]];
        d -= d.dot(up) * up;
        if (d.norm() < tol) continue;
        const double w = size[kids[a]];
        diffs.push_back({d.normalized(), w});
        if (w > best_w) {
          best_w = w;
          ref = d.normalized();
        }
      }
  }
  if (!any_pair)
    return MakeError(ErrorCode::kFailedPrecondition,
                     "mirror: no pair of sibling limbs of the same shape and bone lengths in the skeleton: nothing "
                     "to mirror");
  for (const auto& [d, w] : diffs) normal += (d.dot(ref) >= 0 ? 1.0 : -1.0) * w * d;
  // The rest pose's plane only when it is clearly vertical; else any vertical plane.
  if (normal.norm() < 1e-12 || std::abs(normal.normalized().dot(up)) > 0.1) {
    normal = up.cross(Vector3d::UnitZ());
    if (normal.norm() < 0.5) normal = up.cross(Vector3d::UnitX());
  }
  return normal.normalized();
}

// What the top-down pairing reads: the skeleton, subtree shapes and rest centroids, the
// mirror plane and the bone-length tolerance.
struct PairingInputs {
  const Skeleton& sk;
  const std::vector<std::string>& shape;
  const std::vector<Vector3d>& centroid;
  Vector3d normal;
  double tol = 0;        // file units
  double tolerance = 0;  // body lengths, for the message
  double bl = 0;
};

// The image of child c of j among the children kp of j's partner p (an index into kp;
// `used` marks those taken): p's unused children of c's shape (c itself under a
// self-paired j) whose bones match c's; among several, the one that sits among its
// siblings as c does among its own (under a pair of joints), then the rest pose's
// mirror image, then sibling order. kFailedPrecondition when there is none.
Result<int> ImageAmong(const PairingInputs& in, int c, int j, int p, const std::vector<int>& kp,
                       const std::vector<char>& used) {
  const Skeleton& sk = in.sk;
  std::vector<int> cand;  // indices into kp
  for (size_t i = 0; i < kp.size(); ++i)
    if (!used[i] && in.shape[kp[i]] == in.shape[c]) cand.push_back(static_cast<int>(i));
  if (j == p && cand.size() == 2) {
    // c and one alike sibling: they are each other's image.
    cand = {kp[cand[0]] == c ? cand[1] : cand[0]};
  } else if (cand.size() > 1) {
    // Three or more alike (or several under a pair): those of the same bone
    // lengths, the rest pose deciding between them below.
    std::vector<int> same;
    for (int i : cand)
      if (SameSubtree(sk, in.shape, c, kp[i], in.tol)) same.push_back(i);
    cand = same;
  }
  // One candidate left (a lone shape under a self-paired joint is its own image):
  // its bones must match c's.
  if (cand.size() == 1 && !SameSubtree(sk, in.shape, c, kp[cand[0]], in.tol)) cand.clear();
  if (cand.empty())
    return MakeError(ErrorCode::kFailedPrecondition,
                     "mirror: joint '" + sk.joint(c).name + "' has no mirror image under '" + sk.joint(p).name +
                         "' (no child of the same shape and bone lengths within " + std::to_string(in.tolerance) +
                         " body lengths: the skeleton is not left-right symmetric)");
  // (Under a self-paired joint c's own signature is its image's too: the rest pose
  // decides there.)
  const bool by_signature = cand.size() > 1 && j != p;
  const std::vector<double> sig = by_signature ? SiblingSignature(sk, c) : std::vector<double>{};
  auto sig_error = [&](int i) { return by_signature ? SignatureDistance(sig, SiblingSignature(sk, kp[i])) : 0.0; };
  auto mirror_error = [&](int q) { return (Reflect(in.centroid[c], in.normal) - in.centroid[q]).norm(); };
  int best = cand.front();
  double best_sig = sig_error(best);
  for (int i : cand) {
    const double a = sig_error(i);
    if (a < best_sig - 1e-6 * in.bl ||
        (a <= best_sig + 1e-6 * in.bl && mirror_error(kp[i]) < mirror_error(kp[best]) - 1e-9 * in.bl)) {
      best = i;
      best_sig = a;
    }
  }
  return best;
}

// Pairs children of j with children of partner(j), top down from the root (its own
// partner); map->partner gets every joint's image.
Status PairJoints(const PairingInputs& in, MirrorMap* map) {
  const Skeleton& sk = in.sk;
  const int n = sk.num_joints();
  map->partner.assign(n, -1);
  map->partner[0] = 0;
  for (int j = 0; j < n; ++j) {
    const int p = map->partner[j];
    if (p < 0 || p < j) continue;  // pairs handled from the smaller index; p < 0 cannot happen (parents first)
    const auto& kj = sk.children(j);
    const auto& kp = sk.children(p);
    std::vector<char> used(kp.size(), 0);
    for (size_t ic = 0; ic < kj.size(); ++ic) {
      const int c = kj[ic];
      if (map->partner[c] >= 0) continue;  // paired already (j is its own partner)
      auto best = ImageAmong(in, c, j, p, kp, used);
      if (!best.ok()) return best.error();
      used[*best] = 1;
      const int q = kp[*best];
      map->partner[c] = q;
      map->partner[q] = c;
      if (j == p && q != c)  // the sibling's slot under j is taken too
        for (size_t i = 0; i < kp.size(); ++i)
          if (kp[i] == c) used[i] = 1;
    }
  }
  return Status::Ok();
}

// map->align: each joint's bones onto the mirror image of its partner's; max_error.
void AlignToPartners(const Skeleton& sk, double bl, MirrorMap* map) {
  const int n = sk.num_joints();
  map->align.assign(n, Eigen::Quaterniond::Identity());
  std::vector<std::vector<std::pair<Vector3d, Vector3d>>> bones(n);
  for (int c = 1; c < n; ++c)
    if (sk.translation_slot(c) < 0)
      bones[sk.parent(c)].emplace_back(sk.joint(c).offset, Reflect(sk.joint(map->partner[c]).offset, map->normal));
  for (int j = 0; j < n; ++j)
    if (sk.joint(j).end_site && sk.joint(map->partner[j]).end_site)
      bones[j].emplace_back(*sk.joint(j).end_site, Reflect(*sk.joint(map->partner[j]).end_site, map->normal));
  for (int j = 0; j < n; ++j) {
    map->align[j] = AlignBones(bones[j], 1e-9 * bl);
    for (const auto& [a, b] : bones[j]) map->max_error = std::max(map->max_error, (map->align[j] * a - b).norm());
  }
}

}  // namespace

Result<MirrorMap> FindMirror(const Skeleton& sk, const Vector3d& up_in, double tolerance) {
  const int n = sk.num_joints();
  const double bl = sk.CharacteristicLength();
  const double tol = tolerance * bl;
  const Vector3d up = up_in.normalized();
  const std::vector<std::string> shape = Shapes(sk);
  std::vector<int> size(n, 1);
  for (int j = n - 1; j > 0; --j) size[sk.parent(j)] += size[j];
  // Rest centroids: used only to take the rest pose's own symmetry plane and to break
  // ties between alike candidates.
  const std::vector<Vector3d> centroid = SubtreeCentroids(sk, size);
  auto normal = MirrorNormal(sk, shape, size, centroid, up, tol);
  if (!normal.ok()) return normal.error();

  MirrorMap map;
  map.normal = *normal;
  MG_RETURN_IF_ERROR(PairJoints(PairingInputs{sk, shape, centroid, *normal, tol, tolerance, bl}, &map));
  for (int j = 0; j < n; ++j) {
    if (map.partner[j] < 0)
      return MakeError(ErrorCode::kFailedPrecondition, "mirror: joint '" + sk.joint(j).name + "' was not paired");
    if (map.partner[j] != j) ++map.pairs;
  }
  map.pairs /= 2;
  if (map.pairs == 0)
    return MakeError(ErrorCode::kFailedPrecondition, "mirror: every joint is its own mirror image: nothing to mirror");
  AlignToPartners(sk, bl, &map);
  return map;
}

Result<Motion> MirrorMotion(const Motion& m, const MirrorMap& map, const std::string& suffix) {
  const Skeleton& sk = m.skeleton();
  const int n = sk.num_joints();
  if (static_cast<int>(map.partner.size()) != n || static_cast<int>(map.align.size()) != n)
    return MakeError(ErrorCode::kInvalidArgument, "mirror: the mirror map is for another skeleton");
  for (int j : sk.translated_joints())
    if (sk.translation_slot(map.partner[j]) < 0)
      return MakeError(ErrorCode::kInvalidArgument, "mirror: joint '" + sk.joint(j).name +
                                                        "' has position channels but its mirror image does not");
  const Vector3d nv = map.normal;
  std::vector<Eigen::Quaterniond> parent_inv(n, Eigen::Quaterniond::Identity());
  std::vector<uint8_t> aligned(n, 0);
  for (int j = 0; j < n; ++j) {
    const int par = sk.parent(j);
    if (par >= 0) parent_inv[j] = map.align[par].conjugate();
    const auto identity = Eigen::Quaterniond::Identity().coeffs();
    aligned[j] = map.align[j].coeffs() != identity || parent_inv[j].coeffs() != identity;
  }
  Motion out(m.skeleton_ptr(), m.frame_time(), m.num_frames());
  for (int f = 0; f < m.num_frames(); ++f) {
    for (int j = 0; j < n; ++j) {
      const Eigen::Quaterniond& q = m.rotation(f, map.partner[j]);
      const Vector3d v = -Reflect(q.vec(), nv);
      const Eigen::Quaterniond sqs(q.w(), v.x(), v.y(), v.z());
      out.rotation(f, j) = aligned[j] ? (parent_inv[j] * sqs * map.align[j]).normalized() : sqs;
    }
    for (int j : sk.translated_joints()) {
      const Vector3d t = Reflect(m.translation(f, sk.translation_slot(map.partner[j])), nv);
      out.translation(f, sk.translation_slot(j)) = aligned[j] ? Vector3d(parent_inv[j] * t) : t;
    }
  }
  out.set_name(m.name() + suffix);
  return out;
}

}  // namespace mg::core
