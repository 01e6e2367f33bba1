#include "core/relayout.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <numbers>
#include <optional>
#include <unordered_map>
#include <utility>

#include "core/body_analysis.h"
#include "core/kinematics.h"
#include "core/source_layout.h"

namespace mg::core {
namespace {

// The working form of a relayout: every joint's local rotation and full local
// translation (position channels, or OFFSET) per frame, frames x joints. Invariant
// between steps: for a joint without position channels the translation equals its
// OFFSET at every frame, and for a joint with position channels on some axes only, the
// other axes equal the OFFSET's (what the BVH reader restores). Steps keep it by
// transforming OFFSETs exactly like translations and by adding channels where a
// transform mixes axes.
struct Layout {
  std::vector<Joint> joints;
  int frames = 0;
  std::vector<Eigen::Quaterniond> rot;
  std::vector<Eigen::Vector3d> trans;
  std::vector<int> source;
  Eigen::Matrix3d world_rotation = Eigen::Matrix3d::Identity();
  double world_scale = 1.0;

  int num_joints() const { return static_cast<int>(joints.size()); }
  Eigen::Quaterniond& R(int f, int j) { return rot[static_cast<size_t>(f) * joints.size() + j]; }
  Eigen::Vector3d& T(int f, int j) { return trans[static_cast<size_t>(f) * joints.size() + j]; }
};

Layout FromMotion(const Motion& m) {
  Layout L;
  L.joints = m.skeleton().joints();
  L.frames = m.num_frames();
  const int nj = m.num_joints();
  L.rot.resize(static_cast<size_t>(L.frames) * nj);
  L.trans.resize(L.rot.size());
  for (int f = 0; f < L.frames; ++f)
    for (int j = 0; j < nj; ++j) {
      L.R(f, j) = m.rotation(f, j);
      L.T(f, j) = m.LocalTranslation(f, j);
    }
  L.source.resize(nj);
  for (int j = 0; j < nj; ++j) L.source[j] = j;
  return L;
}

Result<Motion> ToMotion(Layout L, const Motion& like) {
  auto sk = Skeleton::Create(L.joints);  // a copy: L.R / L.T index by L.joints.size()
  if (!sk.ok()) return MakeError(ErrorCode::kInternal, "relayout: " + sk.error().message);
  auto skeleton = std::make_shared<const Skeleton>(std::move(sk).value());
  Motion out(skeleton, like.frame_time(), L.frames);
  out.set_name(like.name());
  const int nj = skeleton->num_joints();
  for (int f = 0; f < L.frames; ++f)
    for (int j = 0; j < nj; ++j) {
      out.rotation(f, j) = L.R(f, j);
      const int s = skeleton->translation_slot(j);
      if (s >= 0) out.translation(f, s) = L.T(f, j);
    }
  return out;
}

// SplitMix64: a small portable generator, so a seed gives the same layout everywhere
// (std distributions differ between standard libraries).
struct Rng {
  uint64_t state;
  uint64_t Next() {
    uint64_t z = (state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }  // [0, 1)
  int Below(int n) { return static_cast<int>(Next() % static_cast<uint64_t>(n)); }
  template <class T>
  void Shuffle(std::vector<T>& v) {
    for (int i = static_cast<int>(v.size()) - 1; i > 0; --i) std::swap(v[i], v[Below(i + 1)]);
  }
  Eigen::Quaterniond Rotation() {  // uniform on SO(3) (Shoemake)
    const double u1 = Uniform(), u2 = 2 * std::numbers::pi * Uniform(), u3 = 2 * std::numbers::pi * Uniform();
    const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
    return Eigen::Quaterniond(a * std::sin(u2), a * std::cos(u2), b * std::sin(u3), b * std::cos(u3)).normalized();
  }
};

Channel PositionChannel(int axis) { return static_cast<Channel>(axis); }
Channel RotationChannel(int axis) { return static_cast<Channel>(3 + axis); }

int CountRotations(const Joint& j) {
  return static_cast<int>(std::count_if(j.channels.begin(), j.channels.end(), IsRotation));
}
int CountPositions(const Joint& j) { return static_cast<int>(j.channels.size()) - CountRotations(j); }

// Completes a joint's rotation channels to 3 (its axes in listed order, then the missing
// ones), inserted after its last rotation channel (at the end when it has none). The
// rotation values need no change: the writer expresses them in the new order.
void PromoteRotations(Joint& j) {
  if (CountRotations(j) == 3) return;
  bool has[3] = {false, false, false};
  size_t insert_at = j.channels.size();
  for (size_t i = 0; i < j.channels.size(); ++i)
    if (IsRotation(j.channels[i])) {
      has[ChannelAxis(j.channels[i])] = true;
      insert_at = i + 1;
    }
  std::vector<Channel> extra;
  for (int a = 0; a < 3; ++a)
    if (!has[a]) extra.push_back(RotationChannel(a));
  j.channels.insert(j.channels.begin() + static_cast<std::ptrdiff_t>(insert_at), extra.begin(), extra.end());
}

// Completes position channels on some axes to all three (after the last one). A joint
// without position channels is left alone: its translation is its OFFSET.
void PromotePositions(Joint& j) {
  const int n = CountPositions(j);
  if (n == 0 || n == 3) return;
  bool has[3] = {false, false, false};
  size_t insert_at = 0;
  for (size_t i = 0; i < j.channels.size(); ++i)
    if (!IsRotation(j.channels[i])) {
      has[ChannelAxis(j.channels[i])] = true;
      insert_at = i + 1;
    }
  std::vector<Channel> extra;
  for (int a = 0; a < 3; ++a)
    if (!has[a]) extra.push_back(PositionChannel(a));
  j.channels.insert(j.channels.begin() + static_cast<std::ptrdiff_t>(insert_at), extra.begin(), extra.end());
}

std::string UniqueName(const std::vector<Joint>& joints, const std::string& base) {
  auto taken = [&](const std::string& n) {
    return std::any_of(joints.begin(), joints.end(), [&](const Joint& j) { return j.name == n; });
  };
  if (!taken(base)) return base;
  for (int k = 2;; ++k)
    if (!taken(base + std::to_string(k))) return base + std::to_string(k);
}

void StaticRoot(Layout& L) {
  Joint root;
  root.name = UniqueName(L.joints, "ROOT");
  root.parent = -1;
  root.offset = Eigen::Vector3d::Zero();
  root.channels = {Channel::kXposition, Channel::kYposition, Channel::kZposition,
                   Channel::kZrotation, Channel::kYrotation, Channel::kXrotation};
  const int n = L.num_joints();
  std::vector<Joint> joints;
  joints.reserve(n + 1);
  joints.push_back(std::move(root));
  for (Joint& j : L.joints) {
    j.parent += 1;  // the old root (-1) becomes a child of the new one (0)
    joints.push_back(std::move(j));
  }
  std::vector<Eigen::Quaterniond> rot(static_cast<size_t>(L.frames) * (n + 1));
  std::vector<Eigen::Vector3d> trans(rot.size());
  for (int f = 0; f < L.frames; ++f) {
    const size_t row = static_cast<size_t>(f) * (n + 1);
    rot[row] = Eigen::Quaterniond::Identity();
    trans[row] = Eigen::Vector3d::Zero();
    for (int j = 0; j < n; ++j) {
      rot[row + 1 + j] = L.R(f, j);
      trans[row + 1 + j] = L.T(f, j);
    }
  }
  L.joints = std::move(joints);
  L.rot = std::move(rot);
  L.trans = std::move(trans);
  L.source.insert(L.source.begin(), -1);
}

void AllChannels(Layout& L) {
  for (int j = 0; j < L.num_joints(); ++j) {
    Joint& jt = L.joints[j];
    PromoteRotations(jt);
    std::vector<Channel> channels = {Channel::kXposition, Channel::kYposition, Channel::kZposition};
    for (Channel c : jt.channels)
      if (IsRotation(c)) channels.push_back(c);
    jt.channels = std::move(channels);
    if (L.frames > 0) jt.offset = L.T(0, j);
  }
}

// The largest length in the layout (OFFSETs, End Sites, first-frame translations):
// what "zero length" is measured against.
double LengthScale(Layout& L) {
  double s = 0;
  for (int j = 0; j < L.num_joints(); ++j) {
    s = std::max(s, L.joints[j].offset.norm());
    if (L.joints[j].end_site) s = std::max(s, L.joints[j].end_site->norm());
    if (L.frames > 0 && L.joints[j].parent >= 0) s = std::max(s, L.T(0, j).norm());
  }
  return s > 0 ? s : 1.0;
}

void ChangeJointFrames(Layout& L, const std::vector<Eigen::Quaterniond>& C);

void BoneX(Layout& L, Rng& rng) {
  const int n = L.num_joints();
  const double tiny = 1e-9 * LengthScale(L);
  std::vector<std::vector<int>> children(n);
  for (int j = 1; j < n; ++j) children[L.joints[j].parent].push_back(j);
  std::vector<Eigen::Quaterniond> C(n);
  for (int j = 0; j < n; ++j) {
    // The bone of j: towards its first child of non-zero length at frame 0 (the child's
    // local translation, which is its OFFSET unless it has position channels), else its
    // End Site.
    std::optional<Eigen::Vector3d> bone;
    for (int k : children[j]) {
      const Eigen::Vector3d t = L.frames > 0 ? L.T(0, k) : L.joints[k].offset;
      if (t.norm() > tiny) {
        bone = t;
        break;
      }
    }
    if (!bone && L.joints[j].end_site && L.joints[j].end_site->norm() > tiny) bone = *L.joints[j].end_site;
    const double twist = 2 * std::numbers::pi * rng.Uniform() - std::numbers::pi;
    const Eigen::Quaterniond random = rng.Rotation();
    C[j] = bone ? Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitX(), *bone) *
                      Eigen::Quaterniond(Eigen::AngleAxisd(twist, Eigen::Vector3d::UnitX()))
                : random;
    C[j].normalize();
  }
  ChangeJointFrames(L, C);
}

// Gives joint j the local frame C[j] (in its old frame): R'_j = C_parent^-1 R_j C_j (C of
// the world = identity), translations / OFFSETs t'_j = C_parent^-1 t_j, End Sites
// C_j^-1 e_j. Every world position stays; joint j's frame in the world becomes O_j C_j.
void ChangeJointFrames(Layout& L, const std::vector<Eigen::Quaterniond>& C) {
  const int n = L.num_joints();
  auto parent_inv = [&](int j) {
    const int p = L.joints[j].parent;
    return p < 0 ? Eigen::Quaterniond::Identity() : C[p].conjugate();
  };
  for (int f = 0; f < L.frames; ++f)
    for (int j = 0; j < n; ++j) {
      const Eigen::Quaterniond pinv = parent_inv(j);
      L.R(f, j) = (pinv * L.R(f, j) * C[j]).normalized();
      L.T(f, j) = pinv * L.T(f, j);
    }
  for (int j = 0; j < n; ++j) {
    Joint& jt = L.joints[j];
    jt.offset = parent_inv(j) * jt.offset;
    if (jt.end_site) jt.end_site = C[j].conjugate() * *jt.end_site;
    PromoteRotations(jt);
    PromotePositions(jt);
  }
}

Eigen::Quaterniond ZUpRotation() {  // +Y -> +Z, +Z -> -Y
  return Eigen::Quaterniond(Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitX()));
}

void ZUp(Layout& L) {
  const Eigen::Quaterniond q = ZUpRotation();
  for (int f = 0; f < L.frames; ++f) {
    L.R(f, 0) = (q * L.R(f, 0)).normalized();
    L.T(f, 0) = q * L.T(f, 0);
  }
  Joint& root = L.joints[0];
  root.offset = q * root.offset;
  PromoteRotations(root);
  PromotePositions(root);
  L.world_rotation = q.toRotationMatrix() * L.world_rotation;
}

void Scale(Layout& L, double s) {
  for (Joint& j : L.joints) {
    j.offset *= s;
    if (j.end_site) *j.end_site *= s;
  }
  for (Eigen::Vector3d& t : L.trans) t *= s;
  L.world_scale *= s;
}

void OrdersRandom(Layout& L, Rng& rng) {
  for (Joint& jt : L.joints) {
    std::vector<Channel> rotations, positions;
    if (CountRotations(jt) >= 2) {
      std::vector<int> axes = {0, 1, 2};
      rng.Shuffle(axes);
      for (int a : axes) rotations.push_back(RotationChannel(a));
    } else {
      for (Channel c : jt.channels)
        if (IsRotation(c)) rotations.push_back(c);
    }
    for (Channel c : jt.channels)
      if (!IsRotation(c)) positions.push_back(c);
    rng.Shuffle(positions);
    const bool positions_first = rng.Below(2) == 0;
    jt.channels = positions_first ? positions : rotations;
    const auto& rest = positions_first ? rotations : positions;
    jt.channels.insert(jt.channels.end(), rest.begin(), rest.end());
  }
}

void Rename(Layout& L, Rng& rng) {
  const int n = L.num_joints();
  std::vector<int> number(n);
  for (int j = 0; j < n; ++j) number[j] = j;
  rng.Shuffle(number);
  const size_t width = std::to_string(std::max(0, n - 1)).size();
  for (int j = 0; j < n; ++j) {
    const std::string digits = std::to_string(number[j]);
    std::string name = "x";
    name.append(width - digits.size(), '0');
    name.append(digits);
    L.joints[j].name = std::move(name);
  }
}

constexpr double kMinScale = 1e-6, kMaxScale = 1e6;

std::string FormatNumber(double v) {
  char buf[32];
  auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc() ? std::string(buf, ptr) : std::to_string(v);
}

// standard: the canonical form of the motion as it is now, its joints traced back to
// the input's through the canonical joints' sources.
Result<bool> Standard(Layout& L, const Motion& like) {
  auto current = ToMotion(L, like);
  if (!current.ok()) return current.error();
  auto analysis = AnalyzeBody({&current.value()});
  if (!analysis.ok()) return MakeError(ErrorCode::kInvalidArgument, "relayout standard: " + analysis.error().message);
  auto canonical = ToCanonical(current.value(), analysis.value());
  if (!canonical.ok()) return MakeError(ErrorCode::kInvalidArgument, "relayout standard: " + canonical.error().message);
  Layout out = FromMotion(canonical->motion);
  for (int j = 0; j < out.num_joints(); ++j) out.source[j] = L.source[canonical->layout.source_of[j]];

  out.world_rotation = canonical->layout.to_y_up.toRotationMatrix() * L.world_rotation;
  out.world_scale = L.world_scale;
  L = std::move(out);
  return true;
}

const char* kKnownKinds = "static-root, all-channels, bone-x, z-up, scale=F, orders=random, rename, standard";

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

}  // namespace

