// Graceful shutdown on SIGTERM / SIGINT without doing work in a signal handler:
// the signals are blocked in every thread (BlockShutdownSignals, called before any
// thread is created, so every later thread inherits the mask) and one watcher
// thread takes them with sigtimedwait and calls back from ordinary thread context
// (where HttpServer::Stop is safe to call). A second signal while shutting down
// ends the process at once (exit status 1) for a user who does not want to wait.
#pragma once

#include <atomic>
#include <functional>
#include <thread>

namespace mg::server {

// Blocks SIGINT and SIGTERM for the calling thread (and threads it creates later).
void BlockShutdownSignals();

class ShutdownSignalWatcher {
 public:
  // on_signal(signo) runs on the watcher thread, once.
  explicit ShutdownSignalWatcher(std::function<void(int)> on_signal);
  ~ShutdownSignalWatcher();  // stops and joins the watcher thread
  ShutdownSignalWatcher(const ShutdownSignalWatcher&) = delete;
  ShutdownSignalWatcher& operator=(const ShutdownSignalWatcher&) = delete;

 private:
  std::atomic<bool> done_{false};
  std::thread thread_;
};

}  // namespace mg::server
