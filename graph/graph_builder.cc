#include "graph/graph_builder.h"

#include <chrono>
#include <utility>

#include "graph/stage_runner.h"

namespace mg::graph {
namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// The params the transition search runs with: the build's, with image_size 0 (the
// finder's "no image") when no image is wanted. Only the search sees this copy; the
// graph file stores the caller's params.
BuildParams SearchParams(const BuildParams& params, const BuildOutputOptions& outputs) {
  BuildParams p = params;
  if (!outputs.distance_image) p.image_size = 0;
  return p;
}

}  // namespace

Result<BuildOutput> BuildGraph(std::vector<core::Motion> clips, std::vector<ClipSource> sources,
                               const BuildParams& params, const BuildProgress& progress,
                               const std::atomic<bool>* cancel, const BuildOutputOptions& outputs) {
  const Clock::time_point t_total = Clock::now();
  MG_RETURN_IF_ERROR(ValidateBuildParams(params));
  BuildOutput out;
  BuildReport& rep = out.report;
  StageRunner stages(progress, cancel, &rep);
  auto prepared = RunDatabaseStages(ClipSet{std::move(clips), std::move(sources)}, params, stages);
  if (!prepared.ok()) return prepared.error();
  const std::shared_ptr<const MotionDatabase> database = std::move(prepared->db);
  const BuildParams search_params = SearchParams(params, outputs);
  auto found = stages.Run(BuildStage::kTransitions, [&](const StageContext& ctx) {
    return TransitionsStage(database, std::move(prepared->contacts), search_params, &rep, ctx);
  });
  if (!found.ok()) return found.error();
  if (cancel && cancel->load()) return MakeError(ErrorCode::kCancelled, "build: cancelled");
  out.image = std::move(found->image);
  auto graph = stages.Run(BuildStage::kGraph, [&](const StageContext&) {
    return GraphStage(database, std::move(found->candidates), params, &rep);
  });
  if (!graph.ok()) return graph.error();
  out.graph = std::move(graph).value();
  rep.total_seconds = Since(t_total);
  return out;
}

Result<std::vector<core::Motion>> LoadClips(const std::vector<std::filesystem::path>& files_or_dirs,
                                            std::vector<ClipSource>* sources) {
  auto loaded = LoadStage(files_or_dirs);
  if (!loaded.ok()) return loaded.error();
  if (sources) *sources = std::move(loaded->sources);
  return std::move(loaded->clips);
}

Result<BuildOutput> BuildGraphFromFiles(const std::vector<std::filesystem::path>& files_or_dirs,
                                        const BuildParams& params, const BuildProgress& progress,
                                        const std::atomic<bool>* cancel, const BuildOutputOptions& outputs) {
  MG_RETURN_IF_ERROR(ValidateBuildParams(params));
  BuildReport load_report;
  StageRunner loading(progress, cancel, &load_report);
  auto loaded = loading.Run(BuildStage::kLoad, [&](const StageContext&) { return LoadStage(files_or_dirs); });
  if (!loaded.ok()) return loaded.error();
  const StageTime load = load_report.stages.front();
  auto out = BuildGraph(std::move(loaded->clips), std::move(loaded->sources), params, progress, cancel, outputs);
  if (!out.ok()) return out;
  out->report.stages.insert(out->report.stages.begin(), load);
  out->report.total_seconds += load.seconds;
  return out;
}

}  // namespace mg::graph
