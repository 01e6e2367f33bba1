// Graph construction pipeline: raw clips -> motion graph.
//
//   hygiene (core::AnalyzeClip / CleanClip: drop the synthetic T-pose, all-zero
//   frames, root jumps, frozen runs; split at bad frames)
//   -> resample to params.fps (core::Resample)
//   -> one skeleton (same topology required; differing channel layouts are merged)
//   -> MotionDatabase::Finalize (travel joint, floor trajectories)
//   -> foot contacts (core::DetectFootJoints / DetectContacts) -> contact mask
//   -> FindTransitions (aligned window distances, local minima below the threshold)
//   -> MotionGraph::Build (Boost.Graph, largest SCC, frozen CSR)
//
// Every stage reports progress and honours cancellation; every failure is an Error
// naming the clip or parameter involved.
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
#include "graph/motion_database.h"
#include "graph/motion_graph.h"
#include "graph/transition_finder.h"

namespace mg::graph {

struct BuildOutput {
  MotionGraphPtr graph;
  BuildReport report;
  DistanceImage image;  // min-pooled distance matrix, for WriteDistancePng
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
                               const std::atomic<bool>* cancel = nullptr);

// Reads BVH clips. Each entry is a .bvh file or a directory (all *.bvh directly in it,
// sorted by name; no recursion). Fills `sources` (name = file stem, path, FNV-1a 64
// checksum of the file bytes, source fps). Fails on the first unreadable file, or when
// no file is found.
Result<std::vector<core::Motion>> LoadClips(const std::vector<std::filesystem::path>& files_or_dirs,
                                            std::vector<ClipSource>* sources);

// The automatic threshold's second stage (TransitionFinderParams::refine_auto_threshold):
// the density rule alone (ResolveAutoThreshold) can leave most of a database outside
// the largest strongly connected component, i.e. unreachable by any search: on the
// shared CMU set it keeps 14 % of the frames, and searched walks then crawl along on
// the few slow clips that happen to connect. So the threshold is raised, if needed,
// to the smallest one at which the largest SCC holds kAutoSccShare of the frames:
//   t = min { c >= first_stage : scc_share(transitions costing < c) >= kAutoSccShare },
// searched over the candidates' own costs (bisection: the largest SCC only grows as
// transitions are added). When even every candidate below kAutoThresholdMax gives a
// smaller share, the target becomes the share that all of them give: the smallest
// threshold with the most connectivity the cap allows.
// Unit- and skeleton-free like the first stage; the description says what it found.
// candidates / minimum_cost: as refine_auto_threshold receives them (a transition
// is in at threshold c when its minimum_cost < c).
inline constexpr double kAutoSccShare = 0.5;
AutoThreshold ConnectivityThreshold(const std::shared_ptr<const MotionDatabase>& database,
                                    const std::vector<Transition>& candidates, const std::vector<float>& minimum_cost,
                                    double first_stage, int window_frames);

// LoadClips + BuildGraph.
Result<BuildOutput> BuildGraphFromFiles(const std::vector<std::filesystem::path>& files_or_dirs,
                                        const BuildParams& params, const BuildProgress& progress = nullptr,
                                        const std::atomic<bool>* cancel = nullptr);

}  // namespace mg::graph
