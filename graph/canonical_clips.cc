#include "graph/canonical_clips.h"

#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <thread>

#include "core/body_analysis.h"
#include "graph/parallel.h"

namespace mg::graph {
namespace {

// Joint names and parents, the database's "same structure" rule.
std::string StructureKey(const core::Skeleton& sk) {
  std::string key;
  for (int j = 0; j < sk.num_joints(); ++j) {
    key += sk.joint(j).name;
    key += '\0';
    key += std::to_string(sk.parent(j));
    key += '\0';
  }
  return key;
}

std::string JointName(const core::Skeleton& sk, int j) {
  return j >= 0 && j < sk.num_joints() ? "'" + sk.joint(j).name + "'" : "?";
}

std::string Describe(const core::Skeleton& sk, const core::BodyAnalysis& a, size_t clips) {
  const core::BodyFacts& b = a.body;
  std::string s = fmt::format("{} joints (root '{}', {} clips): up {} ({}), travel joint {}, body length {:.4g} units ({:.4g} units/m)",
                              sk.num_joints(), sk.joint(0).name, clips, b.up_axis, a.up_reason,
                              JointName(sk, b.travel_joint), b.body_length, b.units_per_metre);
  if (b.feet)
    s += ", feet " + JointName(sk, b.feet->feet[0].ankle()) + " (left) and " + JointName(sk, b.feet->feet[1].ankle()) +
         " (right)";
  else
    s += ", no feet found";
  int folded = 0;
  for (int j = 0; j < sk.num_joints(); ++j) folded += a.static_joint[j] ? 1 : 0;
  if (folded > 0) s += ", " + std::to_string(folded) + " static joint(s) left out";
  return s;
}

}  // namespace

Result<CanonicalClips> CanonicalizeClips(std::vector<core::Motion>* clips, core::UpAxis up) {
  CanonicalClips out;
  std::map<std::string, std::vector<size_t>> groups;
  std::vector<std::string> order;  // group keys in first-seen order (deterministic notes)
  for (size_t c = 0; c < clips->size(); ++c) {
    const core::Motion& m = (*clips)[c];
    if (!m.skeleton_ptr() || m.num_joints() == 0 || m.num_frames() == 0) continue;
    std::string key = StructureKey(m.skeleton());
    auto [it, fresh] = groups.try_emplace(key);
    if (fresh) order.push_back(key);
    it->second.push_back(c);
  }
  for (const std::string& key : order) {
    const std::vector<size_t>& members = groups[key];
    std::vector<const core::Motion*> ptrs;
    for (size_t c : members) ptrs.push_back(&(*clips)[c]);
    auto analysis = core::AnalyzeBody(ptrs, up);
    if (!analysis.ok())
      return MakeError(analysis.error().code,
                       "build: clip '" + (*clips)[members.front()].name() + "': " + analysis.error().message);
    out.notes.push_back("layout: " + Describe((*clips)[members.front()].skeleton(), analysis.value(), members.size()));
    // Clips are independent: in parallel, stored by index, the first error in order.
    std::vector<Status> status(members.size());
    const int threads = static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 64u));
    ParallelFor(threads, members.size(), 1, [&](const ParallelChunk& chunk) {
      for (size_t i = chunk.begin; i < chunk.end; ++i) {
        core::Motion& m = (*clips)[members[i]];
        auto canonical = core::ToCanonical(m, analysis.value());
        if (!canonical.ok()) {
          status[i] = MakeError(canonical.error().code, "build: clip '" + m.name() + "': " + canonical.error().message);
          continue;
        }
        m = std::move(canonical->motion);
      }
    });
    for (const Status& st : status)
      if (!st.ok()) return st.error();
  }
  return out;
}

core::SourceLayout OutputLayout(const core::SkeletonPtr& skeleton) {
  if (!skeleton) return {};
  if (const core::BodyFacts* body = skeleton->body(); body && body->source_layout) {
    core::SourceLayout l = *body->source_layout;
    if (static_cast<int>(l.source_of.size()) == skeleton->num_joints()) return l;
  }
  return core::IdentityLayout(skeleton);
}

}  // namespace mg::graph
