#include "core/limb_ik.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace mg::core {
namespace {

// A rigid transform: x_world = q * x_local + p.
struct Xf {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
};

Xf Mul(const Xf& A, const Xf& B) { return {A.q * B.q, A.p + A.q * B.p}; }

Xf Local(const Skeleton& sk, int j, const Eigen::Quaterniond* rot, const Eigen::Vector3d* trans) {
  const int s = sk.translation_slot(j);
  return {rot[j], s >= 0 ? trans[s] : sk.joint(j).offset};
}

// Transform of joint j relative to ancestor `top` (exclusive; top = -1: world).
// Returns false if `top` is not an ancestor of j.
bool RelativeTransform(const Skeleton& sk, int j, int top, const Eigen::Quaterniond* rot,
                       const Eigen::Vector3d* trans, Xf* out) {
  Xf acc = Local(sk, j, rot, trans);
  int k = sk.parent(j);
  while (k != top) {
    if (k < 0) return false;
    acc = Mul(Local(sk, k, rot, trans), acc);
    k = sk.parent(k);
  }
  *out = acc;
  return true;
}

// Angle between two vectors in [0, pi], accurate near 0 and pi.
double Angle(const Eigen::Vector3d& u, const Eigen::Vector3d& v) { return std::atan2(u.cross(v).norm(), u.dot(v)); }

double AcosClamped(double x) { return std::acos(std::clamp(x, -1.0, 1.0)); }

// Component of v perpendicular to the unit vector u.
Eigen::Vector3d Perp(const Eigen::Vector3d& v, const Eigen::Vector3d& u) { return v - v.dot(u) * u; }

// World rotation R applied at a joint with world orientation G, as a right factor of
// its local rotation (lecture method 1: the axis expressed in the joint's own frame).
Eigen::Quaterniond ToJointFrame(const Eigen::Quaterniond& G, const Eigen::Quaterniond& R) {
  return G.conjugate() * R * G;
}

int LowestWithRotation(const Skeleton& sk, const std::vector<Eigen::Vector3d>& rest, int j, double eps) {
  // j and the ancestors coincident with it: the lowest one with rotation channels.
  for (int k = j; k >= 0 && (rest[k] - rest[j]).norm() <= eps; k = sk.parent(k))
    if (!sk.RotationOrder(k).empty()) return k;
  return j;
}

// First ancestor of j at a different rest position, -1 if none.
int BoneStart(const Skeleton& sk, const std::vector<Eigen::Vector3d>& rest, int j, double eps) {
  int k = sk.parent(j);
  while (k >= 0 && (rest[k] - rest[j]).norm() <= eps) k = sk.parent(k);
  return k;
}

}  // namespace

Result<LimbChain> FindLimbChain(const Skeleton& sk, int end_joint) {
  if (end_joint < 0 || end_joint >= sk.num_joints())
    return MakeError(ErrorCode::kInvalidArgument, "limb chain: joint " + std::to_string(end_joint) +
                                                      " is out of range (0.." + std::to_string(sk.num_joints() - 1) + ")");
  const std::vector<Eigen::Vector3d> rest = sk.RestPositions();
  const double eps = 1e-9 * sk.CharacteristicLength();
  LimbChain ch;
  ch.c = end_joint;
  int b = BoneStart(sk, rest, end_joint, eps);
  if (b >= 0) b = LowestWithRotation(sk, rest, b, eps);
  int a = b >= 0 ? BoneStart(sk, rest, b, eps) : -1;
  if (a >= 0) a = LowestWithRotation(sk, rest, a, eps);
  if (a < 0 || b < 0)
    return MakeError(ErrorCode::kNotFound, "limb chain: joint '" + sk.joint(end_joint).name +
                                               "' has fewer than two non-zero-length bones above it");
  ch.a = a;
  ch.b = b;
  return ch;
}

