// `mograph build --shard I/N --out PART` and `mograph build --merge PART... --out GRAPH`
// (graph/sharded_build.h), called from tools/cli_build.cc.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "graph/graph_builder.h"

namespace mg::cli {

// Builds shard `shard` ("I/N", or "env": from SLURM_ARRAY_TASK_ID / JOB_COMPLETION_INDEX,
// tools/cli_shard.h) of the files' build and writes the part to `out` (its folder is
// created). Prints the part's figures (a table, or one JSON object with `json`).
void BuildShardPart(const std::vector<std::filesystem::path>& bvh, const graph::BuildParams& params,
                    const std::optional<std::string>& shard, const std::optional<int>& shard_count,
                    const std::string& out, bool json, const graph::BuildProgress& progress);

// Reads the parts (files, or folders: every *.mgpart in them), checks that they join
// and merges them; *params receives the parts' build params.
graph::BuildOutput MergeBuildParts(const std::vector<std::string>& parts, graph::BuildParams* params,
                                   const graph::BuildProgress& progress);

}  // namespace mg::cli
