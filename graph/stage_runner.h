// Running the build's stages (build_stages.h) in a builder: BuildGraph
// (graph_builder.h) and the sharded build (sharded_build.h) share this runner, so
// progress, cancellation and the stage timings in BuildReport::stages work the same
// way in both.
#pragma once

#include <atomic>
#include <chrono>
#include <memory>

#include "core/result.h"
#include "graph/build_params.h"
#include "graph/build_report.h"
#include "graph/build_stages.h"
#include "graph/graph_builder.h"
#include "graph/motion_database.h"

namespace mg::graph {

// Runs stages one after another: each gets a StageContext with `cancel` and progress
// reported under its kBuildStages name, 0 before and 1 after a success; a successful
// stage's wall time is appended to report->stages. f(const StageContext&) returns a
// Result, returned as it is.
class StageRunner {
 public:
  StageRunner(const BuildProgress& progress, const std::atomic<bool>* cancel, BuildReport* report)
      : progress_(progress), cancel_(cancel), report_(report) {}

  template <class F>
  auto Run(BuildStage stage, const F& f) {
    const char* name = BuildStageName(stage);
    StageContext ctx;
    ctx.cancel = cancel_;
    if (progress_) ctx.progress = [this, name](double fraction) { progress_(name, fraction); };
    const auto t0 = std::chrono::steady_clock::now();
    ctx.Progress(0);
    auto result = f(ctx);
    if (result.ok()) {
      ctx.Progress(1);
      report_->stages.push_back({name, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()});
    }
    return result;
  }
  BuildReport* report() const { return report_; }

 private:
  const BuildProgress& progress_;
  const std::atomic<bool>* cancel_;
  BuildReport* report_;
};

// Clean, Resample, Database and Contacts run by `stages` (their report fields in
// stages.report()), as BuildGraph and the sharded build run them.
struct PreparedDatabase {
  std::shared_ptr<const MotionDatabase> db;
  ContactMask contacts;
};
Result<PreparedDatabase> RunDatabaseStages(ClipSet clips, const BuildParams& params, StageRunner& stages);

}  // namespace mg::graph
