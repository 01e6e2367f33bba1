// Cancels requests in flight when their hard deadline passes or the server stops.
// A request registers a Ticket (its cancel flag and deadline) for as long as it
// runs and hands &ticket.cancel to the work (graph::Synthesize polls it in every
// stage: pose tables, search, rendering); one thread checks every ticket every
// 10 ms, so a stop is seen within ~10 ms plus the work's own polling interval.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <set>
#include <thread>

namespace mg::server {

class RequestWatchdog {
 public:
  struct Ticket {
    std::atomic<bool> cancel{false};
    std::atomic<bool> expired{false};  // cancelled because the deadline passed (not a stop)
    std::chrono::steady_clock::time_point deadline;
  };
  // `stopping`: when it becomes true every ticket is cancelled.
  explicit RequestWatchdog(const std::atomic<bool>* stopping);
  ~RequestWatchdog();
  RequestWatchdog(const RequestWatchdog&) = delete;
  RequestWatchdog& operator=(const RequestWatchdog&) = delete;

  void Add(Ticket* t);
  void Remove(Ticket* t);

 private:
  void Run();
  const std::atomic<bool>* stopping_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::set<Ticket*> tickets_;
  bool done_ = false;
  std::thread thread_;
};

}  // namespace mg::server
