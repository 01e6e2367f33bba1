#include "graph/motion_database.h"

#include <algorithm>
#include <cmath>

namespace mg::graph {

Status MotionDatabase::Finalize() {
  if (clips.empty()) return MakeError(ErrorCode::kInvalidArgument, "database: no clips");
  if (!skeleton) skeleton = clips[0].skeleton_ptr();
  if (sources.size() != clips.size()) sources.resize(clips.size());
  clip_offset.assign(1, 0);
  for (size_t c = 0; c < clips.size(); ++c) {
    const core::Motion& m = clips[c];
    if (sources[c].name.empty()) sources[c].name = m.name();
    if (!m.skeleton_ptr() || !m.skeleton().SameTopology(*skeleton))
      return MakeError(ErrorCode::kInvalidArgument,
                       "database: clip '" + sources[c].name + "' has a different skeleton than '" + sources[0].name +
                           "': expected " + std::to_string(skeleton->num_joints()) + " joints with the same names");
    if (std::abs(m.frame_time() - frame_time) > 1e-9 * std::max(1.0, frame_time))
      return MakeError(ErrorCode::kInvalidArgument, "database: clip '" + sources[c].name + "' has frame time " +
                                                        std::to_string(m.frame_time()) + " s, expected " +
                                                        std::to_string(frame_time) + " s");
    if (m.num_frames() < 2)
      return MakeError(ErrorCode::kInvalidArgument,
                       "database: clip '" + sources[c].name + "' has " + std::to_string(m.num_frames()) +
                           " frames, expected at least 2");
    clip_offset.push_back(clip_offset.back() + m.num_frames());
  }
  std::vector<const core::Motion*> ptrs;
  for (const auto& m : clips) ptrs.push_back(&m);
  travel = core::EstimateTravelFrame(ptrs);
  floor.clear();
  for (const auto& m : clips) floor.push_back(core::ComputeFloorTrajectory(m, travel));
  return Status::Ok();
}

int MotionDatabase::ClipOfGlobalFrame(int g) const {
  auto it = std::upper_bound(clip_offset.begin(), clip_offset.end(), g);
  return static_cast<int>(it - clip_offset.begin()) - 1;
}

int MotionDatabase::FindClip(const std::string& name) const {
  for (size_t c = 0; c < sources.size(); ++c)
    if (sources[c].name == name) return static_cast<int>(c);
  return -1;
}

}  // namespace mg::graph
