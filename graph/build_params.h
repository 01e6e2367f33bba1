// BuildParams: everything that decides how a motion graph is built from clips
// (see graph_builder.h). Stored in the graph file, so a saved graph says how it
// was made. Defaults follow Kovar, Gleicher, Pighin 2002 and the issue text.
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "core/result.h"
#include "core/up_axis.h"

namespace mg::graph {

// How candidate transitions are searched (see transition_finder.h).
enum class BuildMode : unsigned char {
  kAuto,        // dense all-pairs up to dense_limit_frames frames, candidates beyond
  kDense,       // exact aligned distance for every pair of frames
  kCandidates,  // k-nearest-neighbour candidates, exact distance on those only
};

// Every BuildMode, in declaration order.
inline constexpr BuildMode kBuildModes[] = {BuildMode::kAuto, BuildMode::kDense, BuildMode::kCandidates};

const char* BuildModeName(BuildMode mode);                     // "auto", "dense", "candidates"
std::optional<BuildMode> ParseBuildMode(std::string_view name);  // inverse; nullopt when unknown

// Defaults the transition finder shares (TransitionFinderParams starts from them).
inline constexpr int kDefaultDenseLimitFrames = 40000;
inline constexpr int kDefaultKnn = 128;
inline constexpr int kDefaultImageSize = 1024;
// The automatic threshold's connectivity target (BuildParams::connectivity): 80 % of
// the frames playable (docs/quality.md "Connectivity and mirroring" has the figures
// that chose it; 0.5 before 2026-12-17).
inline constexpr double kDefaultConnectivity = 0.8;
// Longest blend as a multiple of the window (BuildParams::max_blend_scale,
// blend_window.h): transitions up to twice the base cost, blended over up to twice
// window_s.
inline constexpr double kDefaultMaxBlendScale = 2;

struct BuildParams {
  // Working frame rate: every clip is resampled to it before distances are taken (Hz).
  double fps = 30;
  // Window / blend length in seconds; window_frames = round(window_s * fps), at least 1.
  double window_s = 1.0 / 3;
  // Transition threshold, unit-free: RMS aligned point distance over the window divided
  // by the skeleton's characteristic length (Skeleton::CharacteristicLength, ~ body
  // height). nullopt = automatic (the distance kernel picks it from the data and the
  // report says what it resolved to).
  std::optional<double> threshold;
  // Automatic threshold only: raised (up to kAutoThresholdMax) until the largest
  // strongly connected component holds this share of the frames, in (0, 1]
  // (build_stages.h ConnectivityThreshold). Higher = more of the data playable, at the
  // price of costlier (but still capped) transitions.
  double connectivity = kDefaultConnectivity;
  // Longest blend, as a multiple of window_s, in [1, 4] (blend_window.h): a transition
  // costlier than kAutoThresholdMax is blended over window_frames * cost /
  // kAutoThresholdMax frames, up to this multiple, so the automatic threshold may rise
  // to kAutoThresholdMax * max_blend_scale. 1 = every blend is window_s long and the
  // automatic threshold stops at kAutoThresholdMax (Kovar's fixed blend).
  double max_blend_scale = kDefaultMaxBlendScale;
  // Require equal foot-contact states at both ends of a transition (Lee et al. 2002).
  bool contacts = true;
  BuildMode mode = BuildMode::kAuto;
  // kAuto switches from dense to candidates above this many working-rate frames.
  int dense_limit_frames = kDefaultDenseLimitFrames;
  // kCandidates: neighbours per frame.
  int knn = kDefaultKnn;
  // Clean pieces shorter than this (working-rate frames) are dropped. 0 = automatic:
  // 2 * window_frames + 1 (a piece must hold a leaving and an arriving window).
  int min_clip_frames = 0;
  // Apply the core's hygiene step (drop synthetic T-pose, all-zero frames, root jumps,
  // frozen runs; split the clip at bad frames). Off = clips are used as read.
  bool trim_hygiene = true;
  // Clips whose skeleton has the same joints (names, parents) as the reference but other
  // offsets - another actor of the same rig, as CMU's subjects - are played on the
  // reference skeleton: bones aligned joint by joint (build_stages.cc JointAlignment),
  // translations scaled by the ratio of leg lengths (bone paths from the root to the
  // feet). Off = such clips are rejected.
  bool merge_subjects = true;
  // Add a left-right mirrored copy of every piece (core/mirror.h: joints paired by the
  // skeleton's geometry, any layout), named "<piece>_mirror": turns to either side
  // then find data. Off when the skeleton has no left-right symmetry (report: notes).
  bool mirror = false;
  // The clips' up axis: read from the frames (kAuto) or stated (+Y / +Z). Inside the
  // graph every clip is Y-up (core/source_layout.h); the output goes back to it.
  core::UpAxis up_axis = core::UpAxis::kAuto;
  // Longest side of the distance picture (pixels); the matrix is min-pooled to fit.
  int image_size = kDefaultImageSize;