Result<std::vector<RelayoutStep>> ParseRelayoutSpec(std::string_view spec) {
  std::vector<RelayoutStep> steps;
  if (Trim(spec).empty())
    return MakeError(ErrorCode::kInvalidArgument,
                     std::string("relayout: expected a comma-separated list of kinds (") + kKnownKinds + "), got ''");
  size_t begin = 0;
  int index = 0;
  while (begin <= spec.size()) {
    size_t end = spec.find(',', begin);
    if (end == std::string_view::npos) end = spec.size();
    const std::string_view item = Trim(spec.substr(begin, end - begin));
    ++index;
    const std::string where = "relayout: item " + std::to_string(index) + " '" + std::string(item) + "': ";
    RelayoutStep step;
    if (item == "static-root") {
      step.kind = RelayoutKind::kStaticRoot;
    } else if (item == "all-channels") {
      step.kind = RelayoutKind::kAllChannels;
    } else if (item == "bone-x") {
      step.kind = RelayoutKind::kBoneX;
    } else if (item == "z-up") {
      step.kind = RelayoutKind::kZUp;
    } else if (item == "orders=random") {
      step.kind = RelayoutKind::kOrdersRandom;
    } else if (item == "rename") {
      step.kind = RelayoutKind::kRename;
    } else if (item == "standard") {
      step.kind = RelayoutKind::kStandard;
    } else if (item.starts_with("scale=")) {
      const std::string_view number = item.substr(6);
      double v = 0;
      const auto [ptr, ec] = std::from_chars(number.data(), number.data() + number.size(), v);
      if (ec != std::errc() || ptr != number.data() + number.size() || !std::isfinite(v))
        return MakeError(ErrorCode::kInvalidArgument, where + "expected a number after 'scale=', got '" +
                                                          std::string(number) + "'");
      if (!(v >= kMinScale && v <= kMaxScale))
        return MakeError(ErrorCode::kInvalidArgument, where + "expected a scale factor in [" +
                                                          FormatNumber(kMinScale) + ", " + FormatNumber(kMaxScale) +
                                                          "], got " + FormatNumber(v));
      step.kind = RelayoutKind::kScale;
      step.scale = v;
    } else {
      return MakeError(ErrorCode::kInvalidArgument, where + "unknown kind, expected one of " + kKnownKinds);
    }
    steps.push_back(step);
    begin = end + 1;
  }
  return steps;
}

