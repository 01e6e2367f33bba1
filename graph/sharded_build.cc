#include "graph/sharded_build.h"

#include <chrono>
#include <string>
#include <utility>

#include "graph/build_stages.h"
#include "graph/stage_runner.h"

namespace mg::graph {
namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

Result<ClipSet> Load(const std::vector<std::filesystem::path>& files, StageRunner& stages) {
  return stages.Run(BuildStage::kLoad, [&](const StageContext&) { return LoadStage(files); });
}

}  // namespace

Result<BuildPart> BuildShard(const std::vector<std::filesystem::path>& files_or_dirs, const BuildParams& params,
                             const MinimaShard& shard, const BuildProgress& progress,
                             const std::atomic<bool>* cancel) {
  MG_RETURN_IF_ERROR(ValidateBuildParams(params));
  if (shard.count < 1 || shard.index < 0 || shard.index >= shard.count)
    return MakeError(ErrorCode::kInvalidArgument, "build: shard: expected 0 <= index < count, got " +
                                                      std::to_string(shard.index) + "/" + std::to_string(shard.count));
  if (params.mode == BuildMode::kCandidates && shard.count > 1)
    return MakeError(ErrorCode::kInvalidArgument,
                     "build: transitions: candidate mode cannot be sharded: its neighbour search and descents need "
                     "every window; use the dense mode for a sharded build (--mode dense)");
  BuildReport rep;
  StageRunner stages(progress, cancel, &rep);
  auto loaded = Load(files_or_dirs, stages);
  if (!loaded.ok()) return loaded.error();
  BuildPart part;
  part.params = params;
  part.inputs = loaded->sources;
  auto prepared = RunDatabaseStages(std::move(loaded).value(), params, stages);
  if (!prepared.ok()) return prepared.error();
  part.database_fingerprint = DatabaseFingerprint(*prepared->db, prepared->contacts);
  BuildParams block_params = params;
  block_params.image_size = 0;  // parts do not carry the picture (TransitionParamsFor copies it unchecked)
  const Clock::time_point t0 = Clock::now();
  auto minima = stages.Run(BuildStage::kTransitions, [&](const StageContext& ctx) {
    return TransitionBlockStage(prepared->db, std::move(prepared->contacts), block_params, shard, ctx);
  });
  if (!minima.ok()) return minima.error();
  part.seconds = Since(t0);
  part.minima = std::move(minima).value();
  return part;
}

Result<BuildOutput> MergeShards(std::vector<BuildPart> parts, const std::vector<std::string>& names,
                                const BuildProgress& progress, const std::atomic<bool>* cancel) {
  MG_RETURN_IF_ERROR(CheckPartsJoin(parts, names));
  const Clock::time_point t_total = Clock::now();
  const BuildPart& first = parts.front();
  const BuildParams params = first.params;
  BuildOutput out;
  BuildReport& rep = out.report;
  StageRunner stages(progress, cancel, &rep);
  std::vector<std::filesystem::path> files;
  for (const ClipSource& s : first.inputs) files.emplace_back(s.path);
  auto loaded = Load(files, stages);
  if (!loaded.ok()) return loaded.error();
  for (size_t i = 0; i < first.inputs.size(); ++i) {
    const ClipSource &was = first.inputs[i], &now = loaded->sources[i];
    if (now.name != was.name || now.source_checksum != was.source_checksum)
      return MakeError(ErrorCode::kInvalidArgument,
                       "build --merge: input " + was.path + " changed since the shards ran (checksum " +
                           std::to_string(now.source_checksum) + ", the parts have " +
                           std::to_string(was.source_checksum) + ")");
  }
  auto prepared = RunDatabaseStages(std::move(loaded).value(), params, stages);
  if (!prepared.ok()) return prepared.error();
  if (DatabaseFingerprint(*prepared->db, prepared->contacts) != first.database_fingerprint)
    return MakeError(ErrorCode::kInvalidArgument,
                     "build --merge: the database built here differs from the one the shards searched (same files "
                     "and params: another mograph version?)");
  std::vector<TransitionMinima> minima;
  for (BuildPart& p : parts) minima.push_back(std::move(p.minima));
  auto found = stages.Run(BuildStage::kTransitions, [&](const StageContext& ctx) {
    return MergeTransitionsStage(prepared->db, std::move(prepared->contacts), params, std::move(minima), &rep, ctx);
  });
  if (!found.ok()) return found.error();
  if (cancel && cancel->load()) return MakeError(ErrorCode::kCancelled, "build: cancelled");
  auto graph = stages.Run(BuildStage::kGraph, [&](const StageContext&) {
    return GraphStage(prepared->db, std::move(found->candidates), params, &rep);
  });
  if (!graph.ok()) return graph.error();
  out.graph = std::move(graph).value();
  rep.total_seconds = Since(t_total);
  return out;
}

}  // namespace mg::graph
