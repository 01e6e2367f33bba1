#include "server/build_job.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <fmt/format.h>
#include <mutex>

#include "core/format.h"
#include "graph/build_stages.h"
#include "graph/distance_image.h"
#include "graph/graph_builder.h"

namespace mg::server {
namespace {

// Job states around BuildGraph's stages (docs/api.md): the clips are read by the
// service's loader, not the Load stage, and saved by the registry.
constexpr const char* kLoadingState = "loading";
constexpr const char* kSavingState = "saving";

}  // namespace

double BuildStageProgress(std::string_view stage, double fraction) {
  double before = 0;
  for (const graph::BuildStageInfo& s : graph::kBuildStages) {
    if (s.weight > 0 && stage == s.name) {
      const double f = std::isfinite(fraction) ? std::clamp(fraction, 0.0, 1.0) : 0.0;
      return 0.05 + 0.9 * (before + s.weight * f);
    }
    before += s.weight;
  }
  return -1;
}

void RunBuildJob(GraphRegistry& registry, const std::shared_ptr<GraphEntry>& entry, const ClipLoader& loader,
                 const LogSink& log) {
  const std::string label = "build '" + entry->name + "' (" + entry->id + ")";
  try {
    if (entry->cancel.load()) {
      log(label + ": failed: cancelled before it started");
      registry.Fail(*entry, "cancelled");
      return;
    }
    const auto t0 = std::chrono::steady_clock::now();
    registry.SetProgress(*entry, kLoadingState, 0);
    log(label + ": loading clips");
    auto clips = loader(&entry->cancel);
    if (!clips.ok()) {
      log(label + ": failed: " + clips.error().message);
      registry.Fail(*entry, clips.error().message);
      return;
    }
    const api::GraphInfo info = GraphRegistry::Snapshot(*entry).info;
    log(label + ": " + std::to_string(clips->clips.size()) + " clips loaded, building");

    // Progress: update the entry on every call (cheap), log at most every 10 %.
    std::mutex log_mu;
    int last_logged_decile = -1;
    std::string last_stage;
    graph::BuildProgress progress = [&](std::string_view stage, double fraction) {
      const double p = BuildStageProgress(stage, fraction);
      if (p < 0) return;
      registry.SetProgress(*entry, stage, p);
      std::lock_guard<std::mutex> lock(log_mu);
      const int decile = static_cast<int>(p * 10);
      if (decile > last_logged_decile || stage != last_stage) {
        last_logged_decile = decile;
        last_stage = std::string(stage);
        log(label + ": " + std::string(stage) + " " + core::Percent(std::clamp(fraction, 0.0, 1.0)) + " (overall " +
            core::Percent(p) + ")");
      }
    };
    auto built = graph::BuildGraph(std::move(clips->clips), std::move(clips->sources), info.params, progress,
                                   &entry->cancel);
    if (!built.ok()) {
      const std::string message =
          built.error().code == ErrorCode::kCancelled ? "cancelled" : built.error().message;
      log(label + ": failed: " + message);
      registry.Fail(*entry, message);
      return;
    }
    registry.SetProgress(*entry, kSavingState, 0.96);
    std::string png;
    if (built->image.width > 0 && built->image.height > 0) {
      auto encoded = graph::EncodeDistancePng(built->image, built->graph.get(), built->graph->database());
      if (encoded.ok()) {
        png = std::move(encoded.value());
      } else {
        log(label + ": no distance picture: " + encoded.error().message);
      }
    }
    const graph::BuildReport report = built->report;
    Status saved = registry.Complete(*entry, std::move(built.value()), std::move(png));
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!saved.ok()) {
      log(label + ": failed: " + saved.error().message);
      return;
    }
    log(label + fmt::format(": ready in {:.2f} s: {} clips, {} frames kept of {}, {} nodes, {} edges, {} transitions, "
                            "threshold {:.4g}",
                            seconds, report.clips_kept, report.frames_kept, report.frames_in, report.nodes,
                            report.edges, report.transitions, report.threshold));
  } catch (const std::exception& e) {
    log(label + ": failed: internal error: " + e.what());
    registry.Fail(*entry, std::string("internal error: ") + e.what());
  } catch (...) {
    log(label + ": failed: internal error");
    registry.Fail(*entry, "internal error");
  }
}

}  // namespace mg::server
