#include "server/signal_watcher.h"

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <ctime>

namespace mg::server {
namespace {

sigset_t ShutdownSet() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  return set;
}

}  // namespace

void BlockShutdownSignals() {
  const sigset_t set = ShutdownSet();
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
}

ShutdownSignalWatcher::ShutdownSignalWatcher(std::function<void(int)> on_signal) {
  thread_ = std::thread([this, on_signal = std::move(on_signal)] {
    const sigset_t set = ShutdownSet();
    pthread_sigmask(SIG_BLOCK, &set, nullptr);
    bool signalled = false;
    while (!done_.load()) {
      timespec timeout{0, 100'000'000};  // 100 ms: also notices done_
      const int sig = sigtimedwait(&set, nullptr, &timeout);
      if (sig < 0) continue;  // EAGAIN (timeout) or EINTR
      if (signalled) {
        static const char kMsg[] = "serve: second signal: exiting now\n";
        (void)!::write(STDERR_FILENO, kMsg, sizeof kMsg - 1);
        std::_Exit(1);
      }
      signalled = true;
      on_signal(sig);
    }
  });
}

ShutdownSignalWatcher::~ShutdownSignalWatcher() {
  done_.store(true);
  if (thread_.joinable()) thread_.join();
}

}  // namespace mg::server
