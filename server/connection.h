// How `mograph serve` holds its connections, so that slow, idle or hostile
// clients cannot starve it (issue 12). cpp-httplib 0.11.4 (Debian) gives every
// connection a worker of a fixed pool for as long as it is open and bounds a
// request's reading only per recv (a client trickling one header byte every few
// seconds holds a worker forever), reads chunked and compressed bodies without
// its payload limit, reads a header line of any length before checking it, and
// reads a POST without Content-Length until the client closes. Here:
//
// - ConnectionPool (the server's TaskQueue): one thread per connection, at most
//   max_connections at once, so a slow client holds only its own thread; up to
//   max_queued_connections more wait; beyond that a connection is answered
//   503 at once (on the accepting thread, without blocking) and closed.
// - DeadlineStream (the httplib::Stream each connection is served through, see
//   HttpServer): every read has a deadline - the request line and headers must
//   arrive within header_timeout_s of the request's start and within
//   max_header_bytes; the body within body_timeout_s and within the byte budget
//   the server set when it saw the headers; no pause longer than read_timeout_s;
//   an idle keep-alive connection ends after keep_alive_timeout_s. A failed read
//   records why (Failure), so the error response says it (408, 413, 431, 503).
//   On shutdown, connections waiting for a request end at once.
#pragma once

#include <httplib.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "api/limits.h"

namespace mg::server {

class DeadlineStream final : public httplib::Stream {
 public:
  enum class Failure {
    kNone,
    kHeaderTimeout,   // headers not complete within header_timeout_s (or a pause > read_timeout_s)
    kHeaderTooLarge,  // more than max_header_bytes of request line + headers
    kBodyTimeout,     // body not complete within body_timeout_s (or a pause > read_timeout_s)
    kBodyTooLarge,    // more body bytes than the budget
    kStopping,        // the server is shutting down
  };

  DeadlineStream(socket_t sock, const api::Limits& limits, const std::atomic<bool>* stopping);

  // Phases of one request. StartRequest: the request line and headers are next
  // (deadline header_timeout_s from now). StartBody: headers done; at most
  // `budget` more bytes may be read, within body_timeout_s. StartHandler: the
  // request is complete; reads fail from now on.
  void StartRequest();
  void StartBody(uint64_t budget);
  void StartHandler();
  // Before a request: waits until its first byte is there (or buffered) within
  // `timeout`, or the server stops. False = close the connection.
  bool WaitForRequest(std::chrono::milliseconds timeout);
  Failure failure() const { return failure_; }

  // httplib::Stream
  bool is_readable() const override;
  bool is_writable() const override;
  ssize_t read(char* ptr, size_t size) override;
  ssize_t write(const char* ptr, size_t size) override;
  void get_remote_ip_and_port(std::string& ip, int& port) const override;
  void get_local_ip_and_port(std::string& ip, int& port) const override;
  socket_t socket() const override { return sock_; }

 private:
  enum class Phase { kRequest, kBody, kHandler };
  // Waits for input until the phase deadline; false (failure_ set) when it passes.
  bool WaitReadable();

  socket_t sock_;
  const api::Limits& limits_;
  const std::atomic<bool>* stopping_;
  Phase phase_ = Phase::kRequest;
  std::chrono::steady_clock::time_point deadline_;
  uint64_t budget_ = 0;  // bytes the current phase may still deliver
  Failure failure_ = Failure::kNone;
  char buf_[4096];
  size_t buf_pos_ = 0, buf_len_ = 0;
};

// The per-connection state the request handlers of one connection share (they run
// on the connection's thread): its stream, and whether to close after the response.
struct Connection {
  DeadlineStream* stream = nullptr;
  bool close_after_response = false;
};
// The connection served by the calling thread, or nullptr.
Connection* CurrentConnection();
void SetCurrentConnection(Connection* c);

// httplib's TaskQueue: each job serves one connection on its own thread.
class ConnectionPool final : public httplib::TaskQueue {
 public:
  // shed(job): runs on the accepting thread when the pool is full; must answer and
  // close the connection without blocking (HttpServer runs the job with
  // ShedCurrentConnection() true).
  ConnectionPool(int max_threads, int max_queued);
  ~ConnectionPool() override;
  void enqueue(std::function<void()> fn) override;
  void shutdown() override;  // runs what is queued, joins every thread

  struct Counts {
    int open = 0;         // connections being served
    int queued = 0;       // accepted, waiting for a thread
    long long shed = 0;   // answered 503 because the pool was full (since start)
  };
  Counts counts() const;

 private:
  void Work();
  const int max_threads_, max_queued_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> jobs_;
  std::vector<std::thread> threads_;
  int busy_ = 0, idle_ = 0;
  long long shed_ = 0;
  bool shutdown_ = false;
};

// True while the calling thread runs a job the pool is shedding.
bool ShedCurrentConnection();

// Writes `response` (a complete HTTP response) without blocking, as far as the
// socket takes it, reads away what the client already sent, and closes.
void WriteAndClose(socket_t sock, const std::string& response);

// Closes a connection whose request body may be unread: stops sending, reads and
// drops what the client still sends for up to `linger` (so the response is not
// lost to a TCP reset), then closes; at once when *stopping becomes true.
void LingeringClose(socket_t sock, std::chrono::milliseconds linger, const std::atomic<bool>* stopping);

}  // namespace mg::server
