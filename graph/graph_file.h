// Graph files: a built motion graph saved with everything search and synthesis
// need, so a server can load it without the source BVH files.
//
// Layout (all integers and floats little-endian; floats IEEE-754 binary64):
//   header, 40 bytes:
//     0  char[8]  magic "MOGRAPH\0"
//     8  u32      format version (kGraphFileVersion)
//    12  u32      header size in bytes (40 for version 1)
//    16  u64      payload size in bytes
//    24  u64      FNV-1a 64 of the payload bytes
//    32  u64      FNV-1a 64 of header bytes 0..31
//   payload: a sequence of sections, each
//     u32 tag (4 ASCII chars), u64 size, `size` bytes of content.
//   Version 1 sections, in this order (readers skip unknown tags):
//     "PARM" BuildParams as key/value records
//     "SKEL" skeleton: joints (name, parent, offset, channels, End Site)
//     "CLIP" frame time, then per clip: source (name, path, checksum, first frame,
//            fps), frame count, rotations (w x y z per joint per frame), translations
//            (x y z per slot per frame, file units)
//     "TRAN" window frames, kept transitions (clips, frames, cost, align)
//     "STAT" BuildReport as key/value records
//     "FEAT" (optional) motion-matching features (feature_database.h): its own u32
//            section version (1), then the FeatureDatabase fields; for a file
//            without it (or with an unknown section version) the serving bundle
//            (serving_graph.h) builds them when the graph is loaded
//     "LAYO" (optional) body facts and the source layout
//     "SRCF" (optional) per clip, i32: the piece's length in source frames
//            (ClipSource::source_frames; absent in older files: 0)
//   Strings: u32 length + bytes. Key/value records: u32 count, then per record a
//   string key, a u8 type (0 i64, 1 f64, 2 string, 3 string list, 4 f64 list) and the
//   value. Unknown keys are ignored, missing keys keep their defaults, so fields can
//   be added without a version bump.
//
// Loading checks, in order: size >= header, magic, version, header size, header
// checksum, payload size against the file size, payload checksum; then every count is
// bounded by the bytes that remain before anything is allocated, stored coordinates must
// be finite and within 1e12 file units, transitions must name existing clips and frames
// with a finite cost >= 0, and transitions x window frames (the floor samples the graph
// keeps) may not exceed 2 per payload byte, so memory stays linear in the file size
// (fuzz/graph_file_fuzz.cc exercises all of this with valid checksums). The database is
// finalized and the graph rebuilt (MotionGraph::Build) from the stored transitions, which
// is deterministic: the same nodes, edges and samples as when the file was saved.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "core/result.h"
#include "graph/build_params.h"
#include "graph/build_report.h"
#include "graph/motion_graph.h"

namespace mg::graph {

inline constexpr uint32_t kGraphFileVersion = 1;
inline constexpr size_t kGraphFileHeaderSize = 40;

struct FeatureDatabase;  // feature_database.h
struct MatchingTables;   // feature_search.h

struct LoadedGraph {
  MotionGraphPtr graph;
  BuildParams params;
  BuildReport report;
  // Motion matching's tables from the stored "FEAT" section (its index built),
  // for the serving bundle (ServingGraph::Make); null when the file has none.
  std::shared_ptr<const MatchingTables> matching;
};

// Serialises to bytes (the exact file content). `features`: motion matching's
// features to store ("FEAT"), e.g. the serving bundle's; null: built from the
// graph's database, and none stored when it cannot be matched.
std::string SerializeGraph(const MotionGraph& graph, const BuildParams& params, const BuildReport& report,
                           const FeatureDatabase* features = nullptr);
// Parses bytes produced by SerializeGraph. Errors (code kCorrupt unless noted):
//   "graph file: empty file", "graph file: not a mograph graph file (bad magic)",
//   "graph file: version 3, expected 1", "graph file: truncated: expected N bytes, got M",
//   "graph file: checksum mismatch", "graph file: section SKEL: ...".
// source_name prefixes nothing; it is only used in messages when non-empty ("graph file: x.graph: ...").
Result<LoadedGraph> ParseGraph(std::string_view bytes, std::string_view source_name = {});

// Writes atomically (core::AtomicFile: temp file + rename) the bytes SerializeGraph
// gives, the payload's checksum computed beside the encoding and the writes;
// `features` as SerializeGraph's.
Status SaveGraph(const MotionGraph& graph, const BuildParams& params, const BuildReport& report,
                 const std::filesystem::path& path, const FeatureDatabase* features = nullptr);
// Reads and parses; kIo when the file cannot be read, kNotFound when it does not exist.
Result<LoadedGraph> LoadGraph(const std::filesystem::path& path);

// FNV-1a 64 of a byte string (offset basis 0xcbf29ce484222325, prime 0x100000001b3);
// the payload checksum and ClipSource::source_checksum.
uint64_t Fnv1a64(std::string_view bytes, uint64_t seed = 0xcbf29ce484222325ull);

// The "PARM" section's content alone: canonical (equal params, equal bytes) and its
// inverse (kCorrupt on malformed bytes or params out of range); for other files that
// carry build params (build_part.h).
std::string SerializeBuildParams(const BuildParams& params);
Result<BuildParams> ParseBuildParams(std::string_view bytes);

// True when the bytes start with the graph file magic (for `mograph info` dispatch).
bool LooksLikeGraphFile(std::string_view first_bytes);

}  // namespace mg::graph
