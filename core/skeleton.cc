#include "core/skeleton.h"

#include <algorithm>
#include <cmath>
#include <unordered_set>

namespace mg::core {

const char* ChannelName(Channel c) {
  switch (c) {
    case Channel::kXposition: return "Xposition";
    case Channel::kYposition: return "Yposition";
    case Channel::kZposition: return "Zposition";
    case Channel::kXrotation: return "Xrotation";
    case Channel::kYrotation: return "Yrotation";
    case Channel::kZrotation: return "Zrotation";
  }
  return "?";
}

bool IsRotation(Channel c) {
  return c == Channel::kXrotation || c == Channel::kYrotation || c == Channel::kZrotation;
}

int ChannelAxis(Channel c) {
  switch (c) {
    case Channel::kXposition: case Channel::kXrotation: return 0;
    case Channel::kYposition: case Channel::kYrotation: return 1;
    default: return 2;
  }
}

Result<Skeleton> Skeleton::Create(std::vector<Joint> joints) {
  if (joints.empty()) return MakeError(ErrorCode::kInvalidArgument, "skeleton: no joints");
  std::unordered_set<std::string> names;
  for (int j = 0; j < static_cast<int>(joints.size()); ++j) {
    const Joint& jt = joints[j];
    if (jt.name.empty())
      return MakeError(ErrorCode::kInvalidArgument, "skeleton: joint " + std::to_string(j) + " has an empty name");
    if (!names.insert(jt.name).second)
      return MakeError(ErrorCode::kInvalidArgument, "skeleton: duplicate joint name '" + jt.name + "'");
    if (j == 0 && jt.parent != -1)
      return MakeError(ErrorCode::kInvalidArgument, "skeleton: joint 0 ('" + jt.name + "') must be the root");
    if (j > 0 && (jt.parent < 0 || jt.parent >= j))
      return MakeError(ErrorCode::kInvalidArgument,
                       "skeleton: joint '" + jt.name + "' has parent " + std::to_string(jt.parent) +
                           ", expected a joint listed before it (0.." + std::to_string(j - 1) + ")");
    if (!jt.offset.allFinite() || (jt.end_site && !jt.end_site->allFinite()))
      return MakeError(ErrorCode::kInvalidArgument, "skeleton: joint '" + jt.name + "' has a non-finite offset");
    if (jt.channels.size() > 6)
      return MakeError(ErrorCode::kInvalidArgument, "skeleton: joint '" + jt.name + "' has " +
                                                        std::to_string(jt.channels.size()) + " channels, expected 0..6");
    bool seen[6] = {false, false, false, false, false, false};
    for (Channel c : jt.channels) {
      int k = static_cast<int>(c);
      if (seen[k])
        return MakeError(ErrorCode::kInvalidArgument,
                         "skeleton: joint '" + jt.name + "' lists channel " + ChannelName(c) + " twice");
      seen[k] = true;
    }
  }
  Skeleton s;
  s.joints_ = std::move(joints);
  const int n = s.num_joints();
  s.children_.assign(n, {});
  s.slot_.assign(n, -1);
  for (int j = 0; j < n; ++j) {
    const Joint& jt = s.joints_[j];
    if (jt.parent >= 0) s.children_[jt.parent].push_back(j);
    s.num_channels_ += static_cast<int>(jt.channels.size());
    if (std::any_of(jt.channels.begin(), jt.channels.end(), [](Channel c) { return !IsRotation(c); })) {
      s.slot_[j] = static_cast<int>(s.translated_.size());
      s.translated_.push_back(j);
    }
  }
  return s;
}

int Skeleton::Find(std::string_view name) const {
  for (int j = 0; j < num_joints(); ++j)
    if (joints_[j].name == name) return j;
  return -1;
}

std::string Skeleton::RotationOrder(int j) const {
  std::string order;
  for (Channel c : joints_[j].channels)
    if (IsRotation(c)) order.push_back(static_cast<char>('X' + ChannelAxis(c)));
  return order;
}

std::vector<Eigen::Vector3d> Skeleton::RestPositions() const {
  std::vector<Eigen::Vector3d> p(joints_.size());
  for (int j = 0; j < num_joints(); ++j)
    p[j] = (joints_[j].parent >= 0 ? p[joints_[j].parent] : Eigen::Vector3d::Zero()) + joints_[j].offset;
  return p;
}

Skeleton Skeleton::WithBody(BodyFacts facts) const {
  Skeleton s = *this;
  s.body_ = std::make_shared<const BodyFacts>(std::move(facts));
  return s;
}

double Skeleton::CharacteristicLength() const {
  if (body_ && body_->body_length > 0 && std::isfinite(body_->body_length)) return body_->body_length;
  std::vector<Eigen::Vector3d> p = RestPositions();
  Eigen::Vector3d lo = p[0], hi = p[0];
  for (int j = 0; j < num_joints(); ++j) {
    lo = lo.cwiseMin(p[j]);
    hi = hi.cwiseMax(p[j]);
    if (joints_[j].end_site) {
      Eigen::Vector3d e = p[j] + *joints_[j].end_site;
      lo = lo.cwiseMin(e);
      hi = hi.cwiseMax(e);
    }
  }
  double ext = (hi - lo).maxCoeff();
  return ext > 0 && std::isfinite(ext) ? ext : 1.0;
}

bool Skeleton::SameTopology(const Skeleton& o, double tol) const {
  if (o.num_joints() != num_joints()) return false;
  for (int j = 0; j < num_joints(); ++j) {
    if (o.joints_[j].name != joints_[j].name || o.joints_[j].parent != joints_[j].parent) return false;
    if ((o.joints_[j].offset - joints_[j].offset).cwiseAbs().maxCoeff() > tol) return false;
  }
  return true;
}

}  // namespace mg::core
