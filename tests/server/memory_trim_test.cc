// server/memory_trim.h: freed heap memory below a chunk still in use stays
// resident until malloc_trim; the trimmer gives it back after NoteRelease, and
// only then.
#include "server/memory_trim.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <thread>
#include <vector>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace mg::server {
namespace {

#if defined(__GLIBC__)
// Under AddressSanitizer (scripts/test.sh's sanitizer pass) malloc is ASan's allocator,
// not glibc's: mallinfo2 reports no heap and malloc_trim has nothing to give back, so
// these tests have nothing to measure there (the Release pass runs them).
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAsanAllocator = true;
#elif defined(__has_feature)
constexpr bool kAsanAllocator = __has_feature(address_sanitizer);
#else
constexpr bool kAsanAllocator = false;
#endif

TEST(MemoryTrimTest, GivesFreedHeapPagesBackAfterARelease) {
  if (kAsanAllocator) GTEST_SKIP() << "ASan's allocator replaces glibc malloc: no glibc heap to trim";
  // 1,600 blocks of 64 KB (below malloc's mmap threshold: they come from the heap),
  // touched, then a small block after them that pins the top of the heap, then the
  // 100 MB freed: it stays resident (free can only shrink the heap from the top).
  // free's own trimming of the top is switched off for this process (M_TRIM_THRESHOLD):
  // after other tests the 64-byte pin can come from a hole lower in the heap, the freed
  // blocks then merge into the top chunk and free gave them back itself (seen once in
  // the whole binary: 45 MB resident before the trim, the test passed alone).
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  std::vector<void*> blocks;
  for (int i = 0; i < 1600; ++i) {
    void* p = std::malloc(64 << 10);
    std::memset(p, 1, 64 << 10);
    blocks.push_back(p);
  }
  void* pin = std::malloc(64);
  std::memset(pin, 1, 64);
  for (void* p : blocks) std::free(p);
  const double before = ReadMemoryStats().resident_bytes;
  ASSERT_GT(before, 0);

  MemoryTrimmer trimmer(std::chrono::milliseconds(50));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(trimmer.trims(), 0) << "trimmed without a release";
  const double untouched = ReadMemoryStats().resident_bytes;
  EXPECT_GT(untouched, before - 20e6) << "the freed blocks left without a trim: the test shows nothing";

  trimmer.NoteRelease();
  for (int i = 0; i < 100 && trimmer.trims() == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(trimmer.trims(), 1);
  const double after = ReadMemoryStats().resident_bytes;
  EXPECT_LT(after, before - 60e6) << "resident " << before / 1e6 << " MB -> " << after / 1e6 << " MB";
  std::free(pin);
}

TEST(MemoryTrimTest, ReadsTheProcessAndHeapFigures) {
  if (kAsanAllocator) GTEST_SKIP() << "ASan's allocator replaces glibc malloc: mallinfo2 reports no heap";
  const MemoryStats s = ReadMemoryStats();
  EXPECT_GT(s.resident_bytes, 1e6);
  EXPECT_GT(s.heap_in_use_bytes, 0);
  EXPECT_GE(s.heap_free_bytes, 0);
  std::vector<char> grow(50 << 20, 1);
  EXPECT_GT(ReadMemoryStats().heap_in_use_bytes, s.heap_in_use_bytes + 40e6);
}
#endif

}  // namespace
}  // namespace mg::server
