// One graph build as run by a BuildQueue worker: load the clips, run
// graph::BuildGraph with progress and cancellation, render the distance picture,
// save through the registry. Every outcome ends in the entry's state (ready or
// failed with a message) and in the log; nothing escapes as an exception.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <vector>

#include "core/motion.h"
#include "core/result.h"
#include "graph/motion_database.h"
#include "server/graph_registry.h"
#include "server/log.h"

namespace mg::server {

struct LoadedClips {
  std::vector<core::Motion> clips;
  std::vector<graph::ClipSource> sources;  // one per clip
};

// Produces the input clips; runs on the worker thread. May poll *cancel.
using ClipLoader = std::function<Result<LoadedClips>(const std::atomic<bool>* cancel)>;

// Overall progress for a BuildGraph stage (a name of graph::kBuildStages with a
// weight: "hygiene" .. "graph") at `fraction` of that stage: loading takes
// [0, 0.05), BuildGraph [0.05, 0.95), saving the rest; unknown stages keep the
// previous value (returns a negative number).
double BuildStageProgress(std::string_view stage, double fraction);

// Runs the build for `entry` (already registered as building).
void RunBuildJob(GraphRegistry& registry, const std::shared_ptr<GraphEntry>& entry, const ClipLoader& loader,
                 const LogSink& log);

}  // namespace mg::server
