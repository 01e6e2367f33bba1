#include "core/source_layout.h"

#include <cmath>
#include <string>

#include "core/kinematics.h"

namespace mg::core {
namespace {

int PositionChannelCount(const Joint& j) {
  int n = 0;
  for (Channel c : j.channels) n += IsRotation(c) ? 0 : 1;
  return n;
}
int RotationChannelCount(const Joint& j) { return static_cast<int>(j.channels.size()) - PositionChannelCount(j); }

std::vector<Channel> RotationChannels(const Joint& j) {
  std::vector<Channel> out;
  for (Channel c : j.channels)
    if (IsRotation(c)) out.push_back(c);
  return out;
}

const std::vector<Channel> kXYZPosition = {Channel::kXposition, Channel::kYposition, Channel::kZposition};

// Channels of the canonical root: the source's when it has all six, else the three
// position channels then its rotation channels (ZYX when it has fewer than three).
std::vector<Channel> RootChannels(const Joint& j) {
  if (PositionChannelCount(j) == 3 && RotationChannelCount(j) == 3) return j.channels;
  std::vector<Channel> out = kXYZPosition;
  std::vector<Channel> rot = RotationChannels(j);
  if (rot.size() != 3) rot = {Channel::kZrotation, Channel::kYrotation, Channel::kXrotation};
  out.insert(out.end(), rot.begin(), rot.end());
  return out;
}

// Channels of a canonical joint below the root: rotations as in the source; position
// channels only for real translation (all three).
std::vector<Channel> JointChannels(const Joint& j, bool translates) {
  if (!translates) return RotationChannels(j);
  if (PositionChannelCount(j) == 3) return j.channels;
  std::vector<Channel> out = kXYZPosition;
  for (Channel c : RotationChannels(j)) out.push_back(c);
  return out;
}

// Remaps a BodyFacts given in source joints to canonical joints (feet dropped when a
// foot joint was left out).
BodyFacts RemapFacts(BodyFacts facts, const std::vector<int>& canonical_of) {
  const int t = facts.travel_joint;
  facts.travel_joint = t >= 0 && t < static_cast<int>(canonical_of.size()) && canonical_of[t] >= 0 ? canonical_of[t] : 0;
  if (facts.feet) {
    bool ok = true;
    for (Foot& foot : facts.feet->feet) {
      if (foot.leg_root < 0 || canonical_of[foot.leg_root] < 0) ok = false;
      else foot.leg_root = canonical_of[foot.leg_root];
      for (int& j : foot.joints) {
        if (canonical_of[j] < 0) ok = false;
        else j = canonical_of[j];
      }
    }
    if (!ok) facts.feet.reset();
  }
  return facts;
}

bool IsIdentityRotation(const Eigen::Quaterniond& q) { return std::abs(std::abs(q.w()) - 1.0) < 1e-15; }

// Floor axes of the source world: the two axes other than `up`, in X, Y, Z order.
void FloorAxes(int up, int* a, int* b) {
  *a = up == 0 ? 1 : 0;
  *b = up == 2 ? 1 : 2;
}

}  // namespace

SourceLayout IdentityLayout(const SkeletonPtr& skeleton) {
  SourceLayout l;
  l.source = skeleton;
  l.identity = true;
  const int n = skeleton ? skeleton->num_joints() : 0;
  for (int j = 0; j < n; ++j) {
    l.source_of.push_back(j);
    l.canonical_of.push_back(j);
    l.fixed_rotation.push_back(Eigen::Quaterniond::Identity());
    l.fixed_translation.push_back(skeleton->joint(j).offset);
  }
  return l;
}

Result<CanonicalClip> ToCanonical(const Motion& source, const BodyAnalysis& analysis) {
  const Skeleton& sk = source.skeleton();
  const int n = sk.num_joints();
  if (static_cast<int>(analysis.static_joint.size()) != n || static_cast<int>(analysis.varying_translation.size()) != n)
    return MakeError(ErrorCode::kInvalidArgument, "canonical form: clip '" + source.name() + "' has " +
                                                      std::to_string(n) + " joints, the analysis " +
                                                      std::to_string(analysis.static_joint.size()));
  const int r = analysis.canonical_root >= 0 && analysis.canonical_root < n ? analysis.canonical_root : 0;
  CanonicalClip out;
  SourceLayout& layout = out.layout;
  layout.source = source.skeleton_ptr();
  layout.to_y_up = analysis.to_y_up.normalized();
  const std::string& label = analysis.body.up_axis;
  layout.up_axis = label.size() == 2 && label[1] >= 'X' && label[1] <= 'Z' ? label[1] - 'X' : 1;
  layout.canonical_of.assign(n, -1);
  layout.fixed_rotation.resize(n);
  layout.fixed_translation.resize(n);
  for (int j = 0; j < n; ++j) {
    layout.fixed_rotation[j] = source.num_frames() > 0 ? source.rotation(0, j) : Eigen::Quaterniond::Identity();
    layout.fixed_translation[j] = source.num_frames() > 0 ? source.LocalTranslation(0, j) : sk.joint(j).offset;
  }

  // Canonical joints: r's subtree, in source order.
  std::vector<Joint> joints;
  bool same_channels = r == 0;
  for (int j = 0; j < n; ++j) {
    const bool inside = j == r || (j > r && sk.parent(j) >= 0 && layout.canonical_of[sk.parent(j)] >= 0);
    if (!inside) continue;
    layout.canonical_of[j] = static_cast<int>(joints.size());
    layout.source_of.push_back(j);
    Joint cj;
    const Joint& sj = sk.joint(j);
    cj.name = sj.name;
    cj.end_site = sj.end_site;
    if (j == r) {
      cj.parent = -1;
      cj.offset = Eigen::Vector3d::Zero();
      cj.channels = RootChannels(sj);
    } else {
      cj.parent = layout.canonical_of[sj.parent];
      cj.offset = sk.translation_slot(j) >= 0 ? layout.fixed_translation[j] : sj.offset;
      cj.channels = JointChannels(sj, analysis.varying_translation[j] != 0);
    }
    if (cj.channels != sj.channels || (j != r && cj.offset != sj.offset)) same_channels = false;
    if (j == r && cj.offset != sj.offset) same_channels = same_channels && sk.translation_slot(j) >= 0;
    joints.push_back(std::move(cj));
  }
  layout.identity = same_channels && static_cast<int>(joints.size()) == n && IsIdentityRotation(layout.to_y_up);

  BodyFacts facts = RemapFacts(analysis.body, layout.canonical_of);
  facts.source_layout = std::make_shared<const SourceLayout>(layout);
  if (layout.identity) {
    out.motion = source;
    out.motion.ReplaceSkeleton(std::make_shared<const Skeleton>(sk.WithBody(std::move(facts))));
    return out;
  }
  auto created = Skeleton::Create(std::move(joints));
  if (!created.ok())
    return MakeError(ErrorCode::kInternal, "canonical form of '" + source.name() + "': " + created.error().message);
  auto csk = std::make_shared<const Skeleton>(created->WithBody(std::move(facts)));

  auto m = ToCanonicalWithLayout(source, layout, csk);
  if (!m.ok()) return m.error();
  out.motion = std::move(m).value();
  return out;
}

Result<Motion> ToCanonicalWithLayout(const Motion& source, const SourceLayout& layout, const SkeletonPtr& canonical) {
  const int n = source.num_joints();
  if (!canonical || !layout.source || n != layout.source->num_joints() ||
      canonical->num_joints() != static_cast<int>(layout.source_of.size()))
    return MakeError(ErrorCode::kInvalidArgument,
                     "canonical form: clip '" + source.name() + "' has " + std::to_string(n) + " joints, expected " +
                         std::to_string(layout.source ? layout.source->num_joints() : 0));
  const Skeleton& sk = source.skeleton();
  const int nc = canonical->num_joints();
  Motion m(canonical, source.frame_time(), source.num_frames());
  m.set_name(source.name());
  if (layout.identity) {
    for (int f = 0; f < source.num_frames(); ++f) {
      for (int j = 0; j < n; ++j) m.rotation(f, j) = source.rotation(f, j);
      for (int s = 0; s < m.num_slots(); ++s) m.translation(f, s) = source.LocalTranslation(f, canonical->translated_joints()[s]);
    }
    return m;
  }
  std::vector<Eigen::Vector3d> pos(n);
  std::vector<Eigen::Quaterniond> ori(n);
  const int root_slot = canonical->translation_slot(0);
  for (int f = 0; f < source.num_frames(); ++f) {
    ForwardKinematics(sk, source.rotations_data() + static_cast<size_t>(f) * n,
                      source.translations_data() + static_cast<size_t>(f) * source.num_slots(), pos.data(),
                      ori.data());
    for (int c = 0; c < nc; ++c) {
      const int j = layout.source_of[c];
      if (c == 0) {
        m.rotation(f, 0) = (layout.to_y_up * ori[j]).normalized();
        if (root_slot >= 0) m.translation(f, root_slot) = layout.to_y_up * pos[j];
        continue;
      }
      m.rotation(f, c) = source.rotation(f, j);
      const int slot = canonical->translation_slot(c);
      if (slot >= 0) m.translation(f, slot) = source.LocalTranslation(f, j);
    }
  }
  return m;
}

Result<Motion> FromCanonical(const Motion& canonical, const SourceLayout& layout) {
  if (!layout.source || canonical.num_joints() != static_cast<int>(layout.source_of.size()))
    return MakeError(ErrorCode::kInvalidArgument,
                     "source layout: clip '" + canonical.name() + "' has " + std::to_string(canonical.num_joints()) +
                         " joints, the layout " + std::to_string(layout.source_of.size()));
  const Skeleton& sk = *layout.source;
  const int n = sk.num_joints();
  const int nf = canonical.num_frames();
  Motion out(layout.source, canonical.frame_time(), nf);
  out.set_name(canonical.name());
  if (layout.identity) {
    for (int f = 0; f < nf; ++f) {
      for (int j = 0; j < n; ++j) out.rotation(f, j) = canonical.rotation(f, j);
      for (int s = 0; s < out.num_slots(); ++s) out.translation(f, s) = canonical.LocalTranslation(f, sk.translated_joints()[s]);
    }
    return out;
  }
  const int r = layout.source_of.front();
  // World transform of r's parent: constant (only left-out joints above r).
  Eigen::Vector3d pp = Eigen::Vector3d::Zero();
  Eigen::Quaterniond pq = Eigen::Quaterniond::Identity();
  {
    std::vector<int> chain;
    for (int k = sk.parent(r); k >= 0; k = sk.parent(k)) chain.push_back(k);
    for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
      pp = pp + pq * layout.fixed_translation[*it];
      pq = (pq * layout.fixed_rotation[*it]).normalized();
    }
  }
  const Eigen::Quaterniond from_y_up = layout.to_y_up.conjugate();
  const Eigen::Quaterniond inv_parent = pq.conjugate();
  for (int f = 0; f < nf; ++f) {
    for (int j = 0; j < n; ++j) {
      const int c = layout.canonical_of[j];
      const int slot = sk.translation_slot(j);
      if (c < 0) {
        out.rotation(f, j) = layout.fixed_rotation[j];
        if (slot >= 0) out.translation(f, slot) = layout.fixed_translation[j];
      } else if (c == 0) {
        const Eigen::Quaterniond world = from_y_up * canonical.rotation(f, 0);
        const Eigen::Vector3d world_pos = from_y_up * canonical.LocalTranslation(f, 0);
        out.rotation(f, j) = (inv_parent * world).normalized();
        if (slot >= 0) out.translation(f, slot) = inv_parent * (world_pos - pp);
      } else {
        out.rotation(f, j) = canonical.rotation(f, c);
        if (slot >= 0) out.translation(f, slot) = canonical.LocalTranslation(f, c);
      }
    }
  }
  return out;
}

