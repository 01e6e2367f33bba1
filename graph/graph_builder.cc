#include "graph/graph_builder.h"

#include <chrono>
#include <utility>

namespace mg::graph {
namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Times the stages into report->stages and hands each its progress context.
class StageTimer {
 public:
  StageTimer(const BuildProgress& progress, const std::atomic<bool>* cancel, BuildReport* report)
      : progress_(progress), cancel_(cancel), report_(report) {}

  // Runs f(ctx) as `stage`: progress 0 before, 1 after a success, the wall time in the report.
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

}  // namespace

Result<BuildOutput> BuildGraph(std::vector<core::Motion> clips, std::vector<ClipSource> sources,
                               const BuildParams& params, const BuildProgress& progress,
                               const std::atomic<bool>* cancel) {
  const Clock::time_point t_total = Clock::now();
  MG_RETURN_IF_ERROR(ValidateBuildParams(params));
  BuildOutput out;
  BuildReport& rep = out.report;
  StageTimer timer(progress, cancel, &rep);
  ClipSet input{std::move(clips), std::move(sources)};
  auto pieces = timer.Run(BuildStage::kClean, [&](const StageContext& ctx) {
    return CleanStage(std::move(input), params, &rep, ctx);
  });
  if (!pieces.ok()) return pieces.error();
  auto resampled = timer.Run(BuildStage::kResample, [&](const StageContext& ctx) {
    return ResampleStage(std::move(pieces).value(), params, &rep, ctx);
  });
  if (!resampled.ok()) return resampled.error();
  auto db = timer.Run(BuildStage::kDatabase, [&](const StageContext& ctx) {
    return DatabaseStage(std::move(resampled).value(), params, &rep, ctx);
  });
  if (!db.ok()) return db.error();
  const std::shared_ptr<const MotionDatabase> database = std::move(db).value();
  auto contacts = timer.Run(BuildStage::kContacts, [&](const StageContext& ctx) {
    return ContactsStage(*database, params, &rep, ctx);
  });
  if (!contacts.ok()) return contacts.error();
  auto found = timer.Run(BuildStage::kTransitions, [&](const StageContext& ctx) {
    return TransitionsStage(database, std::move(contacts).value(), params, &rep, ctx);
  });
  if (!found.ok()) return found.error();
  if (cancel && cancel->load()) return MakeError(ErrorCode::kCancelled, "build: cancelled");
  out.image = std::move(found->image);
  auto graph = timer.Run(BuildStage::kGraph, [&](const StageContext&) {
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
                                        const std::atomic<bool>* cancel) {
  MG_RETURN_IF_ERROR(ValidateBuildParams(params));
  const Clock::time_point t0 = Clock::now();
  const char* load = BuildStageName(BuildStage::kLoad);
  if (progress) progress(load, 0);
  auto loaded = LoadStage(files_or_dirs);
  if (!loaded.ok()) return loaded.error();
  if (progress) progress(load, 1);
  const double load_seconds = Since(t0);
  auto out = BuildGraph(std::move(loaded->clips), std::move(loaded->sources), params, progress, cancel);
  if (!out.ok()) return out;
  out->report.stages.insert(out->report.stages.begin(), StageTime{load, load_seconds});
  out->report.total_seconds += load_seconds;
  return out;
}

}  // namespace mg::graph
