// Synthesis speed (docs/quality.md, "Speed"): wall time of graph::Synthesize
// (validation, search, render with foot cleanup, report) for walks of 10 s, 30 s
// and 120 s of motion along four path shapes, on the full shared cmu/ graph.
//
//   Synth/<shape>/<seconds>   shape: straight, turn (a 90-degree corner halfway),
//                             s_curve (90-degree arcs of radius 3 m turning
//                             alternately left and right), circle (laps of a
//                             circle of radius 3 m)
//
// Path lengths: seconds x the graph's walking speed (measured once: the speed of
// a synthesized straight walk of 20 body lengths), so a straight walk lasts about
// that long (curves take longer: the walks slow down to turn). Metres -> file units with --units-per-metre (default
// 17.73, the CMU factor of the data README). Paths start at the origin heading +Z.
// Request: the defaults (horizon 3 s, commit 1 s, foot cleanup on, the graph's
// frame rate) except deadline_ms = 60000, so the time is the search's own cost
// rather than the 2 s default deadline (the deadline_hit counter says if it was
// reached anyway).
// Counters: motion_s (output seconds), realtime_x (motion seconds per wall
// second: the target is >= 100), search_ms (the search part), expanded (search
// nodes), rounds, progress and dev_bl (mean path deviation, body lengths),
// deadline_hit.
//
// Graph: --graph FILE or $MOGRAPH_GRAPH (a saved graph), else built once from
// $MOGRAPH_DATA/cmu (default ../shared/data/bvh) with default BuildParams.
// Run:  build/bench/synth_bench [--graph FILE] [--units-per-metre U] --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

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
#include "graph/synthesis.h"

