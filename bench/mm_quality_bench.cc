// Motion matching against the graph search on the quality paths of
// docs/quality.md (the same four shapes as bench/synth_quality_bench.cc):
// for each path, graph::Synthesize with
//   graph search, blended transitions (the default request),
//   graph search, inertialized transitions ("transitions": "inertialize"),
//   motion matching ("method": "motion_matching", default matching options),
// all with foot cleanup on at the graph's frame rate, and the output measured
// with graph::MeasureMotionQuality's parts: path deviation (mean / max, body
// lengths), progress, foot skate (mean u/s), largest joint acceleration
// (u/s^2), largest floor step, transitions (motion matching: switches), and
// wall time per output second (ms per second of motion).
//
// Graph: --graph FILE or $MOGRAPH_GRAPH, else built from $MOGRAPH_DATA/cmu.
// --units-per-metre U (default 17.73, CMU).
// Run:  build/bench/mm_quality_bench --graph cmu.graph
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <numbers>
#include <string>
#include <vector>

#include "bench_graph.h"
#include "graph/motion_quality.h"
#include "graph/synthesis.h"
#include "path_suite.h"

namespace mg {
namespace {

using Clock = std::chrono::steady_clock;
using Eigen::Vector2d;

using bench::NamedPath;

int Run(int argc, char** argv) {
  std::string graph_file;
  double upm = 17.73;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--graph") == 0 && i + 1 < argc) graph_file = argv[++i];
    else if (std::strcmp(argv[i], "--units-per-metre") == 0 && i + 1 < argc) upm = std::atof(argv[++i]);
    else {
      std::fprintf(stderr, "usage: mm_quality_bench [--graph FILE] [--units-per-metre U]\n");
      return 2;
    }
  }
  auto loaded = bench::LoadOrBuildBenchGraph(graph_file);
  if (!loaded.ok()) {
    std::fprintf(stderr, "mm_quality_bench: %s\n", loaded.error().message.c_str());
    return 1;
  }
  const graph::MotionGraphPtr g = loaded.value();
  const graph::MotionDatabase& db = g->database();
  const double bl = db.skeleton->CharacteristicLength();
  std::string err;
  const auto t_feat = Clock::now();
  if (!g->matching(&err)) {
    std::fprintf(stderr, "mm_quality_bench: %s\n", err.c_str());
    return 1;
  }
  std::printf("graph: %d clips, %d frames; features ready in %.3f s (stored in the file or built now)\n\n",
              db.num_clips(), db.num_frames(), std::chrono::duration<double>(Clock::now() - t_feat).count());
  std::printf("| path | method | frames | s | transitions / switches | ms per output s | search us per query | mean dev bl | max dev bl | "
              "progress | skate mean u/s | max accel u/s^2 | max floor step u |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  int failures = 0;
  for (const NamedPath& p : bench::NamedPaths(upm)) {
    for (int method = 0; method < 3; ++method) {
      graph::SynthesisRequest r;
      r.path = p.points;
      const char* name = "graph search (blend)";
      if (method == 1) {
        r.transitions = graph::TransitionStyle::kInertialize;
        name = "graph search (inertialize)";
      } else if (method == 2) {
        r.method = graph::SynthesisMethod::kMotionMatching;
        name = "motion matching";
      }
      const auto t0 = Clock::now();
      auto res = graph::Synthesize(*g, r);
      const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
      if (!res.ok()) {
        std::printf("| %s | %s | failed: %s |\n", p.name.c_str(), name, res.error().message.c_str());
        ++failures;
        continue;
      }
      const graph::SynthesisReport& rep = res->report;
      const graph::FootSkate skate = graph::MeasureFootSkate(res->motion);
      const graph::Acceleration acc = graph::MeasureJointAcceleration(res->motion);
      const graph::FloorJump jump = graph::MeasureFloorJump({&res->motion}, db.travel);
      const std::string per_query = method == 2 && rep.search.rounds > 0
                                        ? std::to_string(static_cast<int>(std::lround(1e6 * rep.search.seconds / rep.search.rounds)))
                                        : std::string("-");
      std::printf("| %s | %s | %d | %.1f | %d | %.1f | %s | %.3f | %.3f | %.3f | %.2f | %.0f | %.3f |\n", p.name.c_str(), name,
                  rep.frames, rep.duration_s, rep.transitions_used, 1000 * secs / std::max(rep.duration_s, 1e-9), per_query.c_str(),
                  rep.path_error_mean / bl, rep.path_error_max / bl, rep.progress, skate.mean, acc.max, jump.max);
    }
  }
  return failures == 0 ? 0 : 1;
}

}  // namespace
}  // namespace mg

int main(int argc, char** argv) { return mg::Run(argc, argv); }
