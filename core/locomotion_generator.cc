#include "core/locomotion_generator.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/format.h"
#include "core/rotation.h"

namespace mg::core {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

enum JointId {
  kHips, kLUpLeg, kLLeg, kLFoot, kLToe, kRUpLeg, kRLeg, kRFoot, kRToe, kSpine, kChest, kNeck, kHead,
  kLShoulder, kLArm, kLForeArm, kLHand, kRShoulder, kRArm, kRForeArm, kRHand, kNumJoints
};

// Body dimensions, cm.
constexpr double kHipHalfWidth = 9.0;   // hip joint lateral offset from Hips
constexpr double kHipDrop = 6.0;        // hip joint below Hips
constexpr double kThigh = 42.0;
constexpr double kShin = 42.0;
constexpr double kAnkleHeight = 7.0;    // ankle above the floor with the foot flat
constexpr double kFootHalfSpacing = 8.0;  // footprint centre from the body path, sideways
// Gait shape.
constexpr double kDuty = 0.6;           // share of a cycle a foot is planted
constexpr double kStandHips = 96.0;     // hips height standing (knees barely bent)
constexpr double kWalkDrop = 6.0;       // mean hips drop at full walking speed
constexpr double kBob = 1.8;            // hips bob amplitude at full speed (two per cycle)
constexpr double kSway = 2.5;           // hips sideways sway towards the planted foot
constexpr double kPelvisYaw = 6.0 * kDeg;
constexpr double kPelvisRoll = 3.0 * kDeg;
constexpr double kChestYaw = 4.0 * kDeg;
constexpr double kLean = 3.0 * kDeg;
constexpr double kArmSwing = 15.0 * kDeg;
constexpr double kArmDown = 80.0 * kDeg;  // upper arm from horizontal (T-pose) towards the body
constexpr double kLift = 11.0;          // swing ankle lift at a full step
constexpr double kReach = 0.985 * (kThigh + kShin);  // hip-to-ankle distance the IK may use
constexpr double kPathStep = 1.0 / 480.0;  // path integration step, s
constexpr double kMaxFps = 1000.0;
constexpr double kMaxSeconds = 600.0;

Joint MakeJoint(const char* name, int parent, Eigen::Vector3d offset) {
  Joint j;
  j.name = name;
  j.parent = parent;
  j.offset = offset;
  j.channels = {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation};
  return j;
}

SkeletonPtr BuildSkeleton() {
  std::vector<Joint> j(kNumJoints);
  j[kHips] = MakeJoint("Hips", -1, {0, 0, 0});
  j[kHips].channels = {Channel::kXposition, Channel::kYposition, Channel::kZposition,
                       Channel::kZrotation, Channel::kXrotation, Channel::kYrotation};
  j[kLUpLeg] = MakeJoint("LeftUpLeg", kHips, {kHipHalfWidth, -kHipDrop, 0});
  j[kLLeg] = MakeJoint("LeftLeg", kLUpLeg, {0, -kThigh, 0});
  j[kLFoot] = MakeJoint("LeftFoot", kLLeg, {0, -kShin, 0});
  j[kLToe] = MakeJoint("LeftToe", kLFoot, {0, -kAnkleHeight, 12});
  j[kLToe].end_site = Eigen::Vector3d(0, 0, 6);
  j[kRUpLeg] = MakeJoint("RightUpLeg", kHips, {-kHipHalfWidth, -kHipDrop, 0});
  j[kRLeg] = MakeJoint("RightLeg", kRUpLeg, {0, -kThigh, 0});
  j[kRFoot] = MakeJoint("RightFoot", kRLeg, {0, -kShin, 0});
  j[kRToe] = MakeJoint("RightToe", kRFoot, {0, -kAnkleHeight, 12});
  j[kRToe].end_site = Eigen::Vector3d(0, 0, 6);
  j[kSpine] = MakeJoint("Spine", kHips, {0, 10, 0});
  j[kChest] = MakeJoint("Chest", kSpine, {0, 18, 0});
  j[kNeck] = MakeJoint("Neck", kChest, {0, 22, 0});
  j[kHead] = MakeJoint("Head", kNeck, {0, 9, 0});
  j[kHead].end_site = Eigen::Vector3d(0, 18, 0);
  j[kLShoulder] = MakeJoint("LeftShoulder", kChest, {4, 17, 0});
  j[kLArm] = MakeJoint("LeftArm", kLShoulder, {13, 0, 0});
  j[kLForeArm] = MakeJoint("LeftForeArm", kLArm, {28, 0, 0});
  j[kLHand] = MakeJoint("LeftHand", kLForeArm, {25, 0, 0});
  j[kLHand].end_site = Eigen::Vector3d(18, 0, 0);
  j[kRShoulder] = MakeJoint("RightShoulder", kChest, {-4, 17, 0});
  j[kRArm] = MakeJoint("RightArm", kRShoulder, {-13, 0, 0});
  j[kRForeArm] = MakeJoint("RightForeArm", kRArm, {-28, 0, 0});
  j[kRHand] = MakeJoint("RightHand", kRForeArm, {-25, 0, 0});
  j[kRHand].end_site = Eigen::Vector3d(-18, 0, 0);
  auto sk = Skeleton::Create(std::move(j));
  // The joint table above is fixed and valid; Create cannot fail on it.
  return std::make_shared<const Skeleton>(std::move(sk).value());
}

double SmoothStep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

Eigen::Vector2d Forward2(double heading) { return {std::sin(heading), std::cos(heading)}; }
Eigen::Vector2d Left2(double heading) { return {std::cos(heading), -std::sin(heading)}; }
Eigen::Quaterniond Rx(double a) { return Eigen::Quaterniond(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX())); }
Eigen::Quaterniond Ry(double a) { return Eigen::Quaterniond(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY())); }
Eigen::Quaterniond Rz(double a) { return Eigen::Quaterniond(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ())); }

