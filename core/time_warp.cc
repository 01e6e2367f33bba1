#include "core/time_warp.h"

#include <cmath>
#include <string>

#include "core/interpolation.h"

namespace mg::core {
namespace {

Status CheckSource(const Motion& m, const char* what) {
  if (m.num_joints() == 0 || m.num_frames() == 0)
    return MakeError(ErrorCode::kInvalidArgument, std::string(what) + ": clip '" + m.name() + "' has no frames");
  return Status::Ok();
}

Status CheckOutput(double frame_time, long long frames, const char* what) {
  if (!std::isfinite(frame_time) || frame_time <= 0)
    return MakeError(ErrorCode::kInvalidArgument,
                     std::string(what) + ": expected a finite frame time > 0 s, got " + std::to_string(frame_time));
  if (frames < 1 || frames > kMaxWarpFrames)
    return MakeError(ErrorCode::kInvalidArgument, std::string(what) + ": expected 1.." + std::to_string(kMaxWarpFrames) +
                                                      " output frames, got " + std::to_string(frames));
  return Status::Ok();
}

Motion MakeOutput(const Motion& m, double frame_time, int frames) {
  Motion out(m.skeleton_ptr(), frame_time, frames);
  out.set_name(m.name());
  return out;
}

}  // namespace

Result<Motion> Resample(const Motion& m, double new_fps) {
  MG_RETURN_IF_ERROR(CheckSource(m, "resample"));
  if (!std::isfinite(new_fps) || new_fps <= 0)
    return MakeError(ErrorCode::kInvalidArgument,
                     "resample: expected a finite frame rate > 0 fps, got " + std::to_string(new_fps));
  const double out_frames = std::round(m.duration() * new_fps) + 1.0;
  if (!(out_frames <= kMaxWarpFrames))
    return MakeError(ErrorCode::kInvalidArgument, "resample: " + std::to_string(new_fps) + " fps would give " +
                                                      std::to_string(out_frames) + " frames, expected at most " +
                                                      std::to_string(kMaxWarpFrames));
  const int n = static_cast<int>(out_frames);
  const double ft = 1.0 / new_fps;
  Motion out = MakeOutput(m, ft, n);
  for (int i = 0; i < n; ++i) SampleMotionInto(m, i * ft, &out, i);
  return out;
}

namespace {
// Output frame i samples the source at source_time_of(i); checks the map as it goes.
template <class SourceTimeOf>
Result<Motion> WarpImpl(const Motion& m, double out_frame_time_s, long long out_num_frames, SourceTimeOf source_time_of) {
  MG_RETURN_IF_ERROR(CheckSource(m, "time warp"));
  MG_RETURN_IF_ERROR(CheckOutput(out_frame_time_s, out_num_frames, "time warp"));
  const int n = static_cast<int>(out_num_frames);
  Motion out = MakeOutput(m, out_frame_time_s, n);
  double prev = -INFINITY;
  for (int i = 0; i < n; ++i) {
    const double s = source_time_of(i);
    if (!std::isfinite(s))
      return MakeError(ErrorCode::kInvalidArgument,
                       "time warp: output frame " + std::to_string(i) + ": source time is not finite");
    if (s < prev)
      return MakeError(ErrorCode::kInvalidArgument, "time warp: expected a non-decreasing time map, but output frame " +
                                                        std::to_string(i) + " maps to " + std::to_string(s) +
                                                        " s after " + std::to_string(prev) + " s");
    prev = s;
    SampleMotionInto(m, s, &out, i);
  }
  return out;
}
}  // namespace

Result<Motion> TimeWarp(const Motion& m, const std::function<double(double)>& source_time, double out_frame_time_s,
                        int out_num_frames) {
  if (!source_time) return MakeError(ErrorCode::kInvalidArgument, "time warp: no time map given");
  return WarpImpl(m, out_frame_time_s, out_num_frames, [&](int i) { return source_time(i * out_frame_time_s); });
}

Result<Motion> TimeWarp(const Motion& m, std::span<const double> source_times, double out_frame_time_s) {
  return WarpImpl(m, out_frame_time_s, static_cast<long long>(source_times.size()),
                  [&](int i) { return source_times[static_cast<size_t>(i)]; });
}

}  // namespace mg::core