  int window_frames() const;      // round(window_s * fps), >= 1
  int min_clip_frames_used() const;  // min_clip_frames, or its automatic value
};

// Calls v(name, field, description) for every field of `p` (a BuildParams, const or
// not), in the order of the graph file's params section. name: the key in the file,
// the API's JSON ("params"), the CLI's `build --json` / `info --json` and the OpenAPI
// schema BuildParams, which are all written from this list. Field types: double, int,
// bool, std::optional<double> (threshold: absent / "auto" = automatic), BuildMode and
// core::UpAxis (by name).
template <class Params, class Visitor>
void VisitBuildParams(Params& p, Visitor&& v) {
  v("fps", p.fps, "working frame rate (Hz), 1..240: every clip is resampled to it");
  v("window_s", p.window_s, "window / blend length (seconds), (0, 5]; window_frames = round(window_s * fps)");
  v("threshold", p.threshold,
    "transition threshold, unit-free: RMS aligned point distance / body length, (0, 10]; auto (or null) = "
    "picked from the data (the report's threshold_mode says how)");
  v("connectivity", p.connectivity,
    "automatic threshold: raised until the largest strongly connected component holds this share of the frames, "
    "(0, 1]");
  v("max_blend_scale", p.max_blend_scale,
    "longest blend as a multiple of window_s, 1..4: a transition costlier than the base cost 0.06 is blended over "
    "window_frames * cost / 0.06 frames, up to this; 1 = every blend is window_s long");
  v("contacts", p.contacts, "require equal foot contacts at both ends of a transition");
  v("mode", p.mode, "transition search: dense (every pair), candidates (k nearest neighbours), auto (dense up to "
                    "dense_limit_frames)");
  v("dense_limit_frames", p.dense_limit_frames, "mode auto: dense up to this many working-rate frames, 2..10000000");
  v("knn", p.knn, "mode candidates: neighbours per window, 1..1024");
  v("min_clip_frames", p.min_clip_frames,
    "clean pieces shorter than this (working-rate frames) are dropped; 0 = 2 * window_frames + 1");
  v("trim_hygiene", p.trim_hygiene, "cut bad frames (T-pose, all-zero, root jumps, frozen runs) and split at them");
  v("merge_subjects", p.merge_subjects,
    "play clips of the same joints with other offsets (another actor) on the reference skeleton; false = reject them");
  v("mirror", p.mirror, "add a left-right mirrored copy of every piece (joints paired by the skeleton's geometry)");
  v("image_size", p.image_size, "longest side of the distance picture (pixels), 16..16384");
  v("up_axis", p.up_axis, "the clips' up axis: auto reads it from the animated frames; y or z states it");
}

// Every field in range; the error names the field, the range and the value:
// "params.fps: expected 1..240, got 0".
Status ValidateBuildParams(const BuildParams& params);

}  // namespace mg::graph
