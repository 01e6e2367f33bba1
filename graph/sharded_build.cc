#include "graph/sharded_build.h"

#include <chrono>
#include <string>
#include <utility>

#include "graph/build_stages.h"

namespace mg::graph {
namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Runs stages with progress, cancellation and their wall time in report->stages, as
// BuildGraph does.
class Stages {
 public:
  Stages(const BuildProgress& progress, const std::atomic<bool>* cancel, BuildReport* report)
      : progress_(progress), cancel_(cancel), report_(report) {}
  template <class F>
  auto Run(BuildStage stage, const F& f) {
    const char* name = BuildStageName(stage);
    StageContext ctx;
    ctx.cancel = cancel_;
    if (progress_) ctx.progress = [this, name](double fraction) { progress_(name, fraction); };
    const Clock::time_point t0 = Clock::now();
    ctx.Progress(0);
    auto result = f(ctx);
    if (result.ok()) {
      ctx.Progress(1);
      report_->stages.push_back({name, Since(t0)});
    }
    return result;
  }

 private:
  const BuildProgress& progress_;
  const std::atomic<bool>* cancel_;
  BuildReport* report_;
};

struct Prepared {
  std::shared_ptr<const MotionDatabase> db;
  ContactMask contacts;
};

// Clean .. Contacts on loaded clips, as BuildGraph runs them.
Result<Prepared> Prepare(ClipSet loaded, const BuildParams& params, Stages& stages, BuildReport* rep) {
  auto pieces = stages.Run(BuildStage::kClean, [&](const StageContext& ctx) {
    return CleanStage(std::move(loaded), params, rep, ctx);
  });
  if (!pieces.ok()) return pieces.error();
  auto resampled = stages.Run(BuildStage::kResample, [&](const StageContext& ctx) {
    return ResampleStage(std::move(pieces).value(), params, rep, ctx);
  });
  if (!resampled.ok()) return resampled.error();
  auto db = stages.Run(BuildStage::kDatabase, [&](const StageContext& ctx) {
    return DatabaseStage(std::move(resampled).value(), params, rep, ctx);
  });
  if (!db.ok()) return db.error();
  Prepared out;
  out.db = std::move(db).value();
  auto contacts = stages.Run(BuildStage::kContacts, [&](const StageContext& ctx) {
    return ContactsStage(*out.db, params, rep, ctx);
  });
  if (!contacts.ok()) return contacts.error();
  out.contacts = std::move(contacts).value();
  return out;
}

Result<ClipSet> Load(const std::vector<std::filesystem::path>& files, const BuildProgress& progress, BuildReport* rep) {
  const Clock::time_point t0 = Clock::now();
  const char* load = BuildStageName(BuildStage::kLoad);
  if (progress) progress(load, 0);
  auto loaded = LoadStage(files);
  if (!loaded.ok()) return loaded.error();
  if (progress) progress(load, 1);
  rep->stages.push_back({load, Since(t0)});
  return loaded;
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
  Stages stages(progress, cancel, &rep);
  auto loaded = Load(files_or_dirs, progress, &rep);
  if (!loaded.ok()) return loaded.error();
  BuildPart part;
  part.params = params;
  part.inputs = loaded->sources;
  auto prepared = Prepare(std::move(loaded).value(), params, stages, &rep);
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
  Stages stages(progress, cancel, &rep);
  std::vector<std::filesystem::path> files;
  for (const ClipSource& s : first.inputs) files.emplace_back(s.path);
  auto loaded = Load(files, progress, &rep);
  if (!loaded.ok()) return loaded.error();
  for (size_t i = 0; i < first.inputs.size(); ++i) {
    const ClipSource &was = first.inputs[i], &now = loaded->sources[i];
    if (now.name != was.name || now.source_checksum != was.source_checksum)
      return MakeError(ErrorCode::kInvalidArgument,
                       "build --merge: input " + was.path + " changed since the shards ran (checksum " +
                           std::to_string(now.source_checksum) + ", the parts have " +
                           std::to_string(was.source_checksum) + ")");
  }
  auto prepared = Prepare(std::move(loaded).value(), params, stages, &rep);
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