// Planned body path on the floor: speed factor s(t) in [0, 1] (share of cruising
// speed), heading and position, sampled every kPathStep from t0.
class BodyPath {
 public:
  BodyPath(const WalkSpec& spec, double cruise_speed, double t_begin, double t_end)
      : spec_(spec), speed_(cruise_speed), t0_(t_begin) {
    const int n0 = static_cast<int>(std::ceil(-t_begin / kPathStep));   // samples before t = 0
    const int n1 = static_cast<int>(std::ceil(t_end / kPathStep));      // samples after t = 0
    t0_ = -n0 * kPathStep;
    pos_.resize(n0 + n1 + 1);
    heading_.resize(pos_.size());
    pos_[n0] = Eigen::Vector2d::Zero();
    heading_[n0] = 0.0;
    for (int i = n0; i < n0 + n1; ++i) Advance(i, i + 1, t0_ + i * kPathStep, kPathStep);
    for (int i = n0; i > 0; --i) Advance(i, i - 1, t0_ + i * kPathStep, -kPathStep);
  }

  double SpeedFactor(double t) const {
    if (!spec_.start_stop) return 1.0;
    const double d = spec_.seconds, stand = 0.15 * d, ramp = 0.2 * d;
    if (t < stand + ramp) return SmoothStep((t - stand) / ramp);
    return 1.0 - SmoothStep((t - (d - stand - ramp)) / ramp);
  }
  double TurnRate(double t) const { return spec_.turn_rate_deg_s * kDeg * (spec_.start_stop ? SpeedFactor(t) : 1.0); }

  Eigen::Vector2d Position(double t) const { return Lerp(pos_, t); }
  double Heading(double t) const { return Lerp(heading_, t); }

 private:
  void Advance(int from, int to, double t, double dt) {
    const double mid = t + 0.5 * dt;
    const double w = TurnRate(mid);
    heading_[to] = heading_[from] + w * dt;
    pos_[to] = pos_[from] + speed_ * SpeedFactor(mid) * dt * Forward2(heading_[from] + 0.5 * w * dt);
  }
  template <class T>
  T Lerp(const std::vector<T>& v, double t) const {
    const double x = std::clamp((t - t0_) / kPathStep, 0.0, static_cast<double>(v.size() - 1));
    const size_t i = std::min(static_cast<size_t>(x), v.size() - 2);
    const double a = x - static_cast<double>(i);
    return v[i] * (1.0 - a) + v[i + 1] * a;
  }

  WalkSpec spec_;
  double speed_;
  double t0_;
  std::vector<Eigen::Vector2d> pos_;
  std::vector<double> heading_;
};

struct FootTarget {
  Eigen::Vector3d ankle;  // world, cm
  double heading = 0;     // foot yaw
  double pitch = 0;       // toes down > 0 (rotation about the foot's X axis)
  bool planted = false;
};