std::string RelayoutStepName(const RelayoutStep& step) {
  switch (step.kind) {
    case RelayoutKind::kStaticRoot: return "static-root";
    case RelayoutKind::kAllChannels: return "all-channels";
    case RelayoutKind::kBoneX: return "bone-x";
    case RelayoutKind::kZUp: return "z-up";
    case RelayoutKind::kScale: return "scale=" + FormatNumber(step.scale);
    case RelayoutKind::kOrdersRandom: return "orders=random";
    case RelayoutKind::kRename: return "rename";
    case RelayoutKind::kStandard: return "standard";
  }
  return "?";
}

std::string RelayoutSpecName(std::span<const RelayoutStep> steps) {
  std::string out;
  for (const RelayoutStep& s : steps) {
    if (!out.empty()) out += ',';
    out += RelayoutStepName(s);
  }
  return out;
}

Result<RelayoutResult> Relayout(const Motion& motion, std::span<const RelayoutStep> steps,
                                const RelayoutOptions& options) {
  if (!motion.skeleton_ptr()) return MakeError(ErrorCode::kInvalidArgument, "relayout: the motion has no skeleton");
  Layout L = FromMotion(motion);
  for (size_t i = 0; i < steps.size(); ++i) {
    const RelayoutStep& step = steps[i];
    // One generator per step, from the seed and the step's position: a step's random
    // choices do not depend on which random steps came before it.
    Rng rng{options.seed * 0x9e3779b97f4a7c15ull + (i + 1) * 0xd1b54a32d192ed03ull};
    switch (step.kind) {
      case RelayoutKind::kStaticRoot: StaticRoot(L); break;
      case RelayoutKind::kAllChannels: AllChannels(L); break;
      case RelayoutKind::kBoneX: BoneX(L, rng); break;
      case RelayoutKind::kZUp: ZUp(L); break;
      case RelayoutKind::kScale:
        if (!(step.scale >= kMinScale && step.scale <= kMaxScale))
          return MakeError(ErrorCode::kInvalidArgument, "relayout: expected a scale factor in [" +
                                                            FormatNumber(kMinScale) + ", " + FormatNumber(kMaxScale) +
                                                            "], got " + FormatNumber(step.scale));
        Scale(L, step.scale);
        break;
      case RelayoutKind::kOrdersRandom: OrdersRandom(L, rng); break;
      case RelayoutKind::kRename: Rename(L, rng); break;
      case RelayoutKind::kStandard:
        if (auto ok = Standard(L, motion); !ok.ok()) return ok.error();
        break;
    }
  }
  RelayoutResult out;
  out.source_joint = L.source;
  out.world_rotation = L.world_rotation;
  out.world_scale = L.world_scale;
  auto m = ToMotion(std::move(L), motion);
  if (!m.ok()) return m.error();
  out.motion = std::move(m).value();
  return out;
}

