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
// --suite: also the 40 paths of the random path suite (tests/path_suite.h, seed 11
// as synth_quality_bench), graph search (blend, default request) against motion
// matching, one row per path and method, then each method's summary (means over
// the paths, the largest maximum, the lowest progress).
//
// Graph: --graph FILE or $MOGRAPH_GRAPH, else built from $MOGRAPH_DATA/cmu.
// --units-per-metre U (default 17.73, CMU).
// Run:  build/bench/mm_quality_bench --graph cmu.graph [--suite]
#include <algorithm>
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

struct Row {
  std::string error;  // empty = ok
  int frames = 0, transitions = 0;
  double seconds = 0, ms_per_s = 0, us_per_query = -1, mean_bl = 0, max_bl = 0, progress = 0, skate = 0, accel = 0,
         floor_step = 0;
};

// One Synthesize call, timed, and its output measured.
Row Measure(const graph::ServingGraph& g, const graph::SynthesisRequest& r, double bl) {
  Row row;
  const auto t0 = Clock::now();
  auto res = graph::Synthesize(g, r);
  const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
  if (!res.ok()) {
    row.error = res.error().message;
    return row;
  }
  const graph::SynthesisReport& rep = res->report;
  row.frames = rep.frames;
  row.transitions = rep.transitions_used;
  row.seconds = rep.duration_s;
  row.ms_per_s = 1000 * secs / std::max(rep.duration_s, 1e-9);
  if (r.method == graph::SynthesisMethod::kMotionMatching && rep.search.rounds > 0)
    row.us_per_query = 1e6 * rep.search.seconds / rep.search.rounds;
  row.mean_bl = rep.path_error_mean / bl;
  row.max_bl = rep.path_error_max / bl;
  row.progress = rep.progress;
  row.skate = graph::MeasureFootSkate(res->motion).mean;
  row.accel = graph::MeasureJointAcceleration(res->motion).max;
  row.floor_step = graph::MeasureFloorJump({&res->motion}, g.graph().database().travel).max;
  return row;
}

void PrintRow(const std::string& path, const char* method, const Row& w) {
  if (!w.error.empty()) {
    std::printf("| %s | %s | failed: %s |\n", path.c_str(), method, w.error.c_str());
    return;
  }
  const std::string per_query = w.us_per_query >= 0 ? std::to_string(static_cast<int>(std::lround(w.us_per_query))) : "-";
  std::printf("| %s | %s | %d | %.1f | %d | %.1f | %s | %.3f | %.3f | %.3f | %.2f | %.0f | %.3f |\n", path.c_str(), method,
              w.frames, w.seconds, w.transitions, w.ms_per_s, per_query.c_str(), w.mean_bl, w.max_bl, w.progress, w.skate,
              w.accel, w.floor_step);
}

constexpr const char* kHeader =
    "| path | method | frames | s | transitions / switches | ms per output s | search us per query | mean dev bl | "
    "max dev bl | progress | skate mean u/s | max accel u/s^2 | max floor step u |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";

// The random path suite, graph search (blend) and motion matching; returns the failures.
int RunSuite(const graph::ServingGraph& g, double upm, double bl) {
  const auto paths = bench::Suite(upm, 11);
  std::printf("\n## Random path suite (seed 11, %zu paths)\n\n%s", paths.size(), kHeader);
  const char* names[2] = {"graph search (blend)", "motion matching"};
  std::vector<Row> rows[2];
  int failures = 0;
  for (size_t i = 0; i < paths.size(); ++i)
    for (int method = 0; method < 2; ++method) {
      graph::SynthesisRequest r;
      r.path = paths[i].points;
      if (method == 1) r.method = graph::SynthesisMethod::kMotionMatching;
      const Row w = Measure(g, r, bl);
      PrintRow(std::to_string(i) + " " + paths[i].kind + ": " + paths[i].what, names[method], w);
      std::fflush(stdout);
      if (!w.error.empty()) ++failures;
      else rows[method].push_back(w);
    }
  std::printf("\n| method | paths | mean dev bl (mean) | max dev bl (largest) | progress (mean / lowest) | skate mean u/s (mean) "
              "| max accel u/s^2 (median / largest) | ms per output s (mean) | switches or transitions per s (mean) |\n"
              "|---|---|---|---|---|---|---|---|---|\n");
  for (int method = 0; method < 2; ++method) {
    const std::vector<Row>& v = rows[method];
    if (v.empty()) continue;
    double mean = 0, maxd = 0, prog = 0, low = 1e9, skate = 0, ms = 0, tps = 0;
    std::vector<double> acc;
    for (const Row& w : v) {
      mean += w.mean_bl / v.size();
      maxd = std::max(maxd, w.max_bl);
      prog += w.progress / v.size();
      low = std::min(low, w.progress);
      skate += w.skate / v.size();
      ms += w.ms_per_s / v.size();
      tps += w.transitions / std::max(w.seconds, 1e-9) / v.size();
      acc.push_back(w.accel);
    }
    std::sort(acc.begin(), acc.end());
    std::printf("| %s | %zu | %.3f | %.3f | %.3f / %.3f | %.2f | %.0f / %.0f | %.1f | %.2f |\n", names[method], v.size(), mean,
                maxd, prog, low, skate, acc[acc.size() / 2], acc.back(), ms, tps);
  }
  return failures;
}

int Run(int argc, char** argv) {
  std::string graph_file;
  double upm = 17.73;
  bool suite = false;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--graph") == 0 && i + 1 < argc) graph_file = argv[++i];
    else if (std::strcmp(argv[i], "--units-per-metre") == 0 && i + 1 < argc) upm = std::atof(argv[++i]);
    else if (std::strcmp(argv[i], "--suite") == 0) suite = true;
    else {
      std::fprintf(stderr, "usage: mm_quality_bench [--graph FILE] [--units-per-metre U] [--suite]\n");
      return 2;
    }
  }
  auto loaded = bench::LoadOrBuildBenchGraph(graph_file);
  if (!loaded.ok()) {
    std::fprintf(stderr, "mm_quality_bench: %s\n", loaded.error().message.c_str());
    return 1;
  }
  const graph::ServingGraphPtr g = loaded.value();
  const graph::MotionDatabase& db = g->graph().database();
  const double bl = db.skeleton->CharacteristicLength();
  if (!g->matching()) {
    std::fprintf(stderr, "mm_quality_bench: %s\n", g->matching_error().c_str());
    return 1;
  }
  std::printf("graph: %d clips, %d frames; features ready at load (stored in the file or built then)\n\n",
              db.num_clips(), db.num_frames());
  std::printf("%s", kHeader);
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
      const Row w = Measure(*g, r, bl);
      PrintRow(p.name, name, w);
      if (!w.error.empty()) ++failures;
    }
  }
  if (suite) failures += RunSuite(*g, upm, bl);
  return failures == 0 ? 0 : 1;
}

}  // namespace
}  // namespace mg

int main(int argc, char** argv) { return mg::Run(argc, argv); }