namespace mg {
namespace {

using Clock = std::chrono::steady_clock;
using Eigen::Vector2d;

std::string g_graph_file;
double g_units_per_metre = 17.73;

struct Setup {
  graph::ServingGraphPtr serving;  // the graph and its tables (built at load, not timed)
  double speed = 0;  // typical walking speed, file units per second
  std::string error;
};

// The speed synthesized walks travel at on this graph, file units per second:
// a straight walk of 20 body lengths (the search's time term makes walks use the
// graph's brisk gaits, well above the clips' median floor speed).
Result<double> WalkingSpeed(const graph::ServingGraph& g) {
  const double length = 20 * g.graph().database().skeleton->CharacteristicLength();
  graph::SynthesisRequest r;
  r.path = {{0, 0}, {0, length}};
  r.deadline_ms = 60000;
  graph::SynthesisOptions o;
  o.render = false;
  auto res = graph::Synthesize(g, r, o);
  if (!res.ok()) return res.error();
  if (!(res->report.duration_s > 0)) return MakeError(ErrorCode::kInternal, "calibration walk has no duration");
  return length * res->report.progress / res->report.duration_s;
}

const Setup& GetSetup() {
  static const Setup setup = [] {
    Setup s;
    std::string file;
    const auto t0 = Clock::now();
    auto loaded = bench::LoadOrBuildBenchGraph(g_graph_file, &file);
    if (!loaded.ok()) {
      s.error = loaded.error().message + " (set MOGRAPH_DATA, --graph or MOGRAPH_GRAPH)";
      return s;
    }
    s.serving = loaded.value();
    auto speed = WalkingSpeed(*s.serving);
    if (!speed.ok()) {
      s.error = "walking speed: " + speed.error().message;
      s.serving.reset();
      return s;
    }
    s.speed = speed.value();
    const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
    std::fprintf(stderr, "synth_bench: graph %s in %.1f s: %d nodes, %d edges; walking speed %.2f units/s (%.2f m/s)\n",
                 file.c_str(), secs, s.serving->graph().num_nodes(), s.serving->graph().num_edges(), s.speed,
                 s.speed / g_units_per_metre);
    return s;
  }();
  return setup;
}

// An arc of radius r from the last point, heading h (atan2(dx, dz)), turning by
// `turn` radians (positive: towards +X), points every `step` units.
void AppendArc(std::vector<Vector2d>* pts, double r, double heading, double turn, double step) {
  const Vector2d from = pts->back();
  const double sign = turn > 0 ? 1.0 : -1.0;
  const Vector2d centre = from + sign * r * Vector2d(std::cos(heading), -std::sin(heading));
  const int n = std::max(2, static_cast<int>(std::ceil(std::abs(turn) * r / step)));
  for (int i = 1; i <= n; ++i) {
    const double h = heading + turn * i / n;
    pts->push_back(centre - sign * r * Vector2d(std::cos(h), -std::sin(h)));
  }
}

// A path of the given shape and length (file units).
std::vector<Vector2d> MakePath(const std::string& shape, double length) {
  const double upm = g_units_per_metre, r = 3 * upm, step = 0.1 * upm;
  if (shape == "straight") return {{0, 0}, {0, length}};
  if (shape == "turn") return {{0, 0}, {0, length / 2}, {length / 2, length / 2}};
  std::vector<Vector2d> p{{0, 0}};
  const double quarter = r * std::numbers::pi / 2;
  const int n = std::max(1, static_cast<int>(std::lround(length / quarter)));
  double heading = 0;
  for (int i = 0; i < n; ++i) {
    const double turn = shape == "circle" || i % 2 == 0 ? std::numbers::pi / 2 : -std::numbers::pi / 2;
    AppendArc(&p, r, heading, turn, step);
    heading += turn;
  }
  return p;
}

void BM_Synth(benchmark::State& state, const std::string& shape) {
  const Setup& s = GetSetup();
  if (!s.serving) {
    state.SkipWithError(s.error.c_str());
    return;
  }
  const double seconds = static_cast<double>(state.range(0));
  graph::SynthesisRequest r;
  r.path = MakePath(shape, seconds * s.speed);
  r.deadline_ms = 60000;
  graph::SynthesisReport rep;
  double wall = 0;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    auto res = graph::Synthesize(*s.serving, r);
    wall += std::chrono::duration<double>(Clock::now() - t0).count();
    if (!res.ok()) {
      state.SkipWithError(res.error().message.c_str());
      return;
    }
    rep = res->report;
    benchmark::DoNotOptimize(res->motion.num_frames());
  }
  const double per = wall / static_cast<double>(state.iterations());
  state.counters["motion_s"] = rep.duration_s;
  state.counters["realtime_x"] = rep.duration_s / per;
  state.counters["search_ms"] = 1000 * rep.search.seconds;
  state.counters["expanded"] = static_cast<double>(rep.search.expanded);
  state.counters["rounds"] = rep.search.rounds;
  state.counters["progress"] = rep.progress;
  state.counters["dev_bl"] = rep.path_error_mean_bl;
  state.counters["deadline_hit"] = rep.search.deadline_hit;
}

void Durations(benchmark::internal::Benchmark* b) {
  for (int s : {10, 30, 120}) b->Arg(s);
  b->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(0.5);
}

BENCHMARK_CAPTURE(BM_Synth, straight, std::string("straight"))->Apply(Durations);
BENCHMARK_CAPTURE(BM_Synth, turn, std::string("turn"))->Apply(Durations);
BENCHMARK_CAPTURE(BM_Synth, s_curve, std::string("s_curve"))->Apply(Durations);
BENCHMARK_CAPTURE(BM_Synth, circle, std::string("circle"))->Apply(Durations);

}  // namespace
}  // namespace mg

int main(int argc, char** argv) {
  // Our flags first (removed from argv), then Google Benchmark's.
  std::vector<char*> rest{argv[0]};
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--graph") && i + 1 < argc) {
      mg::g_graph_file = argv[++i];
    } else if (!std::strcmp(argv[i], "--units-per-metre") && i + 1 < argc) {
      mg::g_units_per_metre = std::atof(argv[++i]);
      if (!(mg::g_units_per_metre > 0)) {
        std::fprintf(stderr, "synth_bench: --units-per-metre must be > 0\n");
        return 2;
      }
    } else {
      rest.push_back(argv[i]);
    }
  }
  int n = static_cast<int>(rest.size());
  benchmark::Initialize(&n, rest.data());
  if (benchmark::ReportUnrecognizedArguments(n, rest.data())) return 2;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
