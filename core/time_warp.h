// Time warping (the lecture's m2(t) = m1(s(t))): a new clip whose frame i, at time
// t_i = i * out_frame_time, shows the source at time s(t_i), sampled with
// SampleMotion (neighbour frames lerped / slerped). Times are seconds from each clip's
// frame 0. Source times outside [0, duration] are clamped (the clip holds its first or
// last pose). Warping is lossy: it is linear interpolation between frames.
#pragma once

#include <functional>
#include <span>

#include "core/motion.h"
#include "core/result.h"

namespace mg::core {

// Largest number of frames a warp may produce (guards against fps typos such as 1e9).
inline constexpr int kMaxWarpFrames = 10'000'000;

// Uniform time warping to another frame rate, keeping the duration: the result has
// frame time 1 / new_fps and round(duration * new_fps) + 1 frames, so its duration is
// within half an output frame of the source's (exact when the rates divide). Frame i
// samples the source at i / new_fps (clamped). Errors: new_fps not finite or <= 0,
// empty clip, or too many output frames.
Result<Motion> Resample(const Motion& m, double new_fps);

// General warp from a callback: output frame i samples the source at
// source_time(i * out_frame_time_s). The mapped times must be finite and
// non-decreasing (a warp never plays time backwards); otherwise an error names the
// first offending output frame. Errors also for out_frame_time_s not finite / <= 0,
// out_num_frames < 1 or > kMaxWarpFrames, empty source.
Result<Motion> TimeWarp(const Motion& m, const std::function<double(double)>& source_time, double out_frame_time_s,
                        int out_num_frames);

// Same with the map given as samples: source_times[i] is the source time (seconds) of
// output frame i; the output has source_times.size() frames.
Result<Motion> TimeWarp(const Motion& m, std::span<const double> source_times, double out_frame_time_s);

}  // namespace mg::core
