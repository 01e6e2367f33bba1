#include "server/request_watchdog.h"

namespace mg::server {

RequestWatchdog::RequestWatchdog(const std::atomic<bool>* stopping) : stopping_(stopping) {
  thread_ = std::thread([this] { Run(); });
}

RequestWatchdog::~RequestWatchdog() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    done_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void RequestWatchdog::Add(Ticket* t) {
  std::lock_guard<std::mutex> lock(mu_);
  if (stopping_ && stopping_->load()) t->cancel.store(true);
  tickets_.insert(t);
}

void RequestWatchdog::Remove(Ticket* t) {
  std::lock_guard<std::mutex> lock(mu_);
  tickets_.erase(t);
}

void RequestWatchdog::Run() {
  std::unique_lock<std::mutex> lock(mu_);
  while (!done_) {
    cv_.wait_for(lock, std::chrono::milliseconds(10));
    const bool stop = stopping_ && stopping_->load();
    const auto now = std::chrono::steady_clock::now();
    for (Ticket* t : tickets_) {
      if (t->cancel.load()) continue;
      if (!stop && now > t->deadline) t->expired.store(true);
      if (stop || now > t->deadline) t->cancel.store(true);
    }
  }
}

}  // namespace mg::server