Result<double> MaxRelayoutError(const Motion& original, const RelayoutResult& result, const Motion& relayouted) {
  const Skeleton& ref = result.motion.skeleton();
  const Skeleton& sk = relayouted.skeleton();
  if (relayouted.num_frames() != original.num_frames())
    return MakeError(ErrorCode::kInvalidArgument, "relayout check: expected " + std::to_string(original.num_frames()) +
                                                      " frames, got " + std::to_string(relayouted.num_frames()));
  if (sk.num_joints() != ref.num_joints())
    return MakeError(ErrorCode::kInvalidArgument, "relayout check: expected " + std::to_string(ref.num_joints()) +
                                                      " joints, got " + std::to_string(sk.num_joints()));
  // Joint k of `relayouted` <-> joint j of the relayout result (by name) <-> source joint.
  std::vector<int> source(sk.num_joints(), -1);
  for (int j = 0; j < ref.num_joints(); ++j) {
    const int k = sk.Find(ref.joint(j).name);
    if (k < 0) return MakeError(ErrorCode::kNotFound, "relayout check: joint '" + ref.joint(j).name + "' is missing");
    if (ref.joint(j).end_site.has_value() != sk.joint(k).end_site.has_value())
      return MakeError(ErrorCode::kInvalidArgument,
                       "relayout check: joint '" + ref.joint(j).name + "' gained or lost its End Site");
    source[k] = result.source_joint[j];
  }
  const Eigen::Matrix3d A = result.world_scale * result.world_rotation;
  double err = 0;
  for (int f = 0; f < original.num_frames(); ++f) {
    const GlobalPose a = ForwardKinematics(original, f);
    const GlobalPose b = ForwardKinematics(relayouted, f);
    for (int k = 0; k < sk.num_joints(); ++k) {
      const int s = source[k];
      if (s < 0) continue;
      err = std::max(err, (A * a.positions[s] - b.positions[k]).norm());
      if (sk.joint(k).end_site && original.skeleton().joint(s).end_site)
        err = std::max(err, (A * EndSitePosition(original.skeleton(), s, a) - EndSitePosition(sk, k, b)).norm());
    }
  }
  return err / result.world_scale;
}

double MaxFrameExtent(const Motion& motion) {
  if (!motion.skeleton_ptr()) return 1.0;
  const Skeleton& sk = motion.skeleton();
  double extent = 0;
  for (int f = 0; f < motion.num_frames(); ++f) {
    const GlobalPose g = ForwardKinematics(motion, f);
    Eigen::Vector3d lo = g.positions[0], hi = g.positions[0];
    for (int j = 0; j < sk.num_joints(); ++j) {
      const Eigen::Vector3d e = EndSitePosition(sk, j, g);
      lo = lo.cwiseMin(g.positions[j]).cwiseMin(e);
      hi = hi.cwiseMax(g.positions[j]).cwiseMax(e);
    }
    extent = std::max(extent, (hi - lo).maxCoeff());
  }
  return extent > 0 && std::isfinite(extent) ? extent : 1.0;
}

}  // namespace mg::core
