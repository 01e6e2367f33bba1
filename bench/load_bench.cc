// The load stage's loop (graph/build_stages.cc LoadStage: read, FNV-1a, ParseBvh per file
// on the threads), timed in-process, to compare the one-pass parse with the pieces
// (BvhReadOptions::motion_chunk_bytes) without process start and page faults in the way:
//   T=THREADS build/bench/load_bench ROUNDS DIR CHUNK_BYTES
// CHUNK_BYTES 0: the loop before session 17 (one pass per file, each file on one thread);
// > 0: a large file's rows in pieces on the stage's threads and its checksum beside its
// parse, as LoadStage does (256 KiB). The heap is kept as `mograph build` keeps it
// (tools/cli_build.cc KeepHeapForTheBuild). Prints the first round and the min / median
// over ROUNDS, ms.
#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "core/bvh_reader.h"
#include "core/file_io.h"
#include "graph/graph_file.h"
#include "graph/parallel.h"

namespace mg {
namespace {

void KeepHeap() {
  constexpr size_t kHeapReserve = size_t{512} << 20, kHugePage = size_t{2} << 20;
  if (mallopt(M_MMAP_THRESHOLD, 32 << 20) != 1) return;
  mallopt(M_TRIM_THRESHOLD, std::numeric_limits<int>::max());
  mallopt(M_ARENA_MAX, 1);
  mallopt(M_TOP_PAD, static_cast<int>(kHeapReserve));
  const uintptr_t before = reinterpret_cast<uintptr_t>(sbrk(0));
  void* volatile grow = std::malloc(1 << 20);
  std::free(grow);
  const uintptr_t after = reinterpret_cast<uintptr_t>(sbrk(0));
  mallopt(M_TOP_PAD, 64 << 20);
  const uintptr_t lo = (before + kHugePage - 1) / kHugePage * kHugePage, hi = after / kHugePage * kHugePage;
  if (hi > lo) madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
}

int Run(int rounds, const std::filesystem::path& dir, size_t chunk, int threads) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".bvh") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  core::BvhReadOptions read;
  read.motion_chunk_bytes = chunk;
  read.run_tasks = [threads](size_t n, const std::function<void(size_t)>& task) {
    graph::NestedParallelFor(threads, n, 1, [&](const graph::ParallelChunk& c) {
      for (size_t i = c.begin; i < c.end; ++i) task(i);
    });
  };
  std::vector<double> ms;
  for (int r = 0; r < rounds; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<Result<core::Motion>> parsed(files.size(), MakeError(ErrorCode::kInternal, "not read"));
    std::vector<uint64_t> sums(files.size());
    graph::ParallelFor(threads, files.size(), 1, [&](const graph::ParallelChunk& c) {
      for (size_t i = c.begin; i < c.end; ++i) {
        auto text = core::ReadFileToString(files[i]);
        if (!text.ok()) continue;
        const std::string& bytes = text.value();
        if (chunk == 0 || bytes.size() <= chunk) {
          sums[i] = graph::Fnv1a64(bytes);
          parsed[i] = core::ParseBvh(bytes, files[i].filename().string(), read);
          continue;
        }
        graph::NestedParallelFor(threads, 2, 1, [&](const graph::ParallelChunk& k) {
          for (size_t j = k.begin; j < k.end; ++j) {
            if (j == 0) {
              sums[i] = graph::Fnv1a64(bytes);
            } else {
              parsed[i] = core::ParseBvh(bytes, files[i].filename().string(), read);
            }
          }
        });
      }
    });
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    for (const auto& p : parsed)
      if (!p.ok()) {
        std::fprintf(stderr, "%s\n", p.error().message.c_str());
        return 1;
      }
  }
  const double first = ms.front();
  std::sort(ms.begin(), ms.end());
  std::printf("%zu files, chunk %zu bytes, %d threads: first %.2f ms, min %.2f, median %.2f ms\n", files.size(), chunk,
              threads, first, ms.front(), ms[ms.size() / 2]);
  return 0;
}

}  // namespace
}  // namespace mg

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: T=THREADS load_bench ROUNDS DIR CHUNK_BYTES\n");
    return 2;
  }
  mg::KeepHeap();
  const char* t = std::getenv("T");
  return mg::Run(std::max(1, std::atoi(argv[1])), argv[2], static_cast<size_t>(std::atoll(argv[3])),
                 t ? std::max(1, std::atoi(t)) : 2);
}
