#include "server/connection.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace mg::server {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

// Shutdown is noticed within this long by a thread waiting for input.
constexpr milliseconds kPollSlice{100};

thread_local Connection* t_connection = nullptr;
thread_local bool t_shed = false;

int PollFor(socket_t sock, short events, milliseconds timeout) {
  pollfd p{sock, events, 0};
  const int ms = static_cast<int>(std::max<long long>(0, timeout.count()));
  for (;;) {
    const int r = ::poll(&p, 1, ms);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return r;
    return (p.revents & (events | POLLHUP | POLLERR)) ? 1 : 0;
  }
}

milliseconds Until(Clock::time_point t) {
  return std::chrono::duration_cast<milliseconds>(t - Clock::now()) + milliseconds(1);
}

void IpAndPort(const sockaddr_storage& addr, std::string& ip, int& port) {
  char buf[INET6_ADDRSTRLEN] = "";
  if (addr.ss_family == AF_INET) {
    const auto* a = reinterpret_cast<const sockaddr_in*>(&addr);
    ::inet_ntop(AF_INET, &a->sin_addr, buf, sizeof buf);
    port = ntohs(a->sin_port);
  } else if (addr.ss_family == AF_INET6) {
    const auto* a = reinterpret_cast<const sockaddr_in6*>(&addr);
    ::inet_ntop(AF_INET6, &a->sin6_addr, buf, sizeof buf);
    port = ntohs(a->sin6_port);
  }
  ip = buf;
}

}  // namespace

Connection* CurrentConnection() { return t_connection; }
void SetCurrentConnection(Connection* c) { t_connection = c; }
bool ShedCurrentConnection() { return t_shed; }

// ---- DeadlineStream ----------------------------------------------------------

DeadlineStream::DeadlineStream(socket_t sock, const api::Limits& limits, const std::atomic<bool>* stopping)
    : sock_(sock), limits_(limits), stopping_(stopping) {
  StartRequest();
}

void DeadlineStream::StartRequest() {
  phase_ = Phase::kRequest;
  deadline_ = Clock::now() + std::chrono::seconds(std::max(1, limits_.header_timeout_s));
  budget_ = limits_.max_header_bytes;
  failure_ = Failure::kNone;
}

void DeadlineStream::StartBody(uint64_t budget) {
  phase_ = Phase::kBody;
  deadline_ = Clock::now() + std::chrono::seconds(std::max(1, limits_.body_timeout_s));
  budget_ = budget;
}

void DeadlineStream::StartHandler() {
  phase_ = Phase::kHandler;
  budget_ = 0;
}

bool DeadlineStream::WaitForRequest(milliseconds timeout) {
  if (buf_pos_ < buf_len_) return true;
  const auto until = Clock::now() + timeout;
  for (;;) {
    if (stopping_ && stopping_->load()) return false;
    const milliseconds left = Until(until);
    if (left.count() <= 1) return false;
    const int r = PollFor(sock_, POLLIN, std::min(left, kPollSlice));
    if (r < 0) return false;
    if (r > 0) return true;
  }
}

bool DeadlineStream::WaitReadable() {
  if (buf_pos_ < buf_len_) return true;
  const auto idle_until = Clock::now() + std::chrono::seconds(std::max(1, limits_.read_timeout_s));
  const Failure timeout = phase_ == Phase::kBody ? Failure::kBodyTimeout : Failure::kHeaderTimeout;
  for (;;) {
    if (stopping_ && stopping_->load()) {
      failure_ = Failure::kStopping;
      return false;
    }
    const milliseconds left = std::min(Until(deadline_), Until(idle_until));
    if (left.count() <= 1) {
      failure_ = timeout;
      return false;
    }
    const int r = PollFor(sock_, POLLIN, std::min(left, kPollSlice));
    if (r < 0) return false;
    if (r > 0) return true;
  }
}

bool DeadlineStream::is_readable() const {
  if (buf_pos_ < buf_len_) return true;
  return PollFor(sock_, POLLIN, milliseconds(0)) > 0;
}

bool DeadlineStream::is_writable() const {
  return PollFor(sock_, POLLOUT, std::chrono::seconds(std::max(1, limits_.write_timeout_s))) > 0;
}

ssize_t DeadlineStream::read(char* ptr, size_t size) {
  if (failure_ != Failure::kNone || phase_ == Phase::kHandler) return -1;
  if (size == 0) return 0;
  if (budget_ == 0) {
    failure_ = phase_ == Phase::kBody ? Failure::kBodyTooLarge : Failure::kHeaderTooLarge;
    return -1;
  }
  size = static_cast<size_t>(std::min<uint64_t>(size, budget_));
  if (buf_pos_ >= buf_len_) {
    if (!WaitReadable()) return -1;
    buf_pos_ = buf_len_ = 0;
    for (;;) {
      // Large reads go straight to the caller; small ones (httplib's line reader
      // asks for one byte at a time) through the buffer.
      const ssize_t n = size >= sizeof buf_ ? ::recv(sock_, ptr, size, 0) : ::recv(sock_, buf_, sizeof buf_, 0);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
        if (!WaitReadable()) return -1;
        continue;
      }
      if (n <= 0) return n;  // 0: the client closed
      if (size >= sizeof buf_) {
        budget_ -= static_cast<uint64_t>(n);
        return n;
      }
      buf_len_ = static_cast<size_t>(n);
      break;
    }
  }
  const size_t n = std::min(size, buf_len_ - buf_pos_);
  std::memcpy(ptr, buf_ + buf_pos_, n);
  buf_pos_ += n;
  budget_ -= n;
  return static_cast<ssize_t>(n);
}

