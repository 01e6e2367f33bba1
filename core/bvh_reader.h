// BVH reader (Biovision Hierarchy), for untrusted input: never crashes, hangs or
// allocates more than the input can justify; every rejection is an Error of code
// kParse (kInvalidArgument for limits) with a message of the form
//   "bvh: <source_name>: line N: expected X, found Y".
// Line numbers are 1-based; LF, CRLF and lone CR all end a line (mixed allowed).
//
// Grammar accepted (keywords case-insensitive, any blanks/tabs, blank lines anywhere):
//   HIERARCHY
//   ROOT <name>            name = rest of the line, trimmed (may contain ' ', ':', '-', '.')
//   {
//     OFFSET x y z         required, once, before children
//     CHANNELS n c1 .. cn  n in 0..6, names {X,Y,Z}{position,rotation}, any order/mix; optional (= 0)
//     JOINT <name> { ... }   any number
//     End Site { OFFSET x y z }   at most one per joint
//   }
//   MOTION
//   Frames: n             ("Frames:\t317" and "Frames:317" too)
//   Frame Time: t         seconds, finite, > 0 (".0083333" ok)
//   n rows of exactly num_channels numbers each (one row per line), channel order =
//   joints in file order, each joint's channels in listed order.
//
// Conversion into Motion (see core/motion.h, core/rotation.h):
// - Rotation channels are degrees in the file. A joint's rotation channels are composed
//   intrinsically in listed order: "Zrotation Xrotation Yrotation" with values (a, b, c)
//   gives R = Rz(a) Rx(b) Ry(c). 1 or 2 rotation channels compose just those axes; no
//   rotation channel means identity.
// - Any joint with at least one position channel gets a translation slot: its local
//   translation in the parent frame (file units), replacing OFFSET; an axis that has no
//   position channel keeps the OFFSET value for that axis.
// - Joints are numbered in file (depth-first) order; End Site offsets go to
//   Joint::end_site (joint frame, file units).
//
// Rejected (each with its line): a second ROOT (one skeleton per file), unknown or
// misspelt keywords and channel names, missing braces, joint names ending in '{', CHANNELS count not matching the
// names listed, a channel listed twice, duplicate / empty / non-UTF-8 joint names,
// non-finite numbers, Frames: not a non-negative integer or more than the remaining
// text could hold, Frame Time <= 0, rows with too few / too many values, fewer rows
// than Frames: (truncated), non-empty text after the last row, NUL and other control
// characters.
//
// Memory bound: nothing is allocated from Frames: alone; the frame array grows as rows
// arrive (reserved from the first row's length for the text left). Frames: may not
// exceed what the remaining text can hold (a row of c values needs >= 2c bytes), and
// the frames may take at most max(max_memory_ratio (4) x the input's size,
// memory_floor_bytes (64 MiB)), so the parser's peak is about 4x its input plus the
// input itself. Joints without channels are backed by no text: a skeleton with more
// than 4 of them per channel may have at most 2^20 such joint-frames in all.
#pragma once

#include <cstddef>
#include <filesystem>
#include <functional>
#include <string_view>

#include "core/motion.h"
#include "core/result.h"

namespace mg::core {

struct BvhReadOptions {
  size_t max_bytes = size_t{1} << 30;  // input larger than this is refused
  int max_joints = 4096;               // ROOT + JOINTs (End Sites not counted)
  int max_frames = 10'000'000;         // largest accepted Frames: value
  // The parsed frames (Motion's flat arrays) may take at most
  // max(max_memory_ratio x input bytes, memory_floor_bytes); beyond: kInvalidArgument.
  double max_memory_ratio = 4;
  size_t memory_floor_bytes = size_t{64} << 20;
  // > 0: the MOTION rows of a text longer than this are read in pieces of about this many
  // bytes, cut at line ends: a pass counting each piece's rows and line ends, then one
  // parsing each piece into its place, both through run_tasks. The result is the one-pass
  // parser's, bit for bit, errors with the same line and message (the first bad row
  // wins). Frames are allocated for the rows counted (at most Frames:). Used when the
  // declared frames fit the memory bound (else the one pass reads).
  size_t motion_chunk_bytes = 0;
  // Runs task(0) .. task(count - 1), each once, in any order, on any threads (the tasks
  // write distinct pieces). Empty: one after another on the calling thread.
  std::function<void(size_t count, const std::function<void(size_t)>& task)> run_tasks;
};

// Parses BVH text. source_name is used in error messages ("bvh: <source_name>: line N: ...").
// The returned Motion's name() is empty.
Result<Motion> ParseBvh(std::string_view text, std::string_view source_name = "<memory>",
                        const BvhReadOptions& options = {});

// Reads and parses a file (refusing files over options.max_bytes). Errors name the file
// by its filename; motion.name() is set to the file stem ("07_01").
Result<Motion> ReadBvhFile(const std::filesystem::path& path, const BvhReadOptions& options = {});

}  // namespace mg::core