// Foot k (0 left, 1 right) at time t. Stance n of foot k is centred on
// t = (n + k / 2) * period; its footprint lies under the body path then.
FootTarget FootAt(const BodyPath& path, int k, double t, double period) {
  const double side = k == 0 ? 1.0 : -1.0;
  auto footprint = [&](double n, Eigen::Vector2d* xz, double* heading) {
    const double tc = (n + 0.5 * k) * period;
    *heading = path.Heading(tc);
    *xz = path.Position(tc) + side * kFootHalfSpacing * Left2(*heading);
  };
  const double u = t / period - 0.5 * k;
  const double n = std::round(u);
  const double half = 0.5 * kDuty;
  FootTarget out;
  Eigen::Vector2d xz;
  if (std::abs(u - n) <= half) {
    footprint(n, &xz, &out.heading);
    out.ankle = Eigen::Vector3d(xz.x(), kAnkleHeight, xz.y());
    out.planted = true;
    return out;
  }
  const double from = u - n > half ? n : n - 1;
  const double s = (u - from - half) / (1.0 - kDuty);  // 0..1 through the swing
  Eigen::Vector2d a, b;
  double ha, hb;
  footprint(from, &a, &ha);
  footprint(from + 1, &b, &hb);
  const double sigma = s - std::sin(2 * kPi * s) / (2 * kPi);  // zero speed at both ends
  const double step = (b - a).norm();
  const double scale = std::clamp(step / 30.0, 0.0, 1.0);
  xz = a + (b - a) * sigma;
  out.ankle = Eigen::Vector3d(xz.x(), kAnkleHeight + kLift * scale * std::sin(kPi * s), xz.y());
  out.heading = ha + (hb - ha) * sigma;
  out.pitch = 20.0 * kDeg * std::clamp(step / 60.0, 0.0, 1.0) * std::sin(2 * kPi * s);
  return out;
}

struct LegSolution {
  Eigen::Quaterniond thigh, shin, foot;  // world orientations
};

// Two-bone IK: hip joint at `hip`, ankle wanted at foot.ankle, knee bending
// towards the foot's forward direction. Out-of-reach targets are approached along
// the hip-ankle line.
LegSolution SolveLeg(const Eigen::Vector3d& hip, const FootTarget& foot, const Eigen::Quaterniond& pelvis) {
  Eigen::Vector3d to_ankle = foot.ankle - hip;
  double d = to_ankle.norm();
  const Eigen::Vector3d u = d > 1e-9 ? Eigen::Vector3d(to_ankle / d) : Eigen::Vector3d(0, -1, 0);
  d = std::clamp(d, std::abs(kThigh - kShin) + 1e-3, 0.9999 * (kThigh + kShin));
  const Eigen::Vector3d forward(std::sin(foot.heading), 0, std::cos(foot.heading));
  Eigen::Vector3d pole = forward - forward.dot(u) * u;
  if (pole.norm() < 1e-6) pole = pelvis * Eigen::Vector3d::UnitZ() - (pelvis * Eigen::Vector3d::UnitZ()).dot(u) * u;
  pole.normalize();
  const double a = (kThigh * kThigh - kShin * kShin + d * d) / (2 * d);
  const double b = std::sqrt(std::max(0.0, kThigh * kThigh - a * a));
  const Eigen::Vector3d knee = hip + a * u + b * pole;
  const Eigen::Vector3d ankle = hip + d * u;
  auto frame = [&](const Eigen::Vector3d& up) {
    const Eigen::Vector3d y = up.normalized();
    Eigen::Vector3d z = pole - pole.dot(y) * y;
    z.normalize();
    Eigen::Matrix3d r;
    r.col(0) = y.cross(z);
    r.col(1) = y;
    r.col(2) = z;
    return Eigen::Quaterniond(r).normalized();
  };
  LegSolution s;
  s.thigh = frame(hip - knee);    // bones point down their -Y axis in the rest pose
  s.shin = frame(knee - ankle);
  s.foot = YawRotation(foot.heading) * Rx(foot.pitch);
  return s;
}

// Running max over +-w frames, then a box blur of +-w frames: a smooth curve that
// is >= the input everywhere.
std::vector<double> SmoothUpperEnvelope(const std::vector<double>& v, int w) {
  const int n = static_cast<int>(v.size());
  std::vector<double> mx(n), out(n);
  for (int i = 0; i < n; ++i) {
    double m = 0.0;
    for (int k = std::max(0, i - w); k <= std::min(n - 1, i + w); ++k) m = std::max(m, v[k]);
    mx[i] = m;
  }
  for (int i = 0; i < n; ++i) {
    double sum = 0.0;
    for (int k = i - w; k <= i + w; ++k) sum += mx[std::clamp(k, 0, n - 1)];
    out[i] = sum / (2 * w + 1);
  }
  return out;
}

