#include "graph/build_params.h"

#include <cmath>

#include "core/format.h"

namespace mg::graph {
namespace {

Error OutOfRange(const char* field, const std::string& range, double got) {
  return MakeError(ErrorCode::kInvalidArgument,
                   std::string("params.") + field + ": expected " + range + ", got " + core::General(got));
}

}  // namespace

const char* BuildModeName(BuildMode mode) {
  switch (mode) {
    case BuildMode::kAuto: return "auto";
    case BuildMode::kDense: return "dense";
    case BuildMode::kCandidates: return "candidates";
  }
  return "auto";
}

std::optional<BuildMode> ParseBuildMode(std::string_view name) {
  if (name == "auto") return BuildMode::kAuto;
  if (name == "dense") return BuildMode::kDense;
  if (name == "candidates") return BuildMode::kCandidates;
  return std::nullopt;
}

int BuildParams::window_frames() const {
  const double k = std::round(window_s * fps);
  if (!(k >= 1)) return 1;
  return k > 1e6 ? 1000000 : static_cast<int>(k);
}

int BuildParams::min_clip_frames_used() const {
  return min_clip_frames > 0 ? min_clip_frames : 2 * window_frames() + 1;
}

Status ValidateBuildParams(const BuildParams& p) {
  if (!(p.fps >= 1 && p.fps <= 240)) return OutOfRange("fps", "1..240", p.fps);
  if (!(p.window_s > 0 && p.window_s <= 5)) return OutOfRange("window_s", "a duration in (0, 5] seconds", p.window_s);
  if (std::round(p.window_s * p.fps) < 1)
    return MakeError(ErrorCode::kInvalidArgument,
                     "params.window_s: expected at least one frame at " + core::General(p.fps) + " fps (>= " +
                         core::General(0.5 / p.fps) + " s), got " + core::General(p.window_s));
  if (p.threshold && !(*p.threshold > 0 && *p.threshold <= 10))
    return OutOfRange("threshold", "a relative distance in (0, 10] or auto", *p.threshold);
  if (!(p.connectivity > 0 && p.connectivity <= 1))
    return OutOfRange("connectivity", "a share of the frames in (0, 1]", p.connectivity);
  if (!(p.max_blend_scale >= 1 && p.max_blend_scale <= 4))
    return OutOfRange("max_blend_scale", "a multiple of window_s in [1, 4]", p.max_blend_scale);
  if (!(p.dense_limit_frames >= 2 && p.dense_limit_frames <= 10'000'000))
    return OutOfRange("dense_limit_frames", "2..10000000", p.dense_limit_frames);
  if (!(p.knn >= 1 && p.knn <= 1024)) return OutOfRange("knn", "1..1024", p.knn);
  if (!(p.min_clip_frames >= 0 && p.min_clip_frames <= 1'000'000))
    return OutOfRange("min_clip_frames", "0 (auto) or up to 1000000", p.min_clip_frames);
  if (!(p.image_size >= 16 && p.image_size <= 16384)) return OutOfRange("image_size", "16..16384", p.image_size);
  return Status::Ok();
}

}  // namespace mg::graph
