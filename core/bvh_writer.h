// BVH writer: the inverse of core/bvh_reader.h, in the plain dialect that Blender's
// BVH importer and three.js BVHLoader read: "HIERARCHY", "ROOT name", "JOINT name",
// "End Site", "OFFSET x y z", "CHANNELS n ...", "MOTION", "Frames: n",
// "Frame Time: t" (%.9g seconds), one row per frame, tab indentation, LF line ends.
//
// Layout: every joint is written with its own channels (same channels, same order) and
// its End Site. Joints are written depth-first from the root, children in index
// order; for a Skeleton read from a file that is the file's order, so joint indices
// survive a round trip (a Skeleton built in another topological order is re-indexed
// by the reader; names and parents are kept). Joints with both children and an
// End Site get the End Site after the children. OFFSET and all motion values are
// written with `precision` significant digits (%.*g); -0 is written as 0.
//
// Rotations (quaternions in Motion, local default frame) become degrees:
// - 3 rotation channels: Euler angles of the joint's listed order (intrinsic, see
//   core/rotation.h). Frame 0 uses MatrixToEuler; later frames MatrixToEulerNear of
//   the previous frame's angles, so curves stay continuous (no 360-degree jumps; the
//   angles may therefore leave (-180, 180] on clips that keep turning).
// - 2 rotation channels a, b: the exact optimum R_a(alpha) R_b(beta) nearest to the
//   rotation (smallest rotation angle between them): with u = (cos alpha/2, sin alpha/2),
//   v = (cos beta/2, sin beta/2), the quaternion dot product is u^T M v for a 2x2 M
//   built from q, maximised by M's top singular vectors. Exact when the rotation is of
//   that form (e.g. read from such a file).
// - 1 rotation channel a: the twist about a (alpha = 2 atan2(q_a, q_w)), likewise the
//   nearest rotation about that axis.
// - 0 rotation channels: nothing is written (the rotation is taken as identity).
// 1- and 2-channel angles are unwrapped against the previous frame too. Finally each
// angle curve is shifted by a whole number of turns so that its range is centred on 0
// (same rotations, same continuity; frame 0 may then differ from MatrixToEuler by a
// multiple of 360 degrees): fewer digits before the decimal point keep more after it.
// Position channels write the joint's translation slot for the listed axes; an axis
// without a channel is not written (the reader restores it from OFFSET).
//
// Round-trip accuracy (read -> write -> read): global positions of joints and End Sites
// agree within 2e-5 x Skeleton::CharacteristicLength() at precision 6 (measured max over
// the 104 shared CMU clips: 1.23e-5; it comes from angles of a few hundred degrees,
// which keep 3 decimals at %.6g), 3.4e-7 at precision 7, ~1e-13 at 17.
// Names are written verbatim: three.js BVHLoader keeps only a name's first word and
// Blender joins the words with '_', so names with spaces are only safe for this reader;
// three.js's AnimationMixer also cannot bind joints whose names contain '.', ':', '/',
// '[' or ']' (they stay in the rest pose).
//
// Other loaders (tests/interop, docs/interop.md): Blender 3.4's importer and three.js r160
// BVHLoader read the joint and End Site positions of our files within ~1e-6 x
// CharacteristicLength() of our reader + FK (their single-precision storage), on the
// shared CMU sets and on static-ROOT / 6-channels-per-joint layouts. Layouts they cannot
// read as written: Blender fails on joints with 1 or 2 rotation channels and puts an
// axis without a position channel at 0 instead of its OFFSET (joints with some position
// channels but not all three); three.js reads both.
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