std::string RateName(double r) { return std::abs(r - std::round(r)) < 1e-9 ? Fixed(r, 0) : General(r); }

}  // namespace

SkeletonPtr LocomotionSkeleton() {
  static const SkeletonPtr skeleton = BuildSkeleton();
  return skeleton;
}

Motion GenerateWalk(const WalkSpec& spec, const LocomotionOptions& opt) {
  const LocomotionOptions defaults;
  auto valid = [](double v) { return v > 0 && std::isfinite(v); };
  const double fps = valid(opt.fps) ? std::min(opt.fps, kMaxFps) : defaults.fps;
  const double period = valid(opt.gait_period_s) ? std::clamp(opt.gait_period_s, 0.4, 4.0) : defaults.gait_period_s;
  const double stride = valid(opt.stride_cm) ? std::min(opt.stride_cm, 250.0) : defaults.stride_cm;
  WalkSpec s = spec;
  s.seconds = valid(s.seconds) ? std::min(s.seconds, kMaxSeconds) : defaults.clip_seconds;
  const int nf = std::max(2, static_cast<int>(std::lround(s.seconds * fps)) + 1);
  s.seconds = (nf - 1) / fps;
  const double dt = 1.0 / fps;

  const BodyPath path(s, stride / period, -2.0 * period, s.seconds + 2.0 * period);
  const SkeletonPtr sk = LocomotionSkeleton();
  Motion m(sk, dt, nf);
  m.set_name(s.name);

  // Pass 1: everything but the hips height; how far the hips must come down so
  // both ankles stay within reach.
  std::vector<Eigen::Vector2d> hips_xz(nf);
  std::vector<Eigen::Quaterniond> pelvis(nf);
  std::vector<double> hips_y(nf), deficit(nf);
  std::vector<FootTarget> feet(2 * nf);
  for (int f = 0; f < nf; ++f) {
    const double t = f * dt;
    const double phi = t / period - std::floor(t / period);
    const double sp = path.SpeedFactor(t);
    const double h = path.Heading(t);
    hips_xz[f] = path.Position(t) + kSway * sp * std::cos(2 * kPi * phi) * Left2(h);
    const double pelvis_yaw = -kPelvisYaw * sp * std::cos(2 * kPi * (phi - 0.7));
    pelvis[f] = YawRotation(h + pelvis_yaw) * Rz(kPelvisRoll * sp * std::cos(2 * kPi * phi));
    hips_y[f] = kStandHips - kWalkDrop * sp + kBob * sp * std::cos(4 * kPi * phi);
    for (int k = 0; k < 2; ++k) {
      const FootTarget ft = FootAt(path, k, t, period);
      feet[2 * f + k] = ft;
      const Eigen::Vector3d off = pelvis[f] * Eigen::Vector3d(k == 0 ? kHipHalfWidth : -kHipHalfWidth, -kHipDrop, 0);
      const Eigen::Vector2d horizontal(hips_xz[f].x() + off.x() - ft.ankle.x(), hips_xz[f].y() + off.z() - ft.ankle.z());
      const double dh = horizontal.norm();
      const double highest = ft.ankle.y() + std::sqrt(std::max(0.0, kReach * kReach - dh * dh)) - off.y();
      deficit[f] = std::max(deficit[f], hips_y[f] - highest);
    }
  }
  const std::vector<double> lower = SmoothUpperEnvelope(deficit, std::max(1, static_cast<int>(std::lround(0.12 * fps))));

  // Pass 2: pose every joint.
  for (int f = 0; f < nf; ++f) {
    const double t = f * dt;
    const double phi = t / period - std::floor(t / period);
    const double sp = path.SpeedFactor(t);
    const double h = path.Heading(t);
    const Eigen::Vector3d hips(hips_xz[f].x(), hips_y[f] - lower[f], hips_xz[f].y());
    m.translation(f, 0) = hips;
    m.rotation(f, kHips) = pelvis[f];

    // Legs.
    for (int k = 0; k < 2; ++k) {
      const int upleg = k == 0 ? kLUpLeg : kRUpLeg;
      const Eigen::Vector3d hip = hips + pelvis[f] * sk->joint(upleg).offset;
      const LegSolution leg = SolveLeg(hip, feet[2 * f + k], pelvis[f]);
      m.rotation(f, upleg) = (pelvis[f].conjugate() * leg.thigh).normalized();
      m.rotation(f, upleg + 1) = (leg.thigh.conjugate() * leg.shin).normalized();
      m.rotation(f, upleg + 2) = (leg.shin.conjugate() * leg.foot).normalized();
      m.rotation(f, upleg + 3) = Eigen::Quaterniond::Identity();
    }

    // Trunk: desired world orientations, then locals through the parents.
    const double pelvis_rel = -kPelvisYaw * sp * std::cos(2 * kPi * (phi - 0.7));
    const double chest_rel = kChestYaw * sp * std::cos(2 * kPi * (phi - 0.7));
    const double lean = kLean * sp;
    const double breath = 0.8 * kDeg * std::sin(2 * kPi * t / 3.7);
    const double look = 0.2 * path.TurnRate(t);  // the head looks a little into a turn
    const Eigen::Quaterniond spine_w = YawRotation(h + 0.5 * (pelvis_rel + chest_rel)) * Rx(0.5 * lean);
    const Eigen::Quaterniond chest_w = YawRotation(h + chest_rel) * Rx(lean + breath);
    const Eigen::Quaterniond neck_w = YawRotation(h + 0.4 * chest_rel + 0.5 * look) * Rx(0.3 * lean);
    const Eigen::Quaterniond head_w = YawRotation(h + look) * Rx(-0.5 * breath);
    m.rotation(f, kSpine) = (pelvis[f].conjugate() * spine_w).normalized();
    m.rotation(f, kChest) = (spine_w.conjugate() * chest_w).normalized();
    m.rotation(f, kNeck) = (chest_w.conjugate() * neck_w).normalized();
    m.rotation(f, kHead) = (neck_w.conjugate() * head_w).normalized();

    // Arms (relative to the chest): hang down, swing opposite to the legs, elbows bent.
    const double swing_l = kArmSwing * sp * std::cos(2 * kPi * (phi - 0.2)) + 2.0 * kDeg * sp;
    const double swing_r = kArmSwing * sp * std::cos(2 * kPi * (phi - 0.7)) + 2.0 * kDeg * sp;
    const double elbow_l = (12.0 + 8.0 * sp) * kDeg + 0.4 * std::max(0.0, swing_l);
    const double elbow_r = (12.0 + 8.0 * sp) * kDeg + 0.4 * std::max(0.0, swing_r);
    m.rotation(f, kLShoulder) = Eigen::Quaterniond::Identity();
    m.rotation(f, kRShoulder) = Eigen::Quaterniond::Identity();
    m.rotation(f, kLArm) = (Rx(-swing_l) * Rz(-kArmDown)).normalized();
    m.rotation(f, kRArm) = (Rx(-swing_r) * Rz(kArmDown)).normalized();
    m.rotation(f, kLForeArm) = Ry(-elbow_l);
    m.rotation(f, kRForeArm) = Ry(elbow_r);
    m.rotation(f, kLHand) = Rz(-8.0 * kDeg);
    m.rotation(f, kRHand) = Rz(8.0 * kDeg);
  }
  return m;
}

std::vector<Motion> GenerateLocomotionSet(const LocomotionOptions& options) {
  const LocomotionOptions defaults;
  LocomotionOptions opt = options;
  if (!(opt.clip_seconds > 0) || !std::isfinite(opt.clip_seconds)) opt.clip_seconds = defaults.clip_seconds;
  if (!(opt.start_stop_seconds > 0) || !std::isfinite(opt.start_stop_seconds))
    opt.start_stop_seconds = defaults.start_stop_seconds;
  std::vector<Motion> out;
  out.push_back(GenerateWalk({"walk_straight", 0.0, false, opt.clip_seconds}, opt));
  for (double r : opt.turn_rates_deg_s) {
    if (!std::isfinite(r) || r == 0) continue;
    const double a = std::abs(r);
    out.push_back(GenerateWalk({"walk_left_" + RateName(a), a, false, opt.clip_seconds}, opt));
    out.push_back(GenerateWalk({"walk_right_" + RateName(a), -a, false, opt.clip_seconds}, opt));
  }
  if (opt.include_start_stop) out.push_back(GenerateWalk({"walk_start_stop", 0.0, true, opt.start_stop_seconds}, opt));
  return out;
}

}  // namespace mg::core
