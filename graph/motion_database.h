// MotionDatabase: the clips a motion graph is built on, after hygiene cleaning
// and resampling to the working frame rate. All clips share one skeleton.
// Frames are also addressed globally: global index = clip_offset[c] + frame.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/floor_transform.h"
#include "core/motion.h"
#include "core/source_layout.h"
#include "core/travel.h"

namespace mg::graph {

struct ClipSource {
  std::string name;             // clip name ("07_01", "07_12#2" for the 2nd clean piece)
  std::string path;             // where it came from (file path or upload id); informational
  uint64_t source_checksum = 0; // FNV-1a 64 of the source file bytes (0 when unknown)
  int source_first_frame = 0;   // first frame of this piece in the source file (source frame rate)
  double source_fps = 0;        // frame rate of the source file
  // Frames of this piece in the source file (source rate); 0 = not recorded (graph files
  // saved before it: source_frames.h then estimates the last). Last, so that the
  // positional initialisers {name, path, checksum, first frame, fps} keep their meaning.
  int source_frames = 0;
};

struct MotionDatabase {
  core::SkeletonPtr skeleton;
  double frame_time = 1.0 / 30.0;           // seconds, the working frame rate
  std::vector<core::Motion> clips;          // cleaned + resampled, all with `skeleton`
  std::vector<ClipSource> sources;          // one per clip
  // The layout of the files the clips came from (the reference actor's): synthesized
  // output is written back in it, requests' floor coordinates are read in it. An
  // identity layout for graphs of canonical clips (and graphs saved before layouts).
  core::SourceLayout layout;

  // Derived by Finalize():
  core::TravelFrame travel;                      // which joint carries the travel, its forward axis
  std::vector<core::FloorTrajectory> floor;      // per clip: floor position (x, z) and heading per frame
  std::vector<int> clip_offset;                  // size clips + 1; clip_offset.back() = total frames

  // Validates (non-empty, same skeleton, same frame time, >= 2 frames each) and
  // computes the derived fields.
  Status Finalize();
  int num_frames() const { return clip_offset.empty() ? 0 : clip_offset.back(); }
  int num_clips() const { return static_cast<int>(clips.size()); }
  // Clip index of a global frame index (binary search).
  int ClipOfGlobalFrame(int global_frame) const;
  int FindClip(const std::string& name) const;   // -1 when absent
};

}  // namespace mg::graph
