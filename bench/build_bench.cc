// Whole-build benchmark (graph/graph_builder.h), wall time:
//   BuildFromFiles/<set>  LoadClips + BuildGraph: what `mograph build --bvh DIR` does,
//                         minus saving (the number the 10 s target is about)
//   LoadClips/<set>       reading + parsing the BVH files (+ FNV-1a checksums)
//   BuildGraph/<set>      the pipeline from parsed clips (hygiene .. SCC graph)
//   SaveLoad/<set>        SerializeGraph + ParseGraph (incl. rebuilding the graph)
// for the shared cmu/ and cmu_daz/ folders with default BuildParams (auto threshold,
// contacts on, auto mode) on all hardware threads. Counters: working-rate frames,
// candidate and kept transitions, SCC share, peak RSS of the process (MB, getrusage:
// a high-water mark over everything run so far, so run one benchmark per process to
// read it per case, e.g. --benchmark_filter=BuildFromFiles/cmu$).
//
// Data: $MOGRAPH_DATA/{cmu,cmu_daz} (default ../shared/data/bvh next to the repository).
// Run:  build/bench/build_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>

#include "graph/graph_builder.h"
#include "graph/graph_file.h"

namespace mg {
namespace {

std::filesystem::path DataDir() {
  const char* env = std::getenv("MOGRAPH_DATA");
  return env && *env ? std::filesystem::path(env) : std::filesystem::path(MOGRAPH_DEFAULT_DATA);
}

double PeakRssMb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;  // Linux: kilobytes
}

struct Loaded {
  std::vector<core::Motion> clips;
  std::vector<graph::ClipSource> sources;
  bool ok = false;
};

const Loaded& Clips(const std::string& set) {
  static std::map<std::string, Loaded> cache;
  auto it = cache.find(set);
  if (it != cache.end()) return it->second;
  Loaded l;
  auto r = graph::LoadClips({DataDir() / set}, &l.sources);
  if (r.ok()) {
    l.clips = std::move(r).value();
    l.ok = true;
  } else {
    std::fprintf(stderr, "%s: %s (set MOGRAPH_DATA)\n", set.c_str(), r.error().message.c_str());
  }
  return cache.emplace(set, std::move(l)).first->second;
}

void SetCounters(benchmark::State& state, const graph::BuildReport& r) {
  state.counters["frames"] = r.frames_in;
  state.counters["candidates"] = r.candidate_transitions;
  state.counters["transitions"] = r.transitions;
  state.counters["scc_share"] = r.scc_share;
  state.counters["threshold"] = r.threshold;
  state.counters["peak_rss_MB"] = PeakRssMb();
}

void BM_BuildFromFiles(benchmark::State& state, const std::string& set) {
  graph::BuildReport last;
  for (auto _ : state) {
    auto out = graph::BuildGraphFromFiles({DataDir() / set}, graph::BuildParams{});
    if (!out.ok()) {
      state.SkipWithError(out.error().message.c_str());
      return;
    }
    last = out->report;
  }
  SetCounters(state, last);
  for (const auto& s : last.stages) state.counters["s_" + s.stage] = s.seconds;
}

void BM_LoadClips(benchmark::State& state, const std::string& set) {
  size_t frames = 0;
  for (auto _ : state) {
    std::vector<graph::ClipSource> sources;
    auto r = graph::LoadClips({DataDir() / set}, &sources);
    if (!r.ok()) {
      state.SkipWithError(r.error().message.c_str());
      return;
    }
    frames = 0;
    for (const auto& m : r.value()) frames += m.num_frames();
  }
  state.counters["source_frames"] = static_cast<double>(frames);
}

void BM_BuildGraph(benchmark::State& state, const std::string& set) {
  const Loaded& l = Clips(set);
  if (!l.ok) {
    state.SkipWithError("no clips");
    return;
  }
  graph::BuildReport last;
  for (auto _ : state) {
    state.PauseTiming();
    std::vector<core::Motion> clips = l.clips;
    std::vector<graph::ClipSource> sources = l.sources;
    state.ResumeTiming();
    auto out = graph::BuildGraph(std::move(clips), std::move(sources), graph::BuildParams{});
    if (!out.ok()) {
      state.SkipWithError(out.error().message.c_str());
      return;
    }
    last = out->report;
  }
  SetCounters(state, last);
}

void BM_SaveLoad(benchmark::State& state, const std::string& set) {
  const Loaded& l = Clips(set);
  if (!l.ok) {
    state.SkipWithError("no clips");
    return;
  }
  auto out = graph::BuildGraph(l.clips, l.sources, graph::BuildParams{});
  if (!out.ok()) {
    state.SkipWithError(out.error().message.c_str());
    return;
  }
  size_t bytes = 0;
  for (auto _ : state) {
    const std::string file = graph::SerializeGraph(*out->graph, graph::BuildParams{}, out->report);
    auto loaded = graph::ParseGraph(file);
    if (!loaded.ok()) {
      state.SkipWithError(loaded.error().message.c_str());
      return;
    }
    bytes = file.size();
    benchmark::DoNotOptimize(loaded->graph->num_edges());
  }
  state.counters["file_MB"] = static_cast<double>(bytes) / (1 << 20);
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * bytes));
}

#define MG_BUILD_BENCH(fn, set)                                                               \
  BENCHMARK_CAPTURE(fn, set, std::string(#set))->Unit(benchmark::kMillisecond)->UseRealTime() \
      ->Iterations(3)

MG_BUILD_BENCH(BM_BuildFromFiles, cmu);
MG_BUILD_BENCH(BM_BuildFromFiles, cmu_daz);
MG_BUILD_BENCH(BM_LoadClips, cmu);
MG_BUILD_BENCH(BM_LoadClips, cmu_daz);
MG_BUILD_BENCH(BM_BuildGraph, cmu);
MG_BUILD_BENCH(BM_BuildGraph, cmu_daz);
MG_BUILD_BENCH(BM_SaveLoad, cmu);
MG_BUILD_BENCH(BM_SaveLoad, cmu_daz);

}  // namespace
}  // namespace mg

BENCHMARK_MAIN();
