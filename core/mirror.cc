#include "core/mirror.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>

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

}  // namespace

Result<MirrorMap> FindMirror(const Skeleton& sk, const Vector3d& up_in, double tolerance) {
  const int n = sk.num_joints();
  const double bl = sk.CharacteristicLength();
  const double tol = tolerance * bl;
  const Vector3d up = up_in.normalized();
  const std::vector<std::string> shape = Shapes(sk);
  std::vector<int> size(n, 1);
  for (int j = n - 1; j > 0; --j) size[sk.parent(j)] += size[j];
  // Subtree centroids of the rest pose, relative to the root (the plane passes
  // through it): limbs whose first joint sits at its parent (offset 0, as CMU's
  // hip joints) still differ by where the rest of the limb is.
  const std::vector<Vector3d> rest = sk.RestPositions();
  std::vector<Vector3d> centroid(n, Vector3d::Zero());
  for (int j = n - 1; j >= 0; --j) {
    centroid[j] += rest[j] - rest[0];
    if (j > 0) centroid[sk.parent(j)] += centroid[j];
  }
  for (int j = 0; j < n; ++j) centroid[j] /= size[j];

  // The plane's normal from pairs of same-shape sibling subtrees whose offsets
  // differ (each pair's offset difference, horizontal part, sign-aligned).
  Vector3d normal = Vector3d::Zero();
  Vector3d ref = Vector3d::Zero();
  double best_w = 0;
  std::vector<std::pair<Vector3d, double>> diffs;
  for (int j = 0; j < n; ++j) {
    const auto& kids = sk.children(j);
    for (size_t a = 0; a < kids.size(); ++a)
      for (size_t b = a + 1; b < kids.size(); ++b) {
        const int ca = kids[a], cb = kids[b];
        if (shape[ca] != shape[cb]) continue;
        const Vector3d oa = sk.joint(ca).offset, ob = sk.joint(cb).offset;
        if (std::abs(oa.norm() - ob.norm()) > tol) continue;
        Vector3d d = centroid[ca] - centroid[cb];
        d -= d.dot(up) * up;
        if (d.norm() < tol) continue;
        const double w = size[ca];
        diffs.push_back({d.normalized(), w});
        if (w > best_w) {
          best_w = w;
          ref = d.normalized();
        }
      }
  }
  if (diffs.empty())
    return MakeError(ErrorCode::kFailedPrecondition,
                     "mirror: no pair of matching sibling limbs in the skeleton to take a left-right mirror plane from");
  for (const auto& [d, w] : diffs) normal += (d.dot(ref) >= 0 ? 1.0 : -1.0) * w * d;
  normal.normalize();
  if (std::abs(normal.dot(up)) > 0.1)
    return MakeError(ErrorCode::kFailedPrecondition, "mirror: the skeleton's symmetry plane is not vertical");

  // Pair children of j with children of partner(j), top down.
  MirrorMap map;
  map.normal = normal;
  map.partner.assign(n, -1);
  map.partner[0] = 0;
  for (int j = 0; j < n; ++j) {
    const int p = map.partner[j];
    if (p < 0 || p < j) continue;  // pairs handled from the smaller index; p < 0 cannot happen (parents first)
    const auto& kj = sk.children(j);
    const auto& kp = sk.children(p);
    std::vector<char> used(kp.size(), 0);
    for (int c : kj) {
      if (map.partner[c] >= 0) continue;  // paired already (j is its own partner)
      int best = -1;
      double best_e = tol, best_c = 2 * tol;
      for (size_t i = 0; i < kp.size(); ++i) {
        if (used[i] || shape[kp[i]] != shape[c]) continue;
        // The offsets must mirror (within tolerance); the subtree centroids decide
        // between candidates (a limb whose offset is 0 mirrors onto itself too).
        const double e = (Reflect(sk.joint(c).offset, normal) - sk.joint(kp[i]).offset).norm();
        if (e > tol) continue;
        const double ec = (Reflect(centroid[c], normal) - centroid[kp[i]]).norm();
        if (ec <= best_c) {
          best_c = ec;
          best_e = e;
          best = static_cast<int>(i);
        }
      }
      if (best < 0)
        return MakeError(ErrorCode::kFailedPrecondition,
                         "mirror: joint '" + sk.joint(c).name + "' has no mirror image under '" + sk.joint(p).name +
                             "' (the skeleton is not left-right symmetric within " + std::to_string(tolerance) +
                             " body lengths)");
      used[best] = 1;
      const int q = kp[best];
      map.partner[c] = q;
      map.partner[q] = c;
      map.max_error = std::max(map.max_error, best_e);
      if (sk.joint(c).end_site && sk.joint(q).end_site)
        map.max_error = std::max(map.max_error, (Reflect(*sk.joint(c).end_site, normal) - *sk.joint(q).end_site).norm());
    }
  }
  for (int j = 0; j < n; ++j) {
    if (map.partner[j] < 0)
      return MakeError(ErrorCode::kFailedPrecondition, "mirror: joint '" + sk.joint(j).name + "' was not paired");
    if (map.partner[j] != j) ++map.pairs;
  }
  map.pairs /= 2;
  return map;
}

Result<Motion> MirrorMotion(const Motion& m, const MirrorMap& map, const std::string& suffix) {
  const Skeleton& sk = m.skeleton();
  const int n = sk.num_joints();
  if (static_cast<int>(map.partner.size()) != n)
    return MakeError(ErrorCode::kInvalidArgument, "mirror: the mirror map is for another skeleton");
  for (int j : sk.translated_joints())
    if (sk.translation_slot(map.partner[j]) < 0)
      return MakeError(ErrorCode::kInvalidArgument, "mirror: joint '" + sk.joint(j).name +
                                                        "' has position channels but its mirror image does not");
  const Vector3d nv = map.normal;
  Motion out(m.skeleton_ptr(), m.frame_time(), m.num_frames());
  for (int f = 0; f < m.num_frames(); ++f) {
    for (int j = 0; j < n; ++j) {
      const Eigen::Quaterniond& q = m.rotation(f, map.partner[j]);
      const Vector3d v = -Reflect(q.vec(), nv);
      out.rotation(f, j) = Eigen::Quaterniond(q.w(), v.x(), v.y(), v.z());
    }
    for (int j : sk.translated_joints())
      out.translation(f, sk.translation_slot(j)) = Reflect(m.translation(f, sk.translation_slot(map.partner[j])), nv);
  }
  out.set_name(m.name() + suffix);
  return out;
}

}  // namespace mg::core
