#include "graph/foot_cleanup.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "core/floor_transform.h"
#include "core/kinematics.h"
#include "core/limb_ik.h"
#include "core/rotation.h"
#include "core/runs.h"
#include "core/stitching.h"
#include "graph/motion_quality.h"

namespace mg::graph {
namespace {

constexpr double kReachSlack = 0.98;     // goals beyond this share of the leg length lower the root
constexpr double kFloorQuantile = 0.05;   // per-point floor, as core::DetectContacts
constexpr double kStraightKnee = 0.01;    // knee off the hip-ankle line by less than this share of the leg: straight
constexpr double kBentKnee = 0.05;        // ... by more than this share: clearly bent (kept as the data has it)

double LowQuantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = static_cast<size_t>(std::floor(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

struct Phase {
  int begin = 0, end = 0;             // frames [begin, end) in contact
  int ramp_before = 0, ramp_after = 0;  // frames of blend-in before / blend-out after
};

std::vector<Phase> PhasesOf(const std::vector<uint8_t>& contact, int ramp) {
  std::vector<Phase> phases;
  const int n = static_cast<int>(contact.size());
  for (const core::Run& r : core::RunsOfSet(contact)) phases.push_back(Phase{r.begin, r.end, 0, 0});
  for (size_t p = 0; p < phases.size(); ++p) {
    const int free_before = p == 0 ? phases[p].begin : phases[p].begin - phases[p - 1].end;
    const int free_after = p + 1 == phases.size() ? n - phases[p].end : phases[p + 1].begin - phases[p].end;
    // A gap between two phases is split: the earlier phase's ramp takes the first half.
    phases[p].ramp_before = std::min(ramp, p == 0 ? free_before : free_before - free_before / 2);
    phases[p].ramp_after = std::min(ramp, p + 1 == phases.size() ? free_after : free_after / 2);
  }
  return phases;
}

// Per-foot plan: IK weight and ankle goal (world) per frame.
struct FootPlan {
  core::LimbChain chain;
  int toe = -1;               // a foot joint below the ankle, -1 when none
  bool toe_end_site = false;  // else the ankle's End Site gives the toe direction
  std::vector<double> weight;
  std::vector<Eigen::Vector3d> goal;
};

// Knees bend towards the toes. LimbIk keeps the current bend plane, so a knee
// that is straight or nearly so in the data (common at heel strike in mocap:
// the tiny bend then points anywhere, even backwards) would be bent sideways or
// backwards when the goal comes closer. Such a knee (off the hip-ankle line by
// less than 1% of the leg, or by less than 5% and more than 60 degrees away from
// the toes) is
// first straightened (b's world rotation turns bc
// onto ab; c keeps its world orientation) and the toe direction is given as the
// pole, which LimbIk uses for straight limbs. `pos` / `ori` are the frame's world
// positions / orientations before any edit (a vertical root drop does not change
// the bend).
void StraightenBackwardKnee(const core::Skeleton& sk, const FootPlan& plan, int f,
                            const std::vector<Eigen::Vector3d>& pos, const std::vector<Eigen::Quaterniond>& ori,
                            Eigen::Quaterniond* rot, core::LimbIkOptions* ik) {
  const int nj = sk.num_joints();
  const size_t row = static_cast<size_t>(f) * nj;
  const core::LimbChain& ch = plan.chain;
  const Eigen::Vector3d a = pos[row + ch.a], b = pos[row + ch.b], c = pos[row + ch.c];
  Eigen::Vector3d toe;
  if (plan.toe >= 0) toe = pos[row + plan.toe];
  else if (plan.toe_end_site && sk.joint(ch.c).end_site) toe = c + ori[row + ch.c] * *sk.joint(ch.c).end_site;
  else return;
  const Eigen::Vector3d ac = c - a;
  if (ac.norm() <= 0) return;
  const Eigen::Vector3d u = ac.normalized();
  Eigen::Vector3d pole = toe - c;
  pole -= pole.dot(u) * u;
  if (pole.norm() <= 1e-9 * sk.CharacteristicLength()) return;
  ik->pole = pole;
  Eigen::Vector3d knee = b - a;
  knee -= knee.dot(u) * u;  // where the knee sticks out of the hip-ankle line
  // A clearly forward bend (over ~2 degrees, within 60 degrees of the pole) is
  // kept; a tiny bend's direction is noise. A clear bend (the knee off the line
  // by kBentKnee of the leg, ~11 degrees) is the data's own and is kept whatever
  // the toes do: at toe-off the foot points down and back, so the toe direction
  // says nothing about the knee, and turning a swing leg's knee onto it flips
  // the leg (the blend between the two then swings the foot through the air).
  const double leg = (b - a).norm() + (c - b).norm();
  if (knee.norm() > kBentKnee * leg) return;
  if (knee.dot(pole.normalized()) > 0.5 * knee.norm() && knee.norm() > kStraightKnee * leg) return;
  const Eigen::Vector3d ab = b - a, bc = c - b;
  if (ab.norm() <= 0 || bc.norm() <= 0) return;
  const Eigen::Quaterniond turn = Eigen::Quaterniond::FromTwoVectors(bc, ab);  // world, at b
  const Eigen::Quaterniond& Gb = ori[row + ch.b];
  const Eigen::Quaterniond& Gc = ori[row + ch.c];
  rot[ch.b] = (rot[ch.b] * (Gb.conjugate() * turn * Gb)).normalized();
  rot[ch.c] = (rot[ch.c] * (Gc.conjugate() * turn.conjugate() * Gc)).normalized();
}

Status CheckInputs(const core::Motion* motion, const core::FootJoints& feet, const core::FootContacts& contacts,
                   const FootCleanupOptions& o) {
  if (!motion || motion->num_joints() == 0 || motion->num_frames() == 0)
    return MakeError(ErrorCode::kInvalidArgument, "foot cleanup: empty motion");
  if (!std::isfinite(o.blend_s) || o.blend_s < 0)
    return MakeError(ErrorCode::kInvalidArgument,
                     "foot cleanup: blend_s: expected a finite value >= 0 s, got " + std::to_string(o.blend_s));
  if (!std::isfinite(o.max_root_drop) || o.max_root_drop < 0)
    return MakeError(ErrorCode::kInvalidArgument, "foot cleanup: max_root_drop: expected a finite value >= 0, got " +
                                                      std::to_string(o.max_root_drop));
  if (!std::isfinite(o.acceleration_cap))
    return MakeError(ErrorCode::kInvalidArgument, "foot cleanup: acceleration_cap: expected a finite value, got " +
                                                      std::to_string(o.acceleration_cap));
  if (!std::isfinite(o.pivot_height) || o.pivot_height <= 0)
    return MakeError(ErrorCode::kInvalidArgument, "foot cleanup: pivot_height: expected a finite value > 0, got " +
                                                      std::to_string(o.pivot_height));
  const int nf = motion->num_frames();
  if (contacts.num_frames != nf || static_cast<int>(contacts.contact[0].size()) != nf ||
      static_cast<int>(contacts.contact[1].size()) != nf)
    return MakeError(ErrorCode::kInvalidArgument, "foot cleanup: contact labels cover " +
                                                      std::to_string(contacts.contact[0].size()) + " and " +
                                                      std::to_string(contacts.contact[1].size()) + " frames, expected " +
                                                      std::to_string(nf));
  for (const core::Foot& foot : feet.feet) {
    if (foot.joints.empty()) return MakeError(ErrorCode::kInvalidArgument, "foot cleanup: a foot has no joints");
    for (int j : foot.joints)
      if (j < 0 || j >= motion->num_joints())
        return MakeError(ErrorCode::kInvalidArgument, "foot cleanup: foot joint " + std::to_string(j) +
                                                          " out of range (0.." +
                                                          std::to_string(motion->num_joints() - 1) + ")");
  }
  return Status::Ok();
}

// The frames' world positions and orientations before any edit.
struct WorldPose {
  std::vector<Eigen::Quaterniond> ori;
  std::vector<Eigen::Vector3d> pos;
  int nj = 0;
  const Eigen::Vector3d& P(int f, int j) const { return pos[static_cast<size_t>(f) * nj + j]; }
};

// Contact points of a foot per frame, point-major (pts[i * nf + f]): its joints, then
// the toe End Site.
std::vector<Eigen::Vector3d> ContactPoints(const core::Skeleton& sk, const core::Foot& foot, const WorldPose& w,
                                           int nf, int np) {
  std::vector<Eigen::Vector3d> pts(static_cast<size_t>(np) * nf);
  for (int f = 0; f < nf; ++f) {
    for (int i = 0; i < static_cast<int>(foot.joints.size()); ++i) pts[static_cast<size_t>(i) * nf + f] = w.P(f, foot.joints[i]);
    if (foot.toe_end_site) {
      const int t = foot.toe();
      pts[static_cast<size_t>(np - 1) * nf + f] = w.P(f, t) + w.ori[static_cast<size_t>(f) * w.nj + t] * *sk.joint(t).end_site;
    }
  }
  return pts;
}

// Pivot weights w_i(f) of the contact points, normalised per frame: the lowest point
// above its own floor (a low quantile of its heights) weighs most, falling off with
// exp(-height above the lowest / sigma).
std::vector<double> PivotWeights(const std::vector<Eigen::Vector3d>& pts, int np, int nf, double sigma) {
  std::vector<double> floor(np);
  {
    std::vector<double> h(nf);
    for (int i = 0; i < np; ++i) {
      for (int f = 0; f < nf; ++f) h[f] = pts[static_cast<size_t>(i) * nf + f].y();
      floor[i] = LowQuantile(h, kFloorQuantile);
    }
  }
  std::vector<double> w(static_cast<size_t>(np) * nf);
  for (int f = 0; f < nf; ++f) {
    double low = INFINITY;
    for (int i = 0; i < np; ++i) low = std::min(low, pts[static_cast<size_t>(i) * nf + f].y() - floor[i]);
    double sum = 0;
    for (int i = 0; i < np; ++i) {
      const double h = pts[static_cast<size_t>(i) * nf + f].y() - floor[i];
      const double v = sigma > 0 ? std::exp(-(h - low) / sigma) : 1.0;
      w[static_cast<size_t>(i) * nf + f] = v;
      sum += v;
    }
    for (int i = 0; i < np; ++i) w[static_cast<size_t>(i) * nf + f] /= sum;
  }
  return w;
}

// The horizontal correction d(f) (x, z) and the IK weight per frame of one foot: in
// each contact phase every point is held at its weighted mean position, d the weighted
// sum of the points' offsets to their targets; ramps continue d linearly and weigh it
// down to 0. Returns d; sets plan->weight and raises *max_correction.
std::vector<Eigen::Vector2d> PhaseCorrections(const std::vector<Phase>& phases, const std::vector<Eigen::Vector3d>& pts,
                                              const std::vector<double>& w, int np, int nf, FootPlan* plan,
                                              double* max_correction) {
  auto xz = [](const Eigen::Vector3d& p) { return Eigen::Vector2d(p.x(), p.z()); };
  std::vector<Eigen::Vector2d> targets(np);
  std::vector<Eigen::Vector2d> d(nf, Eigen::Vector2d::Zero());
  for (const Phase& ph : phases) {
    for (int i = 0; i < np; ++i) {
      Eigen::Vector2d acc = Eigen::Vector2d::Zero();
      double wsum = 0;
      for (int f = ph.begin; f < ph.end; ++f) {
        const double wi = w[static_cast<size_t>(i) * nf + f];
        acc += wi * xz(pts[static_cast<size_t>(i) * nf + f]);
        wsum += wi;
      }
      targets[i] = wsum > 0 ? Eigen::Vector2d(acc / wsum) : xz(pts[static_cast<size_t>(i) * nf + ph.begin]);
    }
    for (int f = ph.begin; f < ph.end; ++f) {
      Eigen::Vector2d df = Eigen::Vector2d::Zero();
      for (int i = 0; i < np; ++i)
        df += w[static_cast<size_t>(i) * nf + f] * (targets[i] - xz(pts[static_cast<size_t>(i) * nf + f]));
      d[f] = df;
      plan->weight[f] = 1.0;
      *max_correction = std::max(*max_correction, df.norm());
    }
    // Ramps: d continues linearly with its slope at the phase end (so the
    // corrected foot's velocity has no jump there: held = 0, then easing out),
    // weighted down to 0 by 1 - smoothstep.
    const bool sloped = ph.end - ph.begin >= 2;
    const Eigen::Vector2d slope_in = sloped ? Eigen::Vector2d(d[ph.begin + 1] - d[ph.begin]) : Eigen::Vector2d::Zero();
    const Eigen::Vector2d slope_out = sloped ? Eigen::Vector2d(d[ph.end - 1] - d[ph.end - 2]) : Eigen::Vector2d::Zero();
    for (int m = 1; m <= ph.ramp_before; ++m) {
      const int f = ph.begin - m;
      d[f] = d[ph.begin] - m * slope_in;
      plan->weight[f] = core::TransitionSmoothstep(static_cast<double>(m) / (ph.ramp_before + 1));
    }
    for (int m = 1; m <= ph.ramp_after; ++m) {
      const int f = ph.end - 1 + m;
      d[f] = d[ph.end - 1] + m * slope_out;
      plan->weight[f] = core::TransitionSmoothstep(static_cast<double>(m) / (ph.ramp_after + 1));
    }
  }
  return d;
}

// The plan of foot k (nullopt when its ankle has no limb chain): IK weight and ankle
// goal per frame. report: phases, max_correction.
std::optional<FootPlan> PlanFoot(const core::Skeleton& sk, const core::Foot& foot, const std::vector<uint8_t>& contact,
                                 const WorldPose& wp, int nf, double sigma, int ramp, FootCleanupReport* report) {
  Result<core::LimbChain> chain = core::FindLimbChain(sk, foot.ankle());
  if (!chain.ok()) return std::nullopt;
  FootPlan plan;
  plan.chain = chain.value();
  if (foot.joints.size() > 1) plan.toe = foot.toe();
  else plan.toe_end_site = foot.toe_end_site;
  plan.weight.assign(nf, 0.0);
  plan.goal.assign(nf, Eigen::Vector3d::Zero());
  const int np = static_cast<int>(foot.joints.size()) + (foot.toe_end_site ? 1 : 0);
  const std::vector<Eigen::Vector3d> pts = ContactPoints(sk, foot, wp, nf, np);
  const std::vector<double> w = PivotWeights(pts, np, nf, sigma);
  const std::vector<Phase> phases = PhasesOf(contact, ramp);
  report->phases += static_cast<int>(phases.size());
  const std::vector<Eigen::Vector2d> d = PhaseCorrections(phases, pts, w, np, nf, &plan, &report->max_correction);
  for (int f = 0; f < nf; ++f) plan.goal[f] = wp.P(f, foot.ankle()) + Eigen::Vector3d(d[f].x(), 0, d[f].y());
  return plan;
}

// Root height: lowers the carrier joint where a goal is out of the leg's reach, by at
// most `cap` (file units), widened and smoothed over the ramp length. Returns the
// largest drop.
double LowerRoot(core::Motion* motion, int carrier, const std::vector<FootPlan>& plans, const WorldPose& wp, int ramp,
                 double cap) {
  const core::Skeleton& sk = motion->skeleton();
  const int nf = motion->num_frames();
  std::vector<double> raw(nf, 0.0);
  for (const FootPlan& plan : plans)
    for (int f = 0; f < nf; ++f) {
      const double wf = plan.weight[f];
      if (wf <= 0) continue;
      const Eigen::Vector3d& a = wp.P(f, plan.chain.a);
      const Eigen::Vector3d& b = wp.P(f, plan.chain.b);
      const Eigen::Vector3d& c = wp.P(f, plan.chain.c);
      const double reach = kReachSlack * ((b - a).norm() + (c - b).norm());
      const Eigen::Vector3d g = c + wf * (plan.goal[f] - c);
      const Eigen::Vector3d ag = g - a;
      const double horizontal2 = ag.x() * ag.x() + ag.z() * ag.z();
      const double vertical = -ag.y();  // hip above goal: positive
      if (ag.squaredNorm() <= reach * reach) continue;
      const double need = vertical - std::sqrt(std::max(reach * reach - horizontal2, 0.0));
      raw[f] = std::max(raw[f], std::clamp(need, 0.0, cap));
    }
  // Widen (running max) then smooth (moving average) over the ramp length.
  const int r = std::max(ramp, 1);
  std::vector<double> widened(nf, 0.0), drop(nf, 0.0);
  for (int f = 0; f < nf; ++f)
    for (int g = std::max(0, f - r); g <= std::min(nf - 1, f + r); ++g) widened[f] = std::max(widened[f], raw[g]);
  for (int f = 0; f < nf; ++f) {
    double sum = 0;
    int count = 0;
    for (int g = f - r; g <= f + r; ++g) {
      sum += widened[std::clamp(g, 0, nf - 1)];
      ++count;
    }
    drop[f] = sum / count;
  }
  const int slot = sk.translation_slot(carrier);
  const int parent = sk.parent(carrier);
  double max_drop = 0;
  for (int f = 0; f < nf; ++f) {
    if (drop[f] <= 0) continue;
    const Eigen::Quaterniond qp =
        parent >= 0 ? wp.ori[static_cast<size_t>(f) * wp.nj + parent] : Eigen::Quaterniond::Identity();
    motion->translation(f, slot) += qp.conjugate() * Eigen::Vector3d(0, -drop[f], 0);
    max_drop = std::max(max_drop, drop[f]);
  }
  return max_drop;
}

// IK of every planned foot, blended in and out by its weight. report:
// frames_corrected, max_residual.
Status SolveFeet(core::Motion* motion, const std::vector<FootPlan>& plans, const WorldPose& wp,
                 FootCleanupReport* report) {
  const core::Skeleton& sk = motion->skeleton();
  const int nf = motion->num_frames();
  for (const FootPlan& plan : plans) {
    core::LimbIkOptions ik;
    ik.keep_end_orientation = true;
    const int joints[3] = {plan.chain.a, plan.chain.b, plan.chain.c};
    for (int f = 0; f < nf; ++f) {
      const double wf = plan.weight[f];
      if (wf <= 0) continue;
      ++report->frames_corrected;
      Eigen::Quaterniond* rot = &motion->rotation(f, 0);
      const Eigen::Vector3d* trans = motion->num_slots() > 0 ? &motion->translation(f, 0) : nullptr;
      Eigen::Quaterniond before[3];
      for (int n = 0; n < 3; ++n) before[n] = rot[joints[n]];
      ik.pole.reset();
      StraightenBackwardKnee(sk, plan, f, wp.pos, wp.ori, rot, &ik);
      Result<core::LimbIkResult> solved = core::LimbIk(sk, plan.chain, plan.goal[f], rot, trans, ik);
      if (!solved.ok()) return solved.error();
      if (solved->bend_axis_b.squaredNorm() > 0) ik.previous_bend_axis_b = solved->bend_axis_b;
      if (wf >= 1.0) {
        report->max_residual = std::max(report->max_residual, solved->residual);
        continue;
      }
      for (int n = 0; n < 3; ++n) rot[joints[n]] = core::Slerp(before[n], rot[joints[n]], wf);
    }
  }
  return Status::Ok();
}

// Root height, then the legs' IK, for the plans as they stand (on the input motion).
// report: max_root_drop, frames_corrected, max_residual (reset first).
Status ApplyPlans(core::Motion* motion, const std::vector<FootPlan>& plans, const WorldPose& wp, int ramp,
                  const FootCleanupOptions& options, FootCleanupReport* report) {
  report->max_root_drop = 0;
  report->frames_corrected = 0;
  report->max_residual = 0;
  const core::Skeleton& sk = motion->skeleton();
  const int carrier = core::CarrierJoint(sk);
  if (options.adjust_root_height && carrier >= 0 && options.max_root_drop > 0 && !plans.empty())
    report->max_root_drop =
        LowerRoot(motion, carrier, plans, wp, ramp, options.max_root_drop * sk.CharacteristicLength());
  return SolveFeet(motion, plans, wp, report);
}

// The acceleration guard (FootCleanupOptions::limit_acceleration).
constexpr int kGuardRounds = 6;       // rounds that halve the weights at an overshooting frame (kGuardKeep)
constexpr int kGuardZeroRounds = 4;   // then rounds that zero them there, before the guard stops (what remains is kept)
constexpr double kGuardKeep = 0.5;    // a halving round keeps this share of the weight at an overshooting frame

constexpr uint8_t kBody = 0x80;  // Overshoots' flag: a joint outside the legs (moved only by the root drop)

// Per joint, the plans it belongs to as a bit set: bit k when it is plan k's hip or
// below it (its leg); a joint in no leg (moved only by the root drop) gets every plan
// and kBody.
std::vector<uint8_t> LegsOfJoints(const core::Skeleton& sk, const std::vector<FootPlan>& plans) {
  const int nj = sk.num_joints();
  const uint8_t all = static_cast<uint8_t>(((1u << plans.size()) - 1) | kBody);
  std::vector<uint8_t> legs(nj, 0);
  for (size_t k = 0; k < plans.size(); ++k) legs[plans[k].chain.a] |= static_cast<uint8_t>(1u << k);
  for (int j = 1; j < nj; ++j) legs[j] |= legs[sk.parent(j)];  // parent(j) < j
  for (int j = 0; j < nj; ++j)
    if (legs[j] == 0) legs[j] = all;
  return legs;
}

// Per frame, the plans to weaken there (bit k: plan k): those whose legs hold a joint
// accelerating beyond `limit` (u/s^2, slack and cap included) at that frame. Counts the frames in *over_frames.
std::vector<uint8_t> Overshoots(const std::vector<Eigen::Vector3d>& pos, int nf, int nj, double dt, double limit,
                                const std::vector<uint8_t>& legs, int* over_frames) {
  std::vector<uint8_t> over(nf, 0);
  const double inv_dt2 = 1.0 / (dt * dt);
  *over_frames = 0;
  for (int f = 1; f + 1 < nf; ++f) {
    for (int j = 0; j < nj; ++j) {
      const size_t i = static_cast<size_t>(f) * nj + j;
      if (JointAccelerationAt(pos, i, nj, inv_dt2) > limit) over[f] |= legs[j];
    }
    *over_frames += over[f] != 0;
  }
  return over;
}

// Lowers plan k's weights around every frame f with bit k in `over`: by the factor
// 1 - (1 - keep) (1 - smoothstep(|g - f| / (w + 1))) at frame g (`keep` at f,
// back to 1 at w + 1 frames away), the smallest factor where dips overlap; w = r for a
// leg joint, 2r for a joint outside the legs (kBody: the root drop at f is widened and
// smoothed from the needs of frames up to 2r away, LowerRoot). Returns the number of
// (plan, frame) weights lowered.
int Weaken(const std::vector<uint8_t>& over, int r, double keep, std::vector<FootPlan>* plans) {
  const int nf = static_cast<int>(over.size());
  int lowered = 0;
  for (size_t k = 0; k < plans->size(); ++k) {
    std::vector<double> factor(nf, 1.0);
    for (int f = 0; f < nf; ++f) {
      // A zeroing round (keep 0) zeroes every plan over f +- (2r + 1), the root drop's reach
      // (LowerRoot: the other foot's need moves the flagged leg too), then eases back over r.
      const bool all = keep <= 0 && over[f];
      if (!(over[f] & (1u << k)) && !all) continue;
      const int flat = all ? 2 * r + 1 : 0;
      const int w = all ? r : over[f] & kBody ? 2 * r : r;
      for (int g = std::max(0, f - flat - w); g <= std::min(nf - 1, f + flat + w); ++g) {
        const double u = static_cast<double>(std::max(0, std::abs(g - f) - flat)) / (w + 1);
        factor[g] = std::min(factor[g], 1 - (1 - keep) * core::TransitionSmoothstep(u));
      }
    }
    std::vector<double>& w = (*plans)[k].weight;
    for (int f = 0; f < nf; ++f) {
      if (factor[f] >= 1 || w[f] <= 0) continue;
      w[f] *= factor[f];
      ++lowered;
    }
  }
  return lowered;
}

// The guard (header, step 6): while some joint of the cleaned motion accelerates
// beyond the input's largest joint acceleration, the plans' weights are lowered around
// those frames (Weaken: halved, then zeroed) and the plans applied again to the input;
// what is left after the last round is kept (guard_gave_up). report: guard_rounds,
// guard_weights, guard_gave_up, and the figures ApplyPlans sets.
Status GuardAccelerations(core::Motion* motion, const core::Motion& input, std::vector<FootPlan>* plans,
                          const WorldPose& wp, int ramp, const FootCleanupOptions& options, FootCleanupReport* report) {
  const core::Skeleton& sk = input.skeleton();
  const int nf = input.num_frames(), nj = input.num_joints();
  const double dt = input.frame_time();
  const std::vector<uint8_t> legs = LegsOfJoints(sk, *plans);
  // One limit for every joint, the input's largest acceleration: the walk's peak may not
  // rise (a limit per joint or per leg is too strict: on cmu/ the guard then stopped the
  // cleanup on many walks, docs/quality.md).
  const double limit = AllowedAcceleration(LargestJointAcceleration(wp.pos, nj, dt), options.acceleration_slack,
                                           options.acceleration_cap);
  for (int round = 0;; ++round) {
    int over_frames = 0;
    const std::vector<uint8_t> over = Overshoots(core::GlobalPositions(*motion), nf, nj, dt, limit, legs, &over_frames);
    if (over_frames == 0) return Status::Ok();
    if (round == kGuardRounds + kGuardZeroRounds) {
      report->guard_gave_up = true;
      return Status::Ok();
    }
    report->guard_rounds = round + 1;
    report->guard_weights += Weaken(over, std::max(ramp, 1), round < kGuardRounds ? kGuardKeep : 0.0, plans);
    *motion = input;
    MG_RETURN_IF_ERROR(ApplyPlans(motion, *plans, wp, ramp, options, report));
  }
}

}  // namespace

Result<FootCleanupReport> CleanupFootSkate(core::Motion* motion, const core::FootJoints& feet,
                                           const core::FootContacts& contacts, const FootCleanupOptions& options) {
  MG_RETURN_IF_ERROR(CheckInputs(motion, feet, contacts, options));
  FootCleanupReport report;
  const core::Skeleton& sk = motion->skeleton();
  const int nf = motion->num_frames();
  const double L = sk.CharacteristicLength();
  const double sigma = options.pivot_height * L;
  const int ramp = static_cast<int>(std::lround(options.blend_s / motion->frame_time()));
  WorldPose wp;
  wp.nj = motion->num_joints();
  wp.pos = core::GlobalPositions(*motion, &wp.ori);

  std::vector<FootPlan> plans;
  for (int k = 0; k < 2; ++k) {
    std::optional<FootPlan> plan = PlanFoot(sk, feet.feet[k], contacts.contact[k], wp, nf, sigma, ramp, &report);
    if (!plan) continue;
    ++report.feet;
    plans.push_back(std::move(*plan));
  }
  if (plans.empty()) return report;
  const core::Motion input = options.limit_acceleration ? *motion : core::Motion();
  MG_RETURN_IF_ERROR(ApplyPlans(motion, plans, wp, ramp, options, &report));
  if (options.limit_acceleration) MG_RETURN_IF_ERROR(GuardAccelerations(motion, input, &plans, wp, ramp, options, &report));
  return report;
}

Result<FootCleanupReport> CleanupFootSkate(core::Motion* motion, const FootCleanupOptions& options) {
  if (!motion || motion->num_joints() == 0 || motion->num_frames() == 0)
    return MakeError(ErrorCode::kInvalidArgument, "foot cleanup: empty motion");
  Result<core::FootJoints> feet = core::DetectFootJoints(motion->skeleton());
  if (!feet.ok()) return FootCleanupReport{};
  Result<core::FootContacts> contacts = core::DetectContacts(*motion, feet.value());
  if (!contacts.ok()) return contacts.error();
  return CleanupFootSkate(motion, feet.value(), contacts.value(), options);
}

}  // namespace mg::graph
