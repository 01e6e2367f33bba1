#include "server/memory_trim.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace mg::server {

MemoryStats ReadMemoryStats() {
  MemoryStats s;
  if (std::FILE* f = std::fopen("/proc/self/statm", "r")) {
    long pages = 0, resident = 0;
    if (std::fscanf(f, "%ld %ld", &pages, &resident) == 2)
      s.resident_bytes = static_cast<double>(resident) * static_cast<double>(::sysconf(_SC_PAGESIZE));
    std::fclose(f);
  }
#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 33))
  const struct mallinfo2 mi = ::mallinfo2();
  s.heap_in_use_bytes = static_cast<double>(mi.uordblks + mi.hblkhd);
  s.heap_free_bytes = static_cast<double>(mi.fordblks);
#endif
  return s;
}

void LimitMallocArenas(int arenas) {
#if defined(__GLIBC__)
  if (arenas <= 0) arenas = 2 * static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  ::mallopt(M_ARENA_MAX, arenas);
#else
  (void)arenas;
#endif
}

MemoryTrimmer::MemoryTrimmer(std::chrono::milliseconds interval) : interval_(interval) {
  thread_ = std::thread([this] { Run(); });
}

MemoryTrimmer::~MemoryTrimmer() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    done_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void MemoryTrimmer::Run() {
  std::unique_lock<std::mutex> lock(mu_);
  while (!cv_.wait_for(lock, interval_, [this] { return done_; })) {
    if (!pending_.exchange(false, std::memory_order_relaxed)) continue;
#if defined(__GLIBC__)
    lock.unlock();
    ::malloc_trim(0);
    lock.lock();
#endif
    trims_.fetch_add(1);
  }
}

}  // namespace mg::server
