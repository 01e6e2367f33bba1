// BVH writer: the inverse of core/bvh_reader.h, in the plain dialect that Blender's
// BVH importer and three.js BVHLoader read: "HIERARCHY", "ROOT name", "JOINT name",
// "End Site", "OFFSET x y z", "CHANNELS n ...", "MOTION", "Frames: n",
// "Frame Time: t" (%.9g seconds), one row per frame, tab indentation, LF line ends.
//
// Layout: every joint with its own channels (same channels, same order) and its End
// Site (after its children), depth-first from the root, children in index order: a
// Skeleton read from a file keeps its joint indices through a round trip. OFFSET and
// motion values have `precision` significant digits (%.*g); -0 is written as 0. Names
// are written verbatim (what other loaders make of blanks and ':' in names:
// docs/interop.md).
//
// Rotations (Motion's local quaternions) become degrees in the joint's listed rotation
// channels: Euler angles of that order for 3 channels (core/rotation.h), the nearest
// rotation of the form R_a(alpha) R_b(beta) or R_a(alpha) for 2 or 1 (exact when the
// rotation has that form), nothing for 0 (identity). Each angle curve is continuous (no
// 360-degree jumps, so angles may leave (-180, 180]) and shifted by whole turns so that
// its range is centred on 0. Position channels write the joint's translation slot on
// their axes; an axis without a channel is not written (the reader restores OFFSET).
//
// Round trip (read -> write -> read): global positions of joints and End Sites agree
// within 2e-5 x Skeleton::CharacteristicLength() at precision 6, 3.4e-7 at 7, ~1e-13
// at 17. How the angles are found and what was measured: docs/core.md ("The BVH
// writer"); what Blender and three.js read of our files: docs/interop.md.
#pragma once

#include <atomic>
#include <filesystem>
#include <string>

#include "core/motion.h"
#include "core/result.h"

namespace mg::core {

struct BvhWriteOptions {
  int precision = 6;  // significant digits (%.*g) for motion values and offsets; clamped to 1..17
  // OFFSET on an axis that has a position channel. Loaders disagree there (three.js adds
  // it to the channel; this reader and Blender's use the channel alone), so by default 0
  // is written, which all of them read alike. true writes Joint::offset as it is: a
  // layout whose OFFSETs repeat the first frame's positions, as some studios' files do
  // (core/relayout.h all-channels); three.js then reads those joints displaced by OFFSET.
  bool keep_position_offsets = false;
  // Polled once per frame (both passes) when not null: once it is set, FormatBvh stops
  // and returns "" (a long walk's text takes seconds; the server's request deadline and
  // shutdown cancel it through this). The caller tells a cancelled "" by the flag.
  const std::atomic<bool>* cancel = nullptr;
};

// The BVH text of `motion`. Values must be finite (WriteBvhFile checks); a Motion
// without a skeleton gives "", and so does a cancelled call (options.cancel).
std::string FormatBvh(const Motion& motion, const BvhWriteOptions& options = {});

// Validates the motion (skeleton present, Frame Time finite > 0, finite values, joint
// names that survive a re-read: non-empty, no control characters, no leading or
// trailing blanks, not ending in '{'), then writes FormatBvh's text atomically
// (core/file_io.h WriteFileAtomic).
Status WriteBvhFile(const Motion& motion, const std::filesystem::path& path, const BvhWriteOptions& options = {});

}  // namespace mg::core
