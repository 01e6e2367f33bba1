// Motion-matching sessions: steering, determinism, expiry, limits, parallel steps.
#include "server/session_store.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <thread>

#include "../graph/generated_graph.h"

namespace mg::server {
namespace {

struct FakeClock {
  std::shared_ptr<std::atomic<long long>> ms = std::make_shared<std::atomic<long long>>(0);
  std::function<SessionStore::Clock::time_point()> fn() const {
    auto m = ms;
    return [m] { return SessionStore::Clock::time_point(std::chrono::milliseconds(m->load())); };
  }
};

TEST(SessionStore, MovesInTheCommandedDirectionDeterministically) {
  const graph::ServingGraphPtr& g = test::GeneratedServing();
  ASSERT_TRUE(g);
  SessionStore store;
  std::vector<std::vector<Eigen::Vector2d>> runs;
  for (int run = 0; run < 2; ++run) {
    auto id = store.Create("g", g, 0, 5, {}, {});
    ASSERT_TRUE(id.ok()) << id.error().message;
    StepInput in;
    in.velocity = Eigen::Vector2d(120, 0);  // +X at 1.2 m/s: a left turn from the start's +Z
    in.frames = 90;
    auto start = store.Peek("g", *id);
    ASSERT_TRUE(start.ok());
    auto r = store.Step("g", *id, in);
    ASSERT_TRUE(r.ok()) << r.error().message;
    ASSERT_EQ(r->frames.size(), 90u);
    auto r2 = store.Step("g", *id, in);
    ASSERT_TRUE(r2.ok());
    std::vector<Eigen::Vector2d> pos;
    for (const auto& f : r->frames) pos.push_back(f.position);
    for (const auto& f : r2->frames) pos.push_back(f.position);
    runs.push_back(pos);
    // Over the second 3 s the character goes mostly along +X.
    const Eigen::Vector2d d = r2->frames.back().position - r2->frames.front().position;
    EXPECT_GT(d.x(), 150) << d.transpose();
    EXPECT_GT(d.x(), 3 * std::abs(d.y())) << d.transpose();
    EXPECT_TRUE(store.Remove("g", *id));
    EXPECT_FALSE(store.Remove("g", *id));
  }
  EXPECT_EQ(runs[0], runs[1]);
}

TEST(SessionStore, ExpiresIdleSessionsAndBoundsTheCount) {
  const graph::ServingGraphPtr& g = test::GeneratedServing();
  ASSERT_TRUE(g);
  FakeClock clock;
  SessionLimits limits;
  limits.max_sessions = 3;
  limits.idle_timeout_s = 10;
  limits.max_frames_per_step = 50;
  SessionStore store(limits, clock.fn());
  std::vector<std::string> ids;
  for (int i = 0; i < 3; ++i) {
    auto id = store.Create("g", g, 0, 5, {}, {});
    ASSERT_TRUE(id.ok());
    ids.push_back(*id);
    if (i < 2) *clock.ms += 4000;  // created at 0, 4 and 8 s
  }
  bool at_limit = false;
  auto over = store.Create("g", g, 0, 5, {}, {}, &at_limit);
  ASSERT_FALSE(over.ok());
  EXPECT_TRUE(at_limit);
  EXPECT_NE(over.error().message.find("limit is 3"), std::string::npos) << over.error().message;
  // Frames per step are bounded; another graph's id does not reach the session.
  StepInput big;
  big.frames = 51;
  EXPECT_FALSE(store.Step("g", ids[2], big).ok());
  EXPECT_EQ(store.Step("other", ids[2], StepInput{}).error().code, ErrorCode::kNotFound);
  // At 12 s: the first (idle since 0 s) has expired; stepping the second keeps it.
  *clock.ms = 12000;
  EXPECT_TRUE(store.Step("g", ids[1], StepInput{}).ok());
  EXPECT_EQ(store.Step("g", ids[0], StepInput{}).error().code, ErrorCode::kNotFound);
  EXPECT_EQ(store.size(), 2);
  EXPECT_TRUE(store.Create("g", g, 0, 5, {}, {}).ok());
  // At 21 s the third (last used at 8 s) is gone, the second (12 s) is not.
  *clock.ms = 21000;
  EXPECT_EQ(store.Expire(), 1);
  EXPECT_TRUE(store.Step("g", ids[1], StepInput{}).ok());
  EXPECT_FALSE(store.Step("g", ids[2], StepInput{}).ok());
}

TEST(SessionStore, ParallelStepsOfDifferentSessions) {
  const graph::ServingGraphPtr& g = test::GeneratedServing();
  ASSERT_TRUE(g);
  SessionStore store;
  std::vector<std::string> ids;
  for (int i = 0; i < 8; ++i) ids.push_back(store.Create("g", g, 0, 5 + i, {}, {}).value());
  std::atomic<int> failures{0};
  std::vector<std::thread> threads;
  for (int i = 0; i < 8; ++i)
    threads.emplace_back([&, i] {
      StepInput in;
      in.velocity = Eigen::Vector2d(std::sin(i), std::cos(i)) * 100;
      for (int k = 0; k < 20; ++k)
        if (!store.Step("g", ids[i], in).ok()) ++failures;
    });
  for (auto& t : threads) t.join();
  EXPECT_EQ(failures.load(), 0);
}

}  // namespace
}  // namespace mg::server
