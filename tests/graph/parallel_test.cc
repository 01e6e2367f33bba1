#include "graph/parallel.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

namespace mg::graph {
namespace {

TEST(ParallelForTest, EveryItemRunsOnceInChunksOfAtMostTheGrain) {
  for (int threads : {1, 2, 5}) {
    for (size_t grain : {size_t{1}, size_t{7}, size_t{1000}}) {
      const size_t n = 2503;
      std::vector<std::atomic<int>> runs(n);
      std::atomic<bool> chunk_too_big{false}, slot_out_of_range{false};
      ParallelFor(threads, n, grain, [&](const ParallelChunk& c) {
        if (c.end - c.begin > grain || c.end <= c.begin) chunk_too_big = true;
        if (c.slot < 0 || c.slot >= threads) slot_out_of_range = true;
        for (size_t i = c.begin; i < c.end; ++i) ++runs[i];
      });
      for (size_t i = 0; i < n; ++i) ASSERT_EQ(runs[i].load(), 1) << "item " << i << ", " << threads << " threads";
      EXPECT_FALSE(chunk_too_big) << threads << " threads, grain " << grain;
      EXPECT_FALSE(slot_out_of_range) << threads << " threads, grain " << grain;
    }
  }
}

TEST(ParallelForTest, OneThreadRunsEverythingOnTheCaller) {
  std::vector<size_t> order;
  bool all_on_caller = true;
  const std::thread::id me = std::this_thread::get_id();
  ParallelFor(1, 100, 1, [&](const ParallelChunk& c) {
    all_on_caller = all_on_caller && c.on_caller && c.slot == 0 && std::this_thread::get_id() == me;
    for (size_t i = c.begin; i < c.end; ++i) order.push_back(i);
  });
  EXPECT_TRUE(all_on_caller);
  std::sort(order.begin(), order.end());
  ASSERT_EQ(order.size(), 100u);
  for (size_t i = 0; i < order.size(); ++i) EXPECT_EQ(order[i], i);
}

// Per-slot partial results need no lock: no two chunks that overlap in time share a slot,
// and at most max_threads run at once.
TEST(ParallelForTest, SlotsAreExclusiveAndCapTheConcurrency) {
  const int threads = 3;
  std::vector<std::atomic<int>> busy(threads);
  std::atomic<int> running{0}, most{0};
  std::atomic<bool> shared{false};
  std::mutex mu;
  std::set<std::thread::id> callers;
  ParallelFor(threads, 64, 1, [&](const ParallelChunk& c) {
    if (busy[c.slot].fetch_add(1) != 0) shared = true;
    const int now = ++running;
    for (int m = most.load(); now > m && !most.compare_exchange_weak(m, now);) {
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    if (c.on_caller) {
      std::lock_guard<std::mutex> lock(mu);
      callers.insert(std::this_thread::get_id());
    }
    --running;
    --busy[c.slot];
  });
  EXPECT_FALSE(shared);
  EXPECT_LE(most.load(), threads);
  EXPECT_LE(callers.size(), 1u);  // on_caller is the calling thread only
  if (!callers.empty()) {
    EXPECT_EQ(*callers.begin(), std::this_thread::get_id());
  }
}

TEST(ParallelForTest, NoItemsCallsNothing) {
  bool called = false;
  ParallelFor(4, 0, 1, [&](const ParallelChunk&) { called = true; });
  EXPECT_FALSE(called);
}

}  // namespace
}  // namespace mg::graph
