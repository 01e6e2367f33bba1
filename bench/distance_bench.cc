// Distance kernel benchmark: pairs of windows per second for
//   FastPath      DistanceKernel::ComputeBlock (GEMMs + diagonal window sums + closed form),
//                 the path it chooses (the widest the CPU has: AVX-512, AVX2); FastPathAvx2,
//                 FastPathEigen: those paths
//   GemmOnly      only the six Eigen matrix products ComputeBlock performs (same shapes,
//                 same float precision): "Eigen's own GEMM rate" for this job
//   EigenGemmWide the same products as single wide GEMMs (all N columns at once, no
//                 column blocking): another view of Eigen's rate
//   PairFloat     DistanceKernel::PairDistance (dot products per pair, candidate mode)
//   Reference     ReferenceWindowDistance (double, explicit windows and alignment)
// on the first N working-rate frames of the shared cmu/ set (30 fps; N = 0: all of it),
// single thread; plus the whole FindTransitions (dense, 2 threads; and candidates).
// Rows per iteration: 256 window starts (4 tiles of 64) against all N columns.
//
// Data: $MOGRAPH_DATA/cmu (default ../shared/data/bvh/cmu next to the repository).
// Run:  build/bench/distance_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <random>

#include "graph/build_stages.h"
#include "graph/distance_kernel.h"
#include "graph/transition_finder.h"
#include "graph/window_distance.h"