Eigen::Vector2d SourceFloorToCanonical(const SourceLayout& layout, const Eigen::Vector2d& uv) {
  if (layout.identity) return uv;
  int a, b;
  FloorAxes(layout.up_axis, &a, &b);
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  p[a] = uv.x();
  p[b] = uv.y();
  const Eigen::Vector3d c = layout.to_y_up * p;
  return {c.x(), c.z()};
}

Eigen::Vector2d CanonicalFloorToSource(const SourceLayout& layout, const Eigen::Vector2d& xz) {
  if (layout.identity) return xz;
  int a, b;
  FloorAxes(layout.up_axis, &a, &b);
  const Eigen::Vector3d p = layout.to_y_up.conjugate() * Eigen::Vector3d(xz.x(), 0, xz.y());
  return {p[a], p[b]};
}

double SourceHeadingToCanonical(const SourceLayout& layout, double heading) {
  if (layout.identity) return heading;
  const Eigen::Vector2d o = SourceFloorToCanonical(layout, {0, 0});
  const Eigen::Vector2d d = SourceFloorToCanonical(layout, {std::sin(heading), std::cos(heading)}) - o;
  return std::atan2(d.x(), d.y());
}

double CanonicalHeadingToSource(const SourceLayout& layout, double heading) {
  if (layout.identity) return heading;
  const Eigen::Vector2d o = CanonicalFloorToSource(layout, {0, 0});
  const Eigen::Vector2d d = CanonicalFloorToSource(layout, {std::sin(heading), std::cos(heading)}) - o;
  return std::atan2(d.x(), d.y());
}

}  // namespace mg::core
