// Motion matching's nearest-feature search (graph/feature_search.h), one query
// at a time on one thread (docs/quality.md, "Motion matching"):
//
//   Nearest/cmu, BruteForce/cmu   the features of the cmu/ graph's database
//   Nearest/{cmu,1h}/near         queries near what the motion does (below)
//   Nearest/1h,  BruteForce/1h    the same rows replicated to one hour of motion
//                                 (each copy's raw features moved by 1% of the
//                                 group scale of noise, so copies are not identical)
//   Nearest/{cmu,1h}/sse          the x86-64 baseline kernel (SearchKernel::kSse) instead
//                                 of the CPU's widest (the others, kAuto; stderr names it)
//
// Queries (fixed seed): the pose part of a random candidate frame and the
// trajectory part of another (what a controller asks: "from this pose, go
// there"), the default weights. Counter: candidates.
//
// Graph: --graph FILE or $MOGRAPH_GRAPH, else built from $MOGRAPH_DATA/cmu.
// Run:  build/bench/feature_search_bench [--graph FILE] --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "bench_graph.h"
#include "graph/feature_search.h"

namespace mg {
namespace {

std::string g_graph_file;

struct Set {
  graph::FeatureDatabase features;
  graph::FeatureIndex index, sse;  // kAuto, kSse
  std::vector<std::vector<float>> queries, near_queries;
};

const char* KernelName(graph::SearchKernel k) {
  switch (k) {
    case graph::SearchKernel::kAvx2: return "avx2";
    case graph::SearchKernel::kSse: return "sse";
    case graph::SearchKernel::kPortable: return "portable";
    default: return "auto";
  }
}

// near = false: the pose of one random candidate, the future of another (a sudden
// change of command). near = true: one candidate's row with its trajectory part
// moved by normal noise of 0.3 (normalised units: 0.3 of the group's spread), a
// command close to what the motion does anyway, as most of a controller's are.
std::vector<std::vector<float>> MakeQueries(const graph::FeatureIndex& ix, int n, bool near) {
  std::mt19937 rng(11);
  std::normal_distribution<float> noise(0, 0.3f);
  std::uniform_int_distribution<int> pick(0, ix.size() - 1);
  std::vector<std::vector<float>> qs;
  const int traj = graph::GroupInfo(graph::kTrajectoryPosition).begin;
  for (int i = 0; i < n; ++i) {
    std::vector<float> q(graph::kFeatureDims);
    float future[graph::kFeatureDims];
    ix.CopyRow(pick(rng), q.data());
    ix.CopyRow(pick(rng), future);
    for (int d = traj; d < graph::kFeatureDims; ++d) q[d] = near ? q[d] + noise(rng) : future[d];
    qs.push_back(std::move(q));
  }
  return qs;
}

const Set* Cmu() {
  static const Set* set = [] () -> const Set* {
    auto loaded = bench::LoadOrBuildBenchGraph(g_graph_file);
    if (!loaded.ok()) {
      std::fprintf(stderr, "%s\n", loaded.error().message.c_str());
      return nullptr;
    }
    const graph::ServingGraphPtr g = loaded.value();
    const graph::MatchingTables* mt = g->matching();
    if (!mt) {
      std::fprintf(stderr, "%s\n", g->matching_error().c_str());
      return nullptr;
    }
    auto* s = new Set{mt->features, mt->index, graph::FeatureIndex(mt->features, graph::SearchKernel::kSse), {}, {}};
    s->queries = MakeQueries(s->index, 1024, false);
    s->near_queries = MakeQueries(s->index, 1024, true);
    std::fprintf(stderr, "cmu: %d frames (%.1f s), %d candidates, kernel %s\n", s->features.num_frames,
                 s->features.num_frames * s->features.frame_time, s->index.size(), KernelName(s->index.kernel()));
    return s;
  }();
  return set;
}

const Set* Hour() {
  static const Set* set = [] () -> const Set* {
    const Set* c = Cmu();
    if (!c) return nullptr;
    const graph::FeatureDatabase& src = c->features;
    const int copies = static_cast<int>(std::ceil(3600.0 / (src.num_frames * src.frame_time)));
    graph::FeatureDatabase fd = src;
    fd.num_frames = src.num_frames * copies;
    fd.raw.clear();
    fd.candidate.clear();
    std::mt19937 rng(5);
    std::normal_distribution<float> noise(0, 0.01f);
    for (int k = 0; k < copies; ++k) {
      for (size_t i = 0; i < src.raw.size(); ++i)
        fd.raw.push_back(src.raw[i] + (k == 0 ? 0.f : noise(rng) * src.scale[graph::GroupOfDim(static_cast<int>(i % graph::kFeatureDims))]));
      fd.candidate.insert(fd.candidate.end(), src.candidate.begin(), src.candidate.end());
    }
    auto* s = new Set{fd, graph::FeatureIndex(fd), graph::FeatureIndex(fd, graph::SearchKernel::kSse), {}, {}};
    s->queries = c->queries;
    s->near_queries = c->near_queries;
    std::fprintf(stderr, "1 h: %d copies, %d frames (%.1f s), %d candidates\n", copies, fd.num_frames,
                 fd.num_frames * fd.frame_time, s->index.size());
    return s;
  }();
  return set;
}

void Run(benchmark::State& state, const Set* s, bool brute, bool near = false, bool sse = false) {
  if (!s) {
    state.SkipWithError("no feature set (see stderr)");
    return;
  }
  const auto w2 = graph::FeatureIndex::SquaredWeights(s->features.default_weights);
  size_t q = 0;
  long long sum = 0;
  for (auto _ : state) {
    const auto& qs = near ? s->near_queries : s->queries;
    const float* query = qs[q++ % qs.size()].data();
    const graph::FeatureIndex& ix = sse ? s->sse : s->index;
    const graph::FeatureMatch m = brute ? ix.NearestBruteForce(query, w2) : ix.Nearest(query, w2);
    sum += m.frame;
    benchmark::DoNotOptimize(sum);
  }
  state.counters["candidates"] = s->index.size();

}

void BM_NearestCmu(benchmark::State& st) { Run(st, Cmu(), false); }
void BM_BruteForceCmu(benchmark::State& st) { Run(st, Cmu(), true); }
void BM_NearestHour(benchmark::State& st) { Run(st, Hour(), false); }
void BM_BruteForceHour(benchmark::State& st) { Run(st, Hour(), true); }
void BM_NearCmu(benchmark::State& st) { Run(st, Cmu(), false, true); }
void BM_NearHour(benchmark::State& st) { Run(st, Hour(), false, true); }
void BM_NearestCmuSse(benchmark::State& st) { Run(st, Cmu(), false, false, true); }
void BM_NearestHourSse(benchmark::State& st) { Run(st, Hour(), false, false, true); }
BENCHMARK(BM_NearCmu)->Name("Nearest/cmu/near")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_NearHour)->Name("Nearest/1h/near")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_NearestCmu)->Name("Nearest/cmu")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_BruteForceCmu)->Name("BruteForce/cmu")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_NearestHour)->Name("Nearest/1h")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_BruteForceHour)->Name("BruteForce/1h")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_NearestCmuSse)->Name("Nearest/cmu/sse")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_NearestHourSse)->Name("Nearest/1h/sse")->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace mg

int main(int argc, char** argv) {
  std::vector<char*> rest;
  for (int i = 0; i < argc; ++i) {
    if (std::strcmp(argv[i], "--graph") == 0 && i + 1 < argc) {
      mg::g_graph_file = argv[++i];
      continue;
    }
    rest.push_back(argv[i]);
  }
  int n = static_cast<int>(rest.size());
  benchmark::Initialize(&n, rest.data());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