namespace mg {
namespace {

constexpr int kWindow = 10;
constexpr int kRows = 256;

std::filesystem::path DataDir() {
  const char* env = std::getenv("MOGRAPH_DATA");
  return env && *env ? std::filesystem::path(env) : std::filesystem::path(MOGRAPH_DEFAULT_DATA);
}

// All clips of cmu/, cleaned and at 30 fps, loaded once.
const std::vector<core::Motion>& AllClips() {
  static const std::vector<core::Motion> clips = [] {
    std::vector<std::filesystem::path> files;
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator(DataDir() / "cmu", ec))
      if (e.path().extension() == ".bvh") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    std::vector<core::Motion> out;
    auto db = graph::DatabaseFromFiles(files, graph::BuildParams{});
    if (db.ok()) {
      out = std::move(db.value()->clips);
    } else {
      std::fprintf(stderr, "no clips under %s (set MOGRAPH_DATA): %s\n", (DataDir() / "cmu").c_str(),
                   db.error().message.c_str());
    }
    return out;
  }();
  return clips;
}

struct Subset {
  graph::MotionDatabase db;
  graph::PoseCloud cloud;
  std::unique_ptr<graph::DistanceKernel> kernel;
  std::vector<uint8_t> contacts;
};

// The first n frames of the set (clips in name order, the last one cut); n = 0: all.
const Subset* GetSubset(int n) {
  static std::map<int, std::unique_ptr<Subset>> cache;
  auto it = cache.find(n);
  if (it != cache.end()) return it->second.get();
  std::vector<core::Motion> clips;
  int total = 0;
  for (const core::Motion& m : AllClips()) {
    if (n > 0 && total >= n) break;
    const int take = n > 0 ? std::min(m.num_frames(), n - total) : m.num_frames();
    if (take < 2 * kWindow + 1) continue;
    core::Motion piece = m.Slice(0, take);
    clips.push_back(std::move(piece));
    total += take;
  }
  auto s = std::make_unique<Subset>();
  auto db = graph::DatabaseStage(graph::ClipSet{std::move(clips), {}}, graph::BuildParams{});
  if (!db.ok()) return nullptr;
  s->db = std::move(*db.value());
  auto cloud = graph::BuildPoseCloud(s->db);
  if (!cloud.ok()) return nullptr;
  s->cloud = std::move(cloud.value());
  auto kernel = graph::DistanceKernel::Create(s->cloud, kWindow);
  if (!kernel.ok()) return nullptr;
  s->kernel = std::make_unique<graph::DistanceKernel>(std::move(kernel.value()));
  s->kernel->PackColumns(1);  // as the finder does before its tiles
  auto contacts = graph::ContactsStage(s->db, graph::BuildParams{});
  if (contacts.ok()) s->contacts = std::move(contacts.value());
  return (cache[n] = std::move(s)).get();
}

void SetRate(benchmark::State& state, const Subset& s, double pairs_per_iteration) {
  state.counters["N"] = s.cloud.num_frames;
  state.counters["pairs/s"] =
      benchmark::Counter(pairs_per_iteration * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void FastPath(benchmark::State& state, graph::DistanceBlockPath path) {
  const Subset* s = GetSubset(static_cast<int>(state.range(0)));
  if (!s) return state.SkipWithError("no data");
  if (!graph::DistanceKernel::Supported(path)) return state.SkipWithError("path not supported here");
  const int n = s->cloud.num_frames;
  graph::DistanceKernel::Workspace ws;
  std::vector<float> out(static_cast<size_t>(64) * n);
  for (auto _ : state) {
    for (int r0 = 0; r0 < kRows; r0 += 64) {
      s->kernel->ComputeBlock(r0, r0 + 64, 0, n, out.data(), n, &ws, path);
      benchmark::DoNotOptimize(out.data());
    }
  }
  SetRate(state, *s, static_cast<double>(kRows) * n);
  // Multiply-adds per window pair in the GEMMs: 5 P (frames) + 5 k (windows).
  state.counters["MAC/pair"] = 5.0 * s->cloud.num_points() + 5.0 * kWindow;
}
// The path ComputeBlock chooses (the widest the CPU has), AVX2's, and Eigen's.
void BM_FastPath(benchmark::State& state) { FastPath(state, graph::DistanceBlockPath::kAuto); }
void BM_FastPathAvx2(benchmark::State& state) { FastPath(state, graph::DistanceBlockPath::kAvx2); }
void BM_FastPathEigen(benchmark::State& state) { FastPath(state, graph::DistanceBlockPath::kEigen); }

// Tile height: rows per ComputeBlock call (the finder uses 64 + 2 halo rows).
void BM_FastPathTileRows(benchmark::State& state) {
  const Subset* s = GetSubset(0);
  if (!s) return state.SkipWithError("no data");
  const int n = s->cloud.num_frames, rows = static_cast<int>(state.range(0));
  graph::DistanceKernel::Workspace ws;
  std::vector<float> out(static_cast<size_t>(rows) * n);
  for (auto _ : state) {
    for (int r0 = 0; r0 < kRows; r0 += rows) {
      s->kernel->ComputeBlock(r0, r0 + rows, 0, n, out.data(), n, &ws);
      benchmark::DoNotOptimize(out.data());
    }
  }
  SetRate(state, *s, static_cast<double>(kRows) * n);
}

void BM_GemmOnly(benchmark::State& state) {
  const Subset* s = GetSubset(static_cast<int>(state.range(0)));
  if (!s) return state.SkipWithError("no data");
  const int n = s->cloud.num_frames;
  graph::DistanceKernel::Workspace ws;
  for (auto _ : state) {
    for (int r0 = 0; r0 < kRows; r0 += 64) {
      s->kernel->GemmOnly(r0, r0 + 64, 0, n, &ws);
      benchmark::DoNotOptimize(ws.s1.data());
    }
  }
  SetRate(state, *s, static_cast<double>(kRows) * n);
}

void BM_EigenGemmWide(benchmark::State& state) {
  // The same multiply-adds as GemmOnly for 64-row tiles, each product done as one
  // Eigen GEMM over all N columns (random data of the same shapes).
  const Subset* s = GetSubset(static_cast<int>(state.range(0)));
  if (!s) return state.SkipWithError("no data");
  const int n = s->cloud.num_frames, p = s->cloud.num_points(), k = kWindow;
  using M = graph::DistanceKernel::RowMatrix;
  const M fh = M::Random(n + k, 2 * p), fv = M::Random(n + k, p), wh = M::Random(n, 2 * k), wv = M::Random(n, k);
  M out1(64 + k - 1, n), out2(64, n);
  for (auto _ : state) {
    for (int r0 = 0; r0 < kRows; r0 += 64) {
      out1.noalias() = fh.middleRows(r0, 64 + k - 1) * fh.topRows(n).transpose();
      out1.noalias() = fh.middleRows(r0, 64 + k - 1) * fh.topRows(n).transpose();
      out1.noalias() = fv.middleRows(r0, 64 + k - 1) * fv.topRows(n).transpose();
      out2.noalias() = wh.middleRows(r0, 64) * wh.transpose();
      out2.noalias() = wh.middleRows(r0, 64) * wh.transpose();
      out2.noalias() = wv.middleRows(r0, 64) * wv.transpose();
      benchmark::DoNotOptimize(out1.data());
      benchmark::DoNotOptimize(out2.data());
    }
  }
  SetRate(state, *s, static_cast<double>(kRows) * n);
}

std::vector<std::pair<int, int>> RandomValidPairs(const Subset& s, int count) {
  std::mt19937 rng(1);
  std::uniform_int_distribution<int> any(0, s.cloud.num_frames - 1);
  std::vector<std::pair<int, int>> pairs;
  while (static_cast<int>(pairs.size()) < count) {
    const int a = any(rng), b = any(rng);
    if (s.kernel->valid(a) && s.kernel->valid(b)) pairs.emplace_back(a, b);
  }
  return pairs;
}

void BM_PairFloat(benchmark::State& state) {
  const Subset* s = GetSubset(static_cast<int>(state.range(0)));
  if (!s) return state.SkipWithError("no data");
  const auto pairs = RandomValidPairs(*s, 20000);
  for (auto _ : state)
    for (const auto& [a, b] : pairs) benchmark::DoNotOptimize(s->kernel->PairDistance(a, b));
  SetRate(state, *s, static_cast<double>(pairs.size()));
}

void BM_Reference(benchmark::State& state) {
  const Subset* s = GetSubset(static_cast<int>(state.range(0)));
  if (!s) return state.SkipWithError("no data");
  const auto pairs = RandomValidPairs(*s, 2000);
  for (auto _ : state)
    for (const auto& [a, b] : pairs) {
      auto r = graph::ReferenceWindowDistance(s->cloud, a, b, kWindow);
      benchmark::DoNotOptimize(r);
    }
  SetRate(state, *s, static_cast<double>(pairs.size()));
}

double PeakRssMb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

void RunFinder(benchmark::State& state, graph::TransitionFinderParams::Mode mode) {
  const Subset* s = GetSubset(static_cast<int>(state.range(0)));
  if (!s) return state.SkipWithError("no data");
  graph::TransitionFinderParams params;
  params.window_frames = kWindow;
  params.mode = mode;
  params.contact_mask = s->contacts;
  size_t transitions = 0;
  double threshold = 0;
  long long pairs = 0;
  for (auto _ : state) {
    auto r = graph::FindTransitions(s->db, params);
    if (!r.ok()) return state.SkipWithError(r.error().message.c_str());
    transitions = r->candidates.size();
    threshold = r->threshold_used;
    pairs = r->pairs_evaluated;
  }
  state.counters["N"] = s->cloud.num_frames;
  state.counters["transitions"] = static_cast<double>(transitions);
  state.counters["threshold"] = threshold;
  state.counters["pairs"] = static_cast<double>(pairs);
  state.counters["peak_rss_MB"] = PeakRssMb();
}

void BM_FindTransitionsDense(benchmark::State& state) { RunFinder(state, graph::TransitionFinderParams::Mode::kDense); }
void BM_FindTransitionsCandidates(benchmark::State& state) {
  RunFinder(state, graph::TransitionFinderParams::Mode::kCandidates);
}

void Sizes(benchmark::internal::Benchmark* b) {
  for (int n : {2000, 4000, 8000, 0}) b->Arg(n);
}

BENCHMARK(BM_FastPath)->Apply(Sizes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FastPathAvx2)->Apply(Sizes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FastPathEigen)->Apply(Sizes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FastPathTileRows)->Arg(32)->Arg(64)->Arg(128)->Arg(256)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GemmOnly)->Apply(Sizes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EigenGemmWide)->Apply(Sizes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PairFloat)->Apply(Sizes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Reference)->Apply(Sizes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FindTransitionsDense)->Apply(Sizes)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
BENCHMARK(BM_FindTransitionsCandidates)->Apply(Sizes)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

}  // namespace
}  // namespace mg

BENCHMARK_MAIN();
