// The graph build: raw clips -> motion graph, as the stages of build_stages.h run in
// order (Clean -> Resample -> Database -> Contacts -> Transitions -> Graph; Load in
// front for files). Every stage reports progress and honours cancellation; every
// failure is an Error naming the clip or parameter involved.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/motion.h"
#include "core/result.h"
#include "graph/build_params.h"
#include "graph/build_report.h"
#include "graph/build_stages.h"
#include "graph/motion_database.h"
#include "graph/motion_graph.h"
#include "graph/transition_finder.h"

namespace mg::graph {

struct BuildOutput {
  MotionGraphPtr graph;  // frozen, shareable across threads; never null on success
  BuildReport report;    // every stage's fields (build_report.h), stage timings included
  // The window-start relative cost matrix, min-pooled to at most params.image_size
  // pixels a side (distance_image.h), for WriteDistancePng.
  DistanceImage image;
};

// What a build computes besides the graph and its report.
struct BuildOutputOptions {
  // BuildOutput::image. Off: the image stays empty (width 0) and the transition search
  // skips min-pooling every evaluated pair into it (a pass over the whole matrix and
  // ~3 x image_size^2 floats); the graph and the report are the same either way.
  bool distance_image = true;
};

// Progress: stage name and the fraction of that stage done, in [0, 1]. Called from the
// calling thread (the distance kernel may call it from its own thread: keep it cheap and
// thread-safe).
using BuildProgress = std::function<void(std::string_view stage, double fraction)>;

// Builds a graph. clips: as read (any frame rates, possibly with hygiene problems);
// sources: one per clip (empty = names taken from the clips). Fails with
// kInvalidArgument on bad params or when no clip survives, kUnsatisfiable when no
// usable strongly connected component exists ("... try a larger threshold"),
// kCancelled when *cancel becomes true.
Result<BuildOutput> BuildGraph(std::vector<core::Motion> clips, std::vector<ClipSource> sources,
                               const BuildParams& params, const BuildProgress& progress = nullptr,
                               const std::atomic<bool>* cancel = nullptr, const BuildOutputOptions& outputs = {});

// LoadStage with the clips and their sources apart.
Result<std::vector<core::Motion>> LoadClips(const std::vector<std::filesystem::path>& files_or_dirs,
                                            std::vector<ClipSource>* sources);

// LoadClips + BuildGraph.
Result<BuildOutput> BuildGraphFromFiles(const std::vector<std::filesystem::path>& files_or_dirs,
                                        const BuildParams& params, const BuildProgress& progress = nullptr,
                                        const std::atomic<bool>* cancel = nullptr,
                                        const BuildOutputOptions& outputs = {});

}  // namespace mg::graph
