#include "core/motion_warping.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/stitching.h"

namespace mg::core {
namespace {

Status CheckDeltaSizes(const Motion& m, size_t rotations, size_t translations, const char* what) {
  if (rotations != static_cast<size_t>(m.num_joints()) || translations != static_cast<size_t>(m.num_slots()))
    return MakeError(ErrorCode::kInvalidArgument,
                     std::string(what) + ": expected " + std::to_string(m.num_joints()) + " rotations and " +
                         std::to_string(m.num_slots()) + " translations, got " + std::to_string(rotations) + " and " +
                         std::to_string(translations));
  return Status::Ok();
}

}  // namespace

Status WarpToKeyframeInPlace(Motion* m, int key, const Pose& key_pose, int ramp_in, int ramp_out,
                             const std::function<double(double)>& transition) {
  if (key < 0 || key >= m->num_frames())
    return MakeError(ErrorCode::kInvalidArgument, "motion warp: key frame " + std::to_string(key) +
                                                      " is outside the clip (0.." + std::to_string(m->num_frames() - 1) +
                                                      ")");
  if (ramp_in < 0 || ramp_out < 0)
    return MakeError(ErrorCode::kInvalidArgument, "motion warp: expected ramps >= 0 frames, got " +
                                                      std::to_string(ramp_in) + " and " + std::to_string(ramp_out));
  MG_RETURN_IF_ERROR(CheckDeltaSizes(*m, key_pose.rotations.size(), key_pose.translations.size(), "motion warp"));
  for (const auto& q : key_pose.rotations)
    if (!q.coeffs().allFinite() || q.norm() < 1e-6)
      return MakeError(ErrorCode::kInvalidArgument, "motion warp: key pose has a non-finite or zero rotation");
  for (const auto& t : key_pose.translations)
    if (!t.allFinite()) return MakeError(ErrorCode::kInvalidArgument, "motion warp: key pose has a non-finite translation");
  const auto& s = transition ? transition : std::function<double(double)>(TransitionSmoothstep);

  PoseDelta d;
  d.rotations.resize(m->num_joints());
  d.translations.resize(m->num_slots());
  for (int j = 0; j < m->num_joints(); ++j)
    d.rotations[j] = (m->rotation(key, j).conjugate() * key_pose.rotations[j].normalized()).normalized();
  for (int sl = 0; sl < m->num_slots(); ++sl) d.translations[sl] = key_pose.translations[sl] - m->translation(key, sl);
  const PoseDeltaLog dlog = LogDelta(d);
  for (int f = std::max(0, key - ramp_in); f < key; ++f) AddScaled(dlog, s(static_cast<double>(key - f) / ramp_in), m, f);
  const int last = std::min(m->num_frames() - 1, key + ramp_out);
  for (int f = key + 1; f <= last; ++f) AddScaled(dlog, s(static_cast<double>(f - key) / ramp_out), m, f);
  // The key frame gets the key pose itself (s = 1), not m + d up to rounding.
  for (int j = 0; j < m->num_joints(); ++j) m->rotation(key, j) = key_pose.rotations[j].normalized();
  for (int sl = 0; sl < m->num_slots(); ++sl) m->translation(key, sl) = key_pose.translations[sl];
  return Status::Ok();
}

Result<Motion> WarpToKeyframe(const Motion& m, int key, const Pose& key_pose, int ramp_in, int ramp_out,
                              const std::function<double(double)>& transition) {
  Motion out = m;
  MG_RETURN_IF_ERROR(WarpToKeyframeInPlace(&out, key, key_pose, ramp_in, ramp_out, transition));
  return out;
}

Status ApplyDisplacement(Motion* m, const PoseDelta& d, int first_frame, std::span<const double> weights) {
  MG_RETURN_IF_ERROR(CheckDeltaSizes(*m, d.rotations.size(), d.translations.size(), "displacement"));
  if (first_frame < 0)
    return MakeError(ErrorCode::kInvalidArgument,
                     "displacement: expected first frame >= 0, got " + std::to_string(first_frame));
  for (size_t i = 0; i < weights.size(); ++i)
    if (!std::isfinite(weights[i]))
      return MakeError(ErrorCode::kInvalidArgument, "displacement: weight " + std::to_string(i) + " is not finite");
  const PoseDeltaLog dlog = LogDelta(d);
  for (size_t i = 0; i < weights.size(); ++i) {
    const long long f = first_frame + static_cast<long long>(i);
    if (f >= m->num_frames()) break;
    AddScaled(dlog, weights[i], m, static_cast<int>(f));
  }
  return Status::Ok();
}

}  // namespace mg::core
