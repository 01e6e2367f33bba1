// A graph build split over machines: shards compute blocks of the distance and
// transition stage, a merge joins them into the graph one machine would have built.
//
//   shard I of N:  Load -> Clean -> Resample -> Database -> Contacts
//                  -> FindTransitionMinima(shard I/N)           -> BuildPart (build_part.h)
//   merge:         parts checked (CheckPartsJoin) -> Load of the parts' input files
//                  (checksums must match) -> Clean .. Contacts (database fingerprint must
//                  match) -> SelectTransitions(every part's minima) -> Graph
//
// The stages are those of BuildGraph (build_stages.h), and SelectTransitions on the
// shards' minima gives FindTransitions' result, so the merged graph has the same
// transitions, stats and graph-file bytes as BuildGraphFromFiles with the same files
// and params, except the stage timings (BuildReport::stages, total_seconds). The
// image is not kept (BuildOutput::image is empty after a merge).
// Only the dense search shards (candidate mode needs every window at once): with
// BuildMode::kAuto above dense_limit_frames, or kCandidates, a shard other than 0/1 fails
// with kInvalidArgument saying to use the dense mode.
#pragma once

#include <atomic>
#include <filesystem>
#include <vector>

#include "core/result.h"
#include "graph/build_part.h"
#include "graph/graph_builder.h"

namespace mg::graph {

// Progress stages: "load", "hygiene", "resample", "database", "contacts", "transitions".
Result<BuildPart> BuildShard(const std::vector<std::filesystem::path>& files_or_dirs, const BuildParams& params,
                             const MinimaShard& shard, const BuildProgress& progress = nullptr,
                             const std::atomic<bool>* cancel = nullptr);

// names[i] names parts[i] in messages. Fails (kInvalidArgument) on parts that do not
// join (CheckPartsJoin), input files that changed since (checksum) or a database that
// comes out different (another mograph version); otherwise as BuildGraph.
Result<BuildOutput> MergeShards(std::vector<BuildPart> parts, const std::vector<std::string>& names,
                                const BuildProgress& progress = nullptr, const std::atomic<bool>* cancel = nullptr);

}  // namespace mg::graph