ssize_t DeadlineStream::write(const char* ptr, size_t size) {
  for (;;) {
    if (PollFor(sock_, POLLOUT, std::chrono::seconds(std::max(1, limits_.write_timeout_s))) <= 0) return -1;
    const ssize_t n = ::send(sock_, ptr, size, MSG_NOSIGNAL);
    if (n < 0 && (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK)) continue;
    return n;
  }
}

void DeadlineStream::get_remote_ip_and_port(std::string& ip, int& port) const {
  sockaddr_storage addr{};
  socklen_t len = sizeof addr;
  if (::getpeername(sock_, reinterpret_cast<sockaddr*>(&addr), &len) == 0) IpAndPort(addr, ip, port);
}

void DeadlineStream::get_local_ip_and_port(std::string& ip, int& port) const {
  sockaddr_storage addr{};
  socklen_t len = sizeof addr;
  if (::getsockname(sock_, reinterpret_cast<sockaddr*>(&addr), &len) == 0) IpAndPort(addr, ip, port);
}

// ---- ConnectionPool ------------------------------------------------------------

ConnectionPool::ConnectionPool(int max_threads, int max_queued)
    : max_threads_(std::max(1, max_threads)), max_queued_(std::max(0, max_queued)) {}

ConnectionPool::~ConnectionPool() { shutdown(); }

void ConnectionPool::enqueue(std::function<void()> fn) {
  {
    std::unique_lock<std::mutex> lock(mu_);
    const int outstanding = busy_ + static_cast<int>(jobs_.size());
    if (!shutdown_ && outstanding < max_threads_ + max_queued_) {
      jobs_.push_back(std::move(fn));
      if (idle_ >= static_cast<int>(jobs_.size())) {
        cv_.notify_one();
      } else if (static_cast<int>(threads_.size()) < max_threads_) {
        threads_.emplace_back([this] { Work(); });
      }  // else: it waits for a thread to finish its connection
      return;
    }
    ++shed_;
  }
  // Full: the job answers 503 and closes without blocking (see HttpServer).
  t_shed = true;
  fn();
  t_shed = false;
}

void ConnectionPool::Work() {
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    ++idle_;
    cv_.wait(lock, [this] { return shutdown_ || !jobs_.empty(); });
    --idle_;
    if (jobs_.empty()) return;  // shutdown_ and nothing left
    std::function<void()> fn = std::move(jobs_.front());
    jobs_.pop_front();
    ++busy_;
    lock.unlock();
    fn();
    fn = nullptr;
    lock.lock();
    --busy_;
  }
}

void ConnectionPool::shutdown() {
  std::vector<std::thread> threads;
  {
    std::lock_guard<std::mutex> lock(mu_);
    shutdown_ = true;
    threads.swap(threads_);
  }
  cv_.notify_all();
  for (std::thread& t : threads)
    if (t.joinable()) t.join();
  // Jobs queued with no thread left to run them (every thread had exited): run here.
  for (;;) {
    std::function<void()> fn;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (jobs_.empty()) break;
      fn = std::move(jobs_.front());
      jobs_.pop_front();
    }
    fn();
  }
}

ConnectionPool::Counts ConnectionPool::counts() const {
  std::lock_guard<std::mutex> lock(mu_);
  return Counts{busy_, static_cast<int>(jobs_.size()), shed_};
}

// ---- closing -------------------------------------------------------------------

void WriteAndClose(socket_t sock, const std::string& response) {
  char sink[4096];
  while (::recv(sock, sink, sizeof sink, MSG_DONTWAIT) > 0) {
  }
  (void)!::send(sock, response.data(), response.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
  ::shutdown(sock, SHUT_WR);
  while (::recv(sock, sink, sizeof sink, MSG_DONTWAIT) > 0) {
  }
  ::close(sock);
}

void LingeringClose(socket_t sock, milliseconds linger, const std::atomic<bool>* stopping) {
  ::shutdown(sock, SHUT_WR);
  const auto until = Clock::now() + linger;
  char sink[16384];
  for (;;) {
    if (stopping && stopping->load()) break;
    const milliseconds left = Until(until);
    if (left.count() <= 1) break;
    const int r = PollFor(sock, POLLIN, std::min(left, kPollSlice));
    if (r < 0) break;
    if (r == 0) continue;
    const ssize_t n = ::recv(sock, sink, sizeof sink, MSG_DONTWAIT);
    if (n == 0 || (n < 0 && errno != EINTR && errno != EAGAIN)) break;
  }
  ::close(sock);
}

}  // namespace mg::server
