// Relayout identity over a whole clip set (issue 10): for every kind of core/relayout.h
// and for all kinds combined, every clip is re-expressed, written as BVH text
// (core/bvh_writer.h, with the OFFSETs the layout asks for), read back (core/bvh_reader.h)
// and its world joint and End Site positions compared with the original's after
// undoing the known world change (z-up, scale). Prints, per kind, the largest error in
// body lengths (core::MaxFrameExtent of the original) and the clip it comes from.
//
//   relayout_bench [--set cmu] [--precision 8] [--seed 1] [--benchmark_...]
// The set is $MOGRAPH_DATA/<set> (default ../shared/data/bvh/cmu). Exit status 1 when
// any error exceeds 1e-5 body lengths. Google Benchmark then times Relayout + FormatBvh
// of one clip (run with --benchmark_filter=. ; skipped by default).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "core/bvh_reader.h"
#include "core/bvh_writer.h"
#include "core/relayout.h"

namespace {

namespace fs = std::filesystem;
using namespace mg;

constexpr double kTolerance = 1e-5;  // body lengths

fs::path DataDir() {
  const char* env = std::getenv("MOGRAPH_DATA");
  return env && *env ? fs::path(env) : fs::path(MOGRAPH_DEFAULT_DATA);
}

std::vector<fs::path> Clips(const std::string& set) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(DataDir() / set, ec))
    if (e.path().extension() == ".bvh") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

const std::vector<std::string>& Specs() {
  static const std::vector<std::string> specs = {
      "static-root", "all-channels", "bone-x", "z-up", "scale=2.54", "orders=random", "rename",
      "static-root,all-channels,bone-x,z-up,scale=2.54,orders=random,rename",
      "standard",
      "static-root,all-channels,bone-x,z-up,scale=2.54,orders=random,rename,standard",
  };
  return specs;
}

void BM_RelayoutAndFormat(benchmark::State& state, const fs::path& clip) {
  auto m = core::ReadBvhFile(clip);
  auto steps = core::ParseRelayoutSpec(Specs()[7]);  // every kind but standard
  if (!m.ok() || !steps.ok()) {
    state.SkipWithError("cannot read the clip");
    return;
  }
  for (auto _ : state) {
    auto r = core::Relayout(*m, *steps);
    std::string text = core::FormatBvh(r->motion, {8, true});
    benchmark::DoNotOptimize(text.data());
  }
  state.counters["frames"] = m->num_frames();
}

}  // namespace

int main(int argc, char** argv) {
  std::string set = "cmu";
  core::BvhWriteOptions write;
  write.precision = 8;
  write.keep_position_offsets = true;
  core::RelayoutOptions options;
  bool timing = false;
  std::vector<char*> rest = {argv[0]};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--set" && i + 1 < argc) {
      set = argv[++i];
    } else if (a == "--precision" && i + 1 < argc) {
      write.precision = std::atoi(argv[++i]);
    } else if (a == "--seed" && i + 1 < argc) {
      options.seed = std::strtoull(argv[++i], nullptr, 10);
    } else {
      if (a.rfind("--benchmark_filter", 0) == 0) timing = true;
      rest.push_back(argv[i]);
    }
  }
  const std::vector<fs::path> clips = Clips(set);
  if (clips.empty()) {
    std::fprintf(stderr, "relayout_bench: no .bvh files in %s (set MOGRAPH_DATA)\n", (DataDir() / set).c_str());
    return 2;
  }
  std::printf("relayout identity: %zu clips of %s, written with %d significant digits, seed %llu\n", clips.size(),
              (DataDir() / set).c_str(), write.precision, static_cast<unsigned long long>(options.seed));
  std::printf("%-70s %14s  %s\n", "kinds", "max error (bl)", "worst clip");
  bool ok = true;
  for (const std::string& spec : Specs()) {
    auto steps = core::ParseRelayoutSpec(spec);
    if (!steps.ok()) return std::fprintf(stderr, "%s\n", steps.error().message.c_str()), 2;
    double worst = 0;
    std::string worst_clip;
    for (const fs::path& clip : clips) {
      auto m = core::ReadBvhFile(clip);
      if (!m.ok()) return std::fprintf(stderr, "%s\n", m.error().message.c_str()), 2;
      auto r = core::Relayout(*m, *steps, options);
      if (!r.ok()) return std::fprintf(stderr, "%s: %s\n", clip.c_str(), r.error().message.c_str()), 2;
      auto back = core::ParseBvh(core::FormatBvh(r->motion, write), clip.filename().string());
      if (!back.ok()) return std::fprintf(stderr, "%s\n", back.error().message.c_str()), 2;
      auto err = core::MaxRelayoutError(*m, *r, *back);
      if (!err.ok()) return std::fprintf(stderr, "%s: %s\n", clip.c_str(), err.error().message.c_str()), 2;
      const double rel = *err / core::MaxFrameExtent(*m);
      if (rel > worst) {
        worst = rel;
        worst_clip = clip.stem().string();
      }
    }
    ok = ok && worst <= kTolerance;
    std::printf("%-70s %14.3g  %s%s\n", spec.c_str(), worst, worst_clip.c_str(), worst <= kTolerance ? "" : "  FAIL");
  }
  if (timing) {
    benchmark::RegisterBenchmark("RelayoutAllKindsAndFormat", BM_RelayoutAndFormat, clips.front());
    int n = static_cast<int>(rest.size());
    benchmark::Initialize(&n, rest.data());
    benchmark::RunSpecifiedBenchmarks();
  }
  return ok ? 0 : 1;
}
