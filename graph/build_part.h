// Parts of a sharded graph build (`mograph build --shard I/N --out PART`, joined by
// `mograph build --merge PART... --out GRAPH`): the local minima one shard found in
// its block of the distance matrix (transition_finder.h FindTransitionMinima), with
// enough about the build to refuse joining parts of different builds.
//
// File layout (little-endian), like the graph file (graph_file.h):
//   header, 40 bytes: char[8] magic "MGPART\0\0", u32 version (kBuildPartVersion),
//     u32 header size (40), u64 payload size, u64 FNV-1a 64 of the payload,
//     u64 FNV-1a 64 of header bytes 0..31;
//   payload: u32 shard index, u32 shard count,
//     string params (graph_file.h SerializeBuildParams: every BuildParams field),
//     u32 input count, per input: string name, string path, u64 FNV-1a 64 of the
//       file's bytes, f64 source fps (the clips as loaded, before any stage),
//     u64 database fingerprint (DatabaseFingerprint), i32 frames, string mode,
//     i64 pairs evaluated, f64 seconds, u32 minima count, per minimum: i32 a, i32 b, f32 d.
//   Strings: u32 length + bytes.
// Loading checks magic, version, sizes and both checksums before anything else, then
// bounds every count by the bytes left, each minimum by the frame count (0 <= a < b <
// frames, d finite >= 0), so a damaged or hostile file gives an error, never a crash or
// an allocation beyond its size.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "core/result.h"
#include "graph/build_params.h"
#include "graph/motion_database.h"
#include "graph/transition_finder.h"

namespace mg::graph {

// 2: minima distances in body lengths^2 (were file units^2).
inline constexpr uint32_t kBuildPartVersion = 2;

struct BuildPart {
  BuildParams params;
  std::vector<ClipSource> inputs;     // the loaded files: name, path, source_checksum, source_fps
  uint64_t database_fingerprint = 0;  // of the database and contacts the minima were found in
  double seconds = 0;                 // wall time of this shard's minima search
  TransitionMinima minima;            // shard, num_frames, mode_used, minima, pairs_evaluated (no image)
};

// FNV-1a 64 over what the transition search reads: frame time, clip frame counts, every
// clip's rotations and translations (exact bytes) and the contact mask. Equal
// fingerprints mean the shards searched the same matrix.
uint64_t DatabaseFingerprint(const MotionDatabase& db, const std::vector<uint8_t>& contact_mask);

std::string SerializeBuildPart(const BuildPart& part);
// Errors (kCorrupt): "build part: NAME: not a mograph build part (bad magic)", "... version 2,
// expected 1", "... checksum mismatch", "... truncated ...", "... minimum 12: ...".
Result<BuildPart> ParseBuildPart(std::string_view bytes, std::string_view name);
Status SaveBuildPart(const BuildPart& part, const std::filesystem::path& path);  // temp file + rename
Result<BuildPart> LoadBuildPart(const std::filesystem::path& path);

// Parts that can be joined: one shard count, every index 0..count-1 exactly once, and
// the same params, inputs (names, paths, checksums), database fingerprint, frame count
// and mode as the first. names[i] names parts[i] in messages (kInvalidArgument):
// "build --merge: b.mgpart: built with other params than a.mgpart (threshold ...)".
Status CheckPartsJoin(const std::vector<BuildPart>& parts, const std::vector<std::string>& names);

}  // namespace mg::graph
