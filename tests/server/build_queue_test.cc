#include "server/build_queue.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

namespace mg::server {
namespace {

TEST(BuildQueue, RunsAtMostWorkersAtOnce) {
  BuildQueue q(2);
  std::atomic<int> running{0}, peak{0}, done{0};
  for (int i = 0; i < 8; ++i) {
    ASSERT_TRUE(q.Submit([&] {
      const int now = running.fetch_add(1) + 1;
      int p = peak.load();
      while (now > p && !peak.compare_exchange_weak(p, now)) {
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      running.fetch_sub(1);
      done.fetch_add(1);
    }));
  }
  q.WaitIdle();
  EXPECT_EQ(done.load(), 8);
  EXPECT_EQ(peak.load(), 2);
  EXPECT_EQ(q.running(), 0);
  EXPECT_EQ(q.queued(), 0);
}

TEST(BuildQueue, ShutdownDropsQueuedFinishesRunning) {
  BuildQueue q(1);
  std::atomic<bool> release{false}, started{false};
  std::atomic<int> ran{0};
  ASSERT_TRUE(q.Submit([&] {
    started = true;
    while (!release) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    ran.fetch_add(1);
  }));
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(q.Submit([&] { ran.fetch_add(1); }));
  while (!started) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  EXPECT_EQ(q.queued(), 3);
  std::thread releaser([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    release = true;
  });
  EXPECT_EQ(q.Shutdown(), 3);
  releaser.join();
  EXPECT_EQ(ran.load(), 1);
  EXPECT_FALSE(q.Submit([] {}));
}

}  // namespace
}  // namespace mg::server