Result<LimbIkResult> LimbIk(const Skeleton& sk, const LimbChain& ch, const Eigen::Vector3d& target,
                            Eigen::Quaterniond* rot, const Eigen::Vector3d* trans, const LimbIkOptions& opt) {
  const int n = sk.num_joints();
  if (ch.a < 0 || ch.a >= n || ch.b < 0 || ch.b >= n || ch.c < 0 || ch.c >= n)
    return MakeError(ErrorCode::kInvalidArgument, "limb ik: chain joints (" + std::to_string(ch.a) + ", " +
                                                      std::to_string(ch.b) + ", " + std::to_string(ch.c) +
                                                      ") out of range (0.." + std::to_string(n - 1) + ")");
  if (!target.allFinite()) return MakeError(ErrorCode::kInvalidArgument, "limb ik: target is not finite");
  if (opt.pole && !opt.pole->allFinite()) return MakeError(ErrorCode::kInvalidArgument, "limb ik: pole is not finite");
  Xf Ga, a_to_b, b_to_c;
  if (!RelativeTransform(sk, ch.b, ch.a, rot, trans, &a_to_b) || !RelativeTransform(sk, ch.c, ch.b, rot, trans, &b_to_c))
    return MakeError(ErrorCode::kInvalidArgument, "limb ik: expected a chain with '" + sk.joint(ch.a).name +
                                                      "' above '" + sk.joint(ch.b).name + "' above '" +
                                                      sk.joint(ch.c).name + "'");
  RelativeTransform(sk, ch.a, -1, rot, trans, &Ga);
  const Xf Gb = Mul(Ga, a_to_b);
  const Xf Gc = Mul(Gb, b_to_c);
  const Eigen::Vector3d pa = Ga.p, pb = Gb.p, pc = Gc.p;

  const Eigen::Vector3d ab = pb - pa, bc = pc - pb, ac = pc - pa, at = target - pa;
  const double l1 = ab.norm(), l2 = bc.norm(), lac = ac.norm(), lat = at.norm();
  const double L = l1 + l2;
  LimbIkResult res;
  const double lo = std::abs(l1 - l2);
  res.reachable = lat >= lo - 1e-12 * L && lat <= L + 1e-12 * L;

  Eigen::Quaterniond Ra = Eigen::Quaterniond::Identity();  // world rotation at a (step 1)
  Eigen::Quaterniond Rb = Eigen::Quaterniond::Identity();  // world rotation at b (step 1)
  Eigen::Vector3d c1 = pc;                                  // c after step 1
  const bool two_bones = L > 0 && l1 > 1e-12 * L && l2 > 1e-12 * L;
  if (two_bones) {
    // Bend axis: from the current bend plane when there is one.
    const Eigen::Vector3d u_ab = ab / l1;
    Eigen::Vector3d axis = ab.cross(bc);
    if (axis.norm() <= 1e-9 * l1 * l2) {  // straight or folded: the plane is undefined
      axis.setZero();
      if (opt.pole) {
        // The knee moves towards the pole: n = pole_perp x ab (see header).
        const Eigen::Vector3d pp = Perp(*opt.pole, u_ab);
        if (pp.norm() > 1e-9 * opt.pole->norm()) axis = pp.cross(u_ab);
      }
      if (axis.isZero() && opt.previous_bend_axis_b && opt.previous_bend_axis_b->allFinite()) {
        const Eigen::Vector3d w = Perp(Gb.q * *opt.previous_bend_axis_b, u_ab);
        if (w.norm() > 1e-9 * opt.previous_bend_axis_b->norm()) axis = w;
      }
      if (axis.isZero()) {
        int k = 0;
        u_ab.cwiseAbs().minCoeff(&k);
        axis = u_ab.cross(Eigen::Vector3d::Unit(k));
      }
    }
    axis.normalize();
    res.bend_axis_b = Gb.q.conjugate() * axis;

    const double lt = std::clamp(lat, lo, L);
    const double beta = Angle(-ab, bc);
    const double beta1 = AcosClamped((l1 * l1 + l2 * l2 - lt * lt) / (2 * l1 * l2));
    Rb = Eigen::AngleAxisd(beta - beta1, axis);
    // Without a current ac direction (c on a) only the knee moves; step 2 aims the limb.
    if (lac > 1e-12 * L && lt > 1e-12 * L) {
      const double alpha = Angle(ab, ac);
      const double alpha1 = AcosClamped((l1 * l1 + lt * lt - l2 * l2) / (2 * l1 * lt));
      Ra = Eigen::AngleAxisd(alpha - alpha1, axis);
    }
    c1 = pa + Ra * (ab + Rb * bc);
  }

  // Step 2: swing ac1 onto at.
  Eigen::Quaterniond R2 = Eigen::Quaterniond::Identity();
  const Eigen::Vector3d ac1 = c1 - pa;
  if (ac1.norm() > 1e-12 * std::max(L, 1e-300) && lat > 1e-12 * std::max(L, 1e-300))
    R2 = Eigen::Quaterniond::FromTwoVectors(ac1, at);
  const Eigen::Quaterniond Rw = (R2 * Ra).normalized();

  rot[ch.a] = (rot[ch.a] * ToJointFrame(Ga.q, Rw)).normalized();
  if (two_bones) rot[ch.b] = (rot[ch.b] * ToJointFrame(Gb.q, Rb)).normalized();
  if (opt.keep_end_orientation) {
    // c turned by Rw * Rb in the world; undo that in c's own frame.
    rot[ch.c] = (rot[ch.c] * ToJointFrame(Gc.q, (Rw * Rb).conjugate())).normalized();
  }
  res.end_position = pa + R2 * ac1;
  res.residual = (res.end_position - target).norm();
  return res;
}

Result<LimbIkResult> LimbIk(const Skeleton& sk, const LimbChain& ch, const Eigen::Vector3d& target, Pose* pose,
                            const LimbIkOptions& opt) {
  if (pose->rotations.size() != static_cast<size_t>(sk.num_joints()) ||
      pose->translations.size() != sk.translated_joints().size())
    return MakeError(ErrorCode::kInvalidArgument,
                     "limb ik: expected a pose with " + std::to_string(sk.num_joints()) + " rotations and " +
                         std::to_string(sk.translated_joints().size()) + " translations, got " +
                         std::to_string(pose->rotations.size()) + " and " + std::to_string(pose->translations.size()));
  return LimbIk(sk, ch, target, pose->rotations.data(), pose->translations.data(), opt);
}

}  // namespace mg::core
