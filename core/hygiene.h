// Clip hygiene: finds the frames of real mocap files that break graph building
// and cuts them out. Every rule is relative to the clip's own statistics and to
// Skeleton::CharacteristicLength() (a body length, file units), never to a
// particular file, so it carries over to other studios' skeletons, units and
// frame rates.
//
// Findings (frame numbers are 0-based indices into the clip):
// - kRestPose: frame 0 is a synthetic T-pose / rest pose put in front of the
//   take by a converter: the mean per-joint rotation change (over the joints
//   whose rotation changes at all in the clip) from frame 0 to the next good frame g
//   is above rest_pose_factor x the clip's median frame-to-frame change, above
//   rest_pose_factor x the change from g to g+1 (the jump is
//   isolated; a ramp over several frames is motion) AND above rest_pose_min_deg.
// - kZeroFrames: frames whose travel joint is exactly at the world origin (within
//   1e-9 body lengths): dropped tracking written out as zeros, read in world terms so
//   that any layout of the same frames gives the same finding. Frame 0 is a rest pose
//   instead when the rest-pose rule holds for it.
// - kFrozen: runs of >= 2 consecutive identical frames (all channels equal):
//   tracking lost, the last pose repeated. The first frame of the run is kept,
//   its repeats are bad.
// - kJump: the travel joint (core/travel.h, of this clip) moves from frame a to
//   a+1 faster than jump_body_lengths_per_s body lengths per second AND by more
//   than jump_factor x the typical step there: the median of the ordinary steps
//   up to 3 frames either side (the clip's median step when there are none): a
//   discontinuity stands out against its neighbours, a fast but smooth leap does
//   not. Steps into or out of zero frames and a rest-pose frame 0 are reported
//   under those findings, not as jumps.
#pragma once

#include <string>
#include <vector>

#include "core/motion.h"

namespace mg::core {

enum class HygieneKind { kRestPose, kZeroFrames, kFrozen, kJump };

const char* HygieneKindName(HygieneKind kind);  // "rest_pose", "zero_frames", "frozen", "jump"

// One rule's finding on one clip.
struct HygieneFinding {
  HygieneKind kind = HygieneKind::kZeroFrames;  // which rule (above)
  // Frames involved, inclusive. kRestPose: 0..0. kZeroFrames: the zero run.
  // kFrozen: the run of identical frames (first..last). kJump: a..a+1 (the clip
  // is cut between them; no frame is bad by itself).
  int first_frame = 0;
  int last_frame = 0;
  std::string description;  // for people, e.g. "frames 1-4: every channel is 0"
};

// The rules' thresholds (kRestPose, kJump above); all relative to the clip or to the
// body length, so the defaults carry over to any skeleton, unit and frame rate.
struct HygieneOptions {
  // kRestPose: frame 0's rotation change must exceed this many times the clip's median
  // frame-to-frame change (and the next frame's change), ...
  double rest_pose_factor = 8.0;
  // ... and this mean per-joint rotation change, degrees.
  double rest_pose_min_deg = 3.0;
  // kJump: a step (the travel joint's 3-D displacement in one frame, file units) must
  // exceed this many times the typical step there, ...
  double jump_factor = 5.0;
  // ... and this speed, body lengths per second (4: about 7 m/s for a 1.8 m body).
  double jump_body_lengths_per_s = 4.0;
};

struct HygieneReport {
  std::vector<HygieneFinding> findings;  // ordered by first_frame
  int num_frames = 0;                    // of the analysed clip
  int travel_joint = 0;                  // joint used for the jump rule
  double median_rotation_change_deg = 0; // mean per-joint rotation change per frame, median over frames
  double median_step = 0;                // travel joint displacement per frame, file units, median
  bool clean() const { return findings.empty(); }
};

// The findings of every rule on one clip (a clip without frames has none).
HygieneReport AnalyzeClip(const Motion& motion, const HygieneOptions& options = {});

// Half-open frame range [begin, end) of a clip.
struct FrameRange {
  int begin = 0;
  int end = 0;
  int size() const { return end - begin; }
};

// The clean pieces: bad frames (rest pose, zero frames, the repeats of a frozen
// run) removed, the clip cut at jumps, pieces shorter than min_frames dropped.
// A report that was not made for this clip (other frame count) gives no pieces.
std::vector<FrameRange> CleanRanges(const Motion& motion, const HygieneReport& report, int min_frames);

// The clean pieces as clips sharing the skeleton, named "<name>" for the first
// kept piece and "<name>#2", "<name>#3"... for the next ones.
std::vector<Motion> CleanClip(const Motion& motion, const HygieneReport& report, int min_frames);

}  // namespace mg::core
