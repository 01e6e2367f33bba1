#include "server/build_queue.h"

#include <algorithm>

namespace mg::server {

BuildQueue::BuildQueue(int workers) {
  const int n = std::max(1, workers);
  for (int i = 0; i < n; ++i) threads_.emplace_back([this] { Work(); });
}

BuildQueue::~BuildQueue() { Shutdown(); }

bool BuildQueue::Submit(std::function<void()> job) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stopping_) return false;
    jobs_.push_back(std::move(job));
  }
  cv_.notify_one();
  return true;
}

int BuildQueue::running() const {
  std::lock_guard<std::mutex> lock(mu_);
  return running_;
}

int BuildQueue::queued() const {
  std::lock_guard<std::mutex> lock(mu_);
  return static_cast<int>(jobs_.size());
}

int BuildQueue::Shutdown() {
  int dropped = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!stopping_) {
      stopping_ = true;
      dropped = static_cast<int>(jobs_.size());
      jobs_.clear();
    }
  }
  cv_.notify_all();
  for (std::thread& t : threads_)
    if (t.joinable()) t.join();
  idle_cv_.notify_all();
  return dropped;
}

void BuildQueue::WaitIdle() {
  std::unique_lock<std::mutex> lock(mu_);
  idle_cv_.wait(lock, [this] { return (jobs_.empty() && running_ == 0) || stopping_; });
}

void BuildQueue::Work() {
  for (;;) {
    std::function<void()> job;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [this] { return stopping_ || !jobs_.empty(); });
      if (stopping_) return;
      job = std::move(jobs_.front());
      jobs_.pop_front();
      ++running_;
    }
    job();  // jobs catch their own errors (see build_jobs.cc)
    {
      std::lock_guard<std::mutex> lock(mu_);
      --running_;
    }
    idle_cv_.notify_all();
  }
}

}  // namespace mg::server
