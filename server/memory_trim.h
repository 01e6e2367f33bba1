// What the server's memory is made of, and giving back what malloc keeps unused
// (issue 12's soak: RSS rose 30 -> 487 MB under mixed traffic).
//
// glibc's malloc gives each thread that contends for the allocator an arena of
// its own, up to 8 per core. The server serves every connection on a thread of its
// own (server/connection.h), so a synthesis's tables (tens to hundreds of MB, freed
// when it ends) land in whichever arena its connection's thread got; freed memory
// inside an arena, below chunks still in use, stays resident. Two measures:
//   - LimitMallocArenas (called by `mograph serve` before its threads start): at
//     most 2 arenas per core (the work runs on at most cores x 2 threads at once:
//     syntheses and builds are bounded by the limits);
//   - MemoryTrimmer: a thread that, at most once per interval and only after a
//     synthesis, build or delete ended (NoteRelease), calls malloc_trim(0), which
//     returns the free pages of every arena to the system.
// ReadMemoryStats gives the figures /metrics shows (resident set, heap in use,
// heap free) so a soak can tell a leak (heap in use grows) from retention (only
// the resident set grows). Elsewhere than glibc these do nothing / report -1.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

namespace mg::server {

struct MemoryStats {
  double resident_bytes = -1;  // VmRSS of the process (/proc/self/statm)
  double heap_in_use_bytes = -1;  // handed out by malloc, not freed (mallinfo2: uordblks + hblkhd)
  double heap_free_bytes = -1;    // free inside malloc's arenas (mallinfo2: fordblks), resident or not
};
MemoryStats ReadMemoryStats();

// mallopt(M_ARENA_MAX, arenas); arenas <= 0: 2 x hardware threads.
void LimitMallocArenas(int arenas = 0);

class MemoryTrimmer {
 public:
  explicit MemoryTrimmer(std::chrono::milliseconds interval = std::chrono::milliseconds(1000));
  ~MemoryTrimmer();
  MemoryTrimmer(const MemoryTrimmer&) = delete;
  MemoryTrimmer& operator=(const MemoryTrimmer&) = delete;

  // Something that held memory ended: trim at the next interval.
  void NoteRelease() { pending_.store(true, std::memory_order_relaxed); }
  long long trims() const { return trims_.load(); }

 private:
  void Run();
  const std::chrono::milliseconds interval_;
  std::atomic<bool> pending_{false};
  std::atomic<long long> trims_{0};
  std::mutex mu_;
  std::condition_variable cv_;
  bool done_ = false;
  std::thread thread_;
};

}  // namespace mg::server
