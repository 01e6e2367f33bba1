// A small worker pool for graph builds: at most `workers` jobs run at once, the
// rest wait in FIFO order. Jobs are plain functions; cancellation is the job's own
// business (each build watches its graph's cancel flag). Thread-safe.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace mg::server {

class BuildQueue {
 public:
  explicit BuildQueue(int workers);
  ~BuildQueue();  // Shutdown()
  BuildQueue(const BuildQueue&) = delete;
  BuildQueue& operator=(const BuildQueue&) = delete;

  // False after Shutdown() (the job is not run).
  bool Submit(std::function<void()> job);
  int running() const;
  int queued() const;
  // Stops taking jobs; queued jobs are dropped without running (callers record
  // their state themselves), running jobs finish; joins the workers. Returns the
  // number of queued jobs dropped. Idempotent.
  int Shutdown();
  // Blocks until no job is queued or running (tests).
  void WaitIdle();

 private:
  void Work();
  mutable std::mutex mu_;
  std::condition_variable cv_, idle_cv_;
  std::deque<std::function<void()>> jobs_;
  int running_ = 0;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace mg::server
