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

const char* BuildModeName(BuildMode mode);                     // "auto", "dense", "candidates"
std::optional<BuildMode> ParseBuildMode(std::string_view name);  // inverse; nullopt when unknown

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
  // Require equal foot-contact states at both ends of a transition (Lee et al. 2002).
  bool contacts = true;
  BuildMode mode = BuildMode::kAuto;
  // kAuto switches from dense to candidates above this many working-rate frames.
  int dense_limit_frames = 40000;
  // kCandidates: neighbours per frame.
  int knn = 128;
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
  // The clips' up axis: read from the frames (kAuto) or stated (+Y / +Z). Inside the
  // graph every clip is Y-up (core/source_layout.h); the output goes back to it.
  core::UpAxis up_axis = core::UpAxis::kAuto;
  // Longest side of the distance picture (pixels); the matrix is min-pooled to fit.
  int image_size = 1024;

  int window_frames() const;      // round(window_s * fps), >= 1
  int min_clip_frames_used() const;  // min_clip_frames, or its automatic value
};

// Every field in range; the error names the field, the range and the value:
// "params.fps: expected 1..240, got 0".
Status ValidateBuildParams(const BuildParams& params);

}  // namespace mg::graph
