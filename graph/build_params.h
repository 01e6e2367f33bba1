// BuildParams: everything that decides how a motion graph is built from clips
// (graph_builder.h, build_stages.h). Stored in the graph file, so a saved graph says
// how it was made. Defaults follow Kovar, Gleicher, Pighin 2002 where the paper
// gives one; ranges are ValidateBuildParams's.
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
// that chose it).
inline constexpr double kDefaultConnectivity = 0.8;
// Longest blend as a multiple of the window (BuildParams::max_blend_scale,
// blend_window.h): transitions up to twice the base cost, blended over up to twice
// window_s.
inline constexpr double kDefaultMaxBlendScale = 2;

struct BuildParams {
  // Working frame rate, Hz, 1..240: every clip is resampled to it before distances
  // are taken; graph frames are frames at this rate.
  double fps = 30;
  // Window (and shortest blend) length, seconds, (0, 5]; window_frames() =
  // round(window_s * fps), at least 1.
  double window_s = 1.0 / 3;
  // Transition threshold, unit-free, (0, 10]: RMS aligned point distance over the
  // window divided by the body length (Skeleton::CharacteristicLength, ~ standing
  // height). nullopt = automatic: picked from the data (ResolveAutoThreshold, then
  // ConnectivityThreshold); the report's threshold_mode says what it resolved to.
  std::optional<double> threshold;
  // Automatic threshold only: the share of the frames, (0, 1], that the largest
  // strongly connected component must hold; the threshold is raised (up to its cap)
  // until it does (build_stages.h ConnectivityThreshold).
  double connectivity = kDefaultConnectivity;
  // Longest blend, as a multiple of window_s, [1, 4] (blend_window.h): a transition
  // costlier than kAutoThresholdMax is blended over window_frames * cost /
  // kAutoThresholdMax frames, up to this multiple; the automatic threshold's cap is
  // kAutoThresholdMax * max_blend_scale. 1 = Kovar's fixed blend of window_s.
  double max_blend_scale = kDefaultMaxBlendScale;
  // Require equal foot-contact states (ContactsStage) at both ends of a transition
  // (Lee et al. 2002).
  bool contacts = true;
  // How candidate frame pairs are found (BuildMode); the report's mode_used says which ran.
  BuildMode mode = BuildMode::kAuto;
  // kAuto: dense up to this many working-rate frames (all clips), candidates above;
  // 2..10000000.
  int dense_limit_frames = kDefaultDenseLimitFrames;
  // kCandidates: nearest neighbours searched per frame's window, 1..1024.
  int knn = kDefaultKnn;
  // Clean pieces shorter than this many working-rate frames are dropped, 0..1000000.
  // 0 = automatic: 2 * window_frames() + 1 (a leaving and an arriving window).
  int min_clip_frames = 0;
  // Apply the core's hygiene (core/hygiene.h): drop a synthetic T-pose, all-zero
  // frames, root jumps and frozen runs, splitting the clip there. Off = clips as read.
  bool trim_hygiene = true;
  // Clips with the reference skeleton's joints (names, parents) but other offsets
  // (another actor of the same rig) are played on the reference skeleton: bones
  // aligned joint by joint, root translations scaled by the ratio of leg lengths
  // (RetargetOnto). Off = such clips are rejected (report: rejected_clips).
  bool merge_subjects = true;
  // Add a left-right mirrored copy of every piece (core/mirror.h: joints paired by the
  // skeleton's geometry, any layout), named "<piece>_mirror". Skipped, with a report
  // note, when the skeleton has no left-right symmetry.
  bool mirror = false;
  // The clips' up axis: read from the animated frames (kAuto) or stated (+Y / +Z).
  // Inside the graph every clip is Y up (core/source_layout.h); the output is written
  // back in the clips' own axes.
  core::UpAxis up_axis = core::UpAxis::kAuto;
  // Longest side of the distance picture (WriteDistancePng), pixels, 16..16384; the
  // frame-pair matrix is min-pooled to fit.
  int image_size = kDefaultImageSize;

  int window_frames() const;         // round(window_s * fps), >= 1 (working-rate frames)
  int min_clip_frames_used() const;  // min_clip_frames, or its automatic value when 0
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
