#include "tools/cli_build_shard.h"

#include <algorithm>
#include <fmt/format.h>
#include <iostream>
#include <system_error>

#include "graph/sharded_build.h"
#include "tools/cli_shard.h"
#include "tools/cli_util.h"

namespace mg::cli {

namespace fs = std::filesystem;

void BuildShardPart(const std::vector<fs::path>& bvh, const graph::BuildParams& params,
                    const std::optional<std::string>& shard, const std::optional<int>& shard_count,
                    const std::string& out, bool json, const graph::BuildProgress& progress) {
  const bool from_env = shard && *shard == "env";
  const ShardSpec spec = ResolveShard("build", from_env ? std::nullopt : shard, shard_count);
  if (from_env && spec.source == "default")
    Fail("build: --shard env: neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX is set; give --shard I/N");
  if (bvh.empty()) Fail("build --shard: --bvh is required (every shard and the merge read the same files)");
  std::error_code ec;
  const fs::path parent = fs::path(out).parent_path();
  if (!parent.empty()) fs::create_directories(parent, ec);
  if (ec) Fail("build: --out " + out + ": cannot create its folder: " + ec.message());
  graph::BuildPart part = Unwrap(graph::BuildShard(bvh, params, graph::MinimaShard{spec.index, spec.count}, progress));
  Check(graph::SaveBuildPart(part, out));
  const auto& m = part.minima;
  if (json) {
    PrintJson({{"part_file", out},
               {"shard", spec.ToString()},
               {"shard_from", spec.source},
               {"inputs", part.inputs.size()},
               {"frames", m.num_frames},
               {"mode", m.mode_used},
               {"minima", m.minima.size()},
               {"pairs_evaluated", m.pairs_evaluated},
               {"seconds", part.seconds}});
  } else {
    std::cout << out << "\n"
              << fmt::format("  {:<22} {} ({})\n", "shard", spec.ToString(), spec.source)
              << fmt::format("  {:<22} {} files, {} frames, {} mode\n", "inputs", part.inputs.size(), m.num_frames,
                        m.mode_used)
              << fmt::format("  {:<22} {} local minima, {} pairs evaluated in {:.2f} s\n", "block", m.minima.size(),
                        m.pairs_evaluated, part.seconds);
  }
}

graph::BuildOutput MergeBuildParts(const std::vector<std::string>& parts, graph::BuildParams* params,
                                   const graph::BuildProgress& progress) {
  std::vector<fs::path> files;
  for (const std::string& p : parts) {
    std::error_code ec;
    if (fs::is_directory(p, ec)) {
      std::vector<fs::path> in_dir;
      for (const auto& e : fs::directory_iterator(p, ec))
        if (e.path().extension() == ".mgpart" && !e.is_directory()) in_dir.push_back(e.path());
      if (ec) Fail("build --merge: " + p + ": " + ec.message());
      if (in_dir.empty()) Fail("build --merge: " + p + ": no .mgpart files in the folder");
      std::sort(in_dir.begin(), in_dir.end());
      files.insert(files.end(), in_dir.begin(), in_dir.end());
    } else {
      files.emplace_back(p);
    }
  }
  std::vector<graph::BuildPart> loaded;
  std::vector<std::string> names;
  for (const fs::path& f : files) {
    loaded.push_back(Unwrap(graph::LoadBuildPart(f)));
    names.push_back(f.string());
  }
  *params = loaded.front().params;
  Progress(fmt::format("merging {} parts (shards of {})", loaded.size(), loaded.front().minima.shard.count));
  return Unwrap(graph::MergeShards(std::move(loaded), names, progress));
}

}  // namespace mg::cli
