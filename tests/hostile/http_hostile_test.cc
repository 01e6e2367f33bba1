// Hostile and careless clients against a real server on an ephemeral loopback
// port (issue 12), through raw sockets where httplib's client would be too polite:
// slowloris connections, chunked / compressed / oversized bodies, huge headers,
// malformed HTTP, uploads cut midway, many small requests, DELETE during a
// synthesis, a build deleted while it runs, shutdown during a synthesis.
// Every case is bounded in time (timeouts of 1-2 s in these servers). ctest label
// `hostile`.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "server/http_test_support.h"
#include "test_data.h"

namespace mg::server {
namespace {

using api::Json;
using testing::ExpectError;
using testing::GeneratedBvh;
using testing::JsonOf;
using testing::TestServer;
using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

// A raw TCP connection to 127.0.0.1:port.
class Raw {
 public:
  explicit Raw(int port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ok_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~Raw() {
    if (fd_ >= 0) ::close(fd_);
  }
  Raw(const Raw&) = delete;
  Raw& operator=(const Raw&) = delete;
  bool ok() const { return ok_; }
  bool Send(std::string_view s) {
    while (!s.empty()) {
      const ssize_t n = ::send(fd_, s.data(), s.size(), MSG_NOSIGNAL);
      if (n <= 0) return false;
      s.remove_prefix(static_cast<size_t>(n));
    }
    return true;
  }
  bool Readable(int ms) {
    pollfd p{fd_, POLLIN, 0};
    return ::poll(&p, 1, ms) > 0;
  }
  // Sends `chunk` repeatedly (up to `total` bytes) until the server answers or
  // stops reading; returns the bytes sent.
  size_t SendUntilAnswered(const std::string& chunk, size_t total) {
    size_t sent = 0;
    while (sent < total) {
      if (Readable(0)) break;
      pollfd p{fd_, POLLOUT, 0};
      if (::poll(&p, 1, 2000) <= 0) break;
      const ssize_t n = ::send(fd_, chunk.data(), chunk.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) continue;
      if (n <= 0) break;
      sent += static_cast<size_t>(n);
    }
    return sent;
  }
  // Everything until the server closes (or timeout_ms passes).
  std::string ReadAll(int timeout_ms = 5000) {
    std::string out;
    const auto until = Clock::now() + std::chrono::milliseconds(timeout_ms);
    char buf[8192];
    while (Clock::now() < until) {
      const int left = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now()).count());
      if (!Readable(std::max(1, left))) break;
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) break;
      out.append(buf, static_cast<size_t>(n));
    }
    return out;
  }
  // True when the server closed the connection within timeout_ms (data before
  // the close is read and dropped).
  bool ClosedWithin(int timeout_ms) {
    const auto until = Clock::now() + std::chrono::milliseconds(timeout_ms);
    char buf[4096];
    while (Clock::now() < until) {
      if (!Readable(50)) continue;
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) return true;
    }
    return false;
  }

 private:
  int fd_ = -1;
  bool ok_ = false;
};

int StatusOf(const std::string& response) {
  if (response.rfind("HTTP/1.1 ", 0) != 0 || response.size() < 12) return -1;
  return std::atoi(response.c_str() + 9);
}
std::string BodyOf(const std::string& response) {
  const size_t p = response.find("\r\n\r\n");
  return p == std::string::npos ? "" : response.substr(p + 4);
}
std::string ErrorCodeOf(const std::string& response) {
  auto j = api::ParseJson(BodyOf(response), "response");
  if (!j.ok() || !j->contains("error")) return "(no envelope: " + BodyOf(response).substr(0, 200) + ")";
  return (*j)["error"]["code"].get<std::string>();
}

ServerOptions HostileOptions(const std::string& dir) {
  ServerOptions options;
  options.service.data_dir = test::TempDir() / dir;
  std::filesystem::remove_all(options.service.data_dir);
  options.service.limits.max_body_bytes = size_t{1} << 20;  // 1 MB
  options.service.limits.header_timeout_s = 2;
  options.service.limits.read_timeout_s = 1;
  options.service.limits.body_timeout_s = 3;
  options.service.limits.keep_alive_timeout_s = 2;
  options.service.limits.deadline_cap_ms = 60000;
  options.access_log = false;
  return options;
}

class HostileTest : public testing::SuiteServerTest<HostileTest> {
 public:
  static constexpr bool kStartDefault = true;
  static ServerOptions Options() { return HostileOptions("hostile_main"); }

 protected:
  // Times GET /healthz `n` times on fresh connections (each must answer 200), in ms.
  static std::vector<double> HealthzTimes(int n) {
    std::vector<double> ms;
    for (int i = 0; i < n; ++i) {
      const auto t0 = Clock::now();
      auto c = server_->Client();
      auto r = c->Get("/healthz");
      ms.push_back(MsSince(t0));
      EXPECT_TRUE(r) << "GET /healthz: no answer";
      if (r) {
        EXPECT_EQ(r->status, 200);
      }
    }
    return ms;
  }
  // The server is healthy and fast: 5 requests, the median under max_ms and none
  // over 1 s (one request on the loaded shared machine can lose its time slice).
  static void ExpectHealthyFast(double max_ms) { ExpectFastTimes(HealthzTimes(5), max_ms); }
  static void ExpectFastTimes(std::vector<double> ms, double max_ms) {
    ASSERT_FALSE(ms.empty());
    std::string all;
    for (double t : ms) all += std::to_string(static_cast<int>(t)) + " ";
    std::sort(ms.begin(), ms.end());
    EXPECT_LT(ms[ms.size() / 2], max_ms) << "median GET /healthz; all (ms): " << all;
    EXPECT_LT(ms.back(), 1000) << "slowest GET /healthz; all (ms): " << all;
  }
};

// Issue 12: 20 connections sending their headers slowly held every worker and
// GET /healthz took 20 s. With 200 such connections it answers in < 100 ms, and
// the slow connections are cut at the header deadline (2 s here) with 408.
// The < 100 ms is the median of the requests made while all 200 stay open: on the
// shared 2-core machine (load ~14) one request can lose its time slice for longer
// than that whatever the server does; a starved server fails every request, so each
// must still answer within 1 s (20 x faster than before the fix).
TEST_F(HostileTest, SlowlorisConnectionsDoNotStarveTheServer) {
  std::vector<std::unique_ptr<Raw>> slow;
  const auto opened = Clock::now();
  for (int i = 0; i < 200; ++i) {
    slow.push_back(std::make_unique<Raw>(server_->port()));
    ASSERT_TRUE(slow.back()->ok()) << "connection " << i;
    ASSERT_TRUE(slow.back()->Send("GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: "));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  // Each keeps trickling a byte (under the 1 s read timeout, never finishing), with
  // healthz requests after each round, until 1.5 s after the first connection opened
  // (its header deadline is at 2 s).
  std::vector<double> ms;
  for (int round = 0; round < 6 && (round == 0 || MsSince(opened) < 1500); ++round) {
    for (auto& s : slow) s->Send(std::string(1, static_cast<char>('a' + round)));
    for (double t : HealthzTimes(round == 0 ? 3 : 2)) ms.push_back(t);
  }
  // Every slow connection was still open and unanswered after the last request.
  int answered = 0;
  for (auto& s : slow) answered += s->Readable(0) ? 1 : 0;
  EXPECT_EQ(answered, 0) << "slow connections were already cut: the requests above did not run beside all 200";
  ExpectFastTimes(ms, 100);
  // The header deadline (2 s from the start) ends them: 408 with the envelope.
  const std::string r = slow[0]->ReadAll(4000);
  EXPECT_EQ(StatusOf(r), 408) << r;
  EXPECT_EQ(ErrorCodeOf(r), "request_timeout");
  for (size_t i = 1; i < slow.size(); i += 37) EXPECT_TRUE(slow[i]->ClosedWithin(3000)) << "connection " << i;
}

TEST_F(HostileTest, IdleConnectionsAreClosed) {
  Raw idle(server_->port());  // connects, never sends
  const auto t0 = Clock::now();
  EXPECT_TRUE(idle.ClosedWithin(5000));
  EXPECT_LT(MsSince(t0), 4000);
  // A keep-alive connection idle after a request: closed after keep_alive_timeout_s (2 s).
  Raw ka(server_->port());
  ASSERT_TRUE(ka.Send("GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n"));
  const auto t1 = Clock::now();
  EXPECT_TRUE(ka.ClosedWithin(5000));
  EXPECT_LT(MsSince(t1), 4000);
}

// Issue 12: a chunked body was read whole whatever its size. Now the wire bytes
// are counted as they arrive: 413 well before 100 MB are sent.
TEST_F(HostileTest, ChunkedBodyOverTheLimitIs413) {
  Raw c(server_->port());
  ASSERT_TRUE(c.Send("POST /v1/graphs/default/synthesize HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\n"));
  std::string chunk = "10000\r\n" + std::string(0x10000, ' ') + "\r\n";
  const size_t sent = c.SendUntilAnswered(chunk, size_t{100} << 20);
  const std::string r = c.ReadAll();
  EXPECT_EQ(StatusOf(r), 413) << r.substr(0, 300);
  EXPECT_EQ(ErrorCodeOf(r), "payload_too_large");
  EXPECT_LT(sent, size_t{20} << 20) << "the server kept reading";
}

TEST_F(HostileTest, ChunkedBodyUnderTheLimitIsServed) {
  const std::string body = R"({"path":[[0,0],[300,0]],"format":"json"})";
  Raw c(server_->port());
  char size[16];
  std::snprintf(size, sizeof size, "%zx", body.size() - 10);
  ASSERT_TRUE(c.Send("POST /v1/graphs/default/synthesize HTTP/1.1\r\nHost: x\r\nConnection: close\r\n"
                     "Transfer-Encoding: chunked\r\n\r\n" +
                     std::string(size) + "\r\n" + body.substr(0, body.size() - 10) + "\r\na\r\n" +
                     body.substr(body.size() - 10) + "\r\n0\r\n\r\n"));
  const std::string r = c.ReadAll(30000);
  EXPECT_EQ(StatusOf(r), 200) << r.substr(0, 300);
}

TEST_F(HostileTest, CompressedAndOddlyFramedBodiesAreRefusedBeforeReading) {
  struct Case {
    std::string headers;
    int status;
    std::string code;
  };
  const std::vector<Case> cases = {
      {"Content-Encoding: gzip\r\nContent-Length: 10\r\n", 415, "unsupported_media_type"},
      {"Content-Encoding: br\r\nTransfer-Encoding: chunked\r\n", 415, "unsupported_media_type"},
      {"Transfer-Encoding: gzip, chunked\r\n", 411, "length_required"},
      {"Transfer-Encoding: chunked\r\nContent-Length: 5\r\n", 400, "invalid_argument"},
      {"Content-Length: 12abc\r\n", 400, "invalid_argument"},
      {"Content-Length: 5\r\nContent-Length: 6\r\n", 400, "invalid_argument"},
      {"Content-Length: 99999999999\r\n", 413, "payload_too_large"},
  };
  for (const Case& k : cases) {
    Raw c(server_->port());
    const auto t0 = Clock::now();
    ASSERT_TRUE(c.Send("POST /v1/clips HTTP/1.1\r\nHost: x\r\n" + k.headers + "\r\n"));
    const std::string r = c.ReadAll(3000);
    EXPECT_EQ(StatusOf(r), k.status) << k.headers << r.substr(0, 300);
    EXPECT_EQ(ErrorCodeOf(r), k.code) << k.headers;
    EXPECT_NE(r.find("Connection: close"), std::string::npos) << k.headers;
    EXPECT_LT(MsSince(t0), 1500) << k.headers << ": answered only after waiting for a body";
  }
  ExpectHealthyFast(100);
}

// httplib reads a POST without Content-Length until the client closes; HTTP/1.1
// says it has no body.
TEST_F(HostileTest, PostWithoutLengthHasAnEmptyBody) {
  Raw c(server_->port());
  const auto t0 = Clock::now();
  ASSERT_TRUE(c.Send("POST /v1/clips HTTP/1.1\r\nHost: x\r\n\r\n"));
  ASSERT_TRUE(c.Readable(3000));
  const std::string r = c.ReadAll(500);
  EXPECT_EQ(StatusOf(r), 400) << r;
  EXPECT_NE(BodyOf(r).find("empty body"), std::string::npos) << r;
  EXPECT_LT(MsSince(t0), 1000);
}

TEST_F(HostileTest, HugeHeadersAre431) {
  {
    Raw c(server_->port());
    ASSERT_TRUE(c.Send("GET /healthz HTTP/1.1\r\nHost: x\r\nX-Big: "));
    c.SendUntilAnswered(std::string(8192, 'a'), size_t{4} << 20);
    const std::string r = c.ReadAll();
    EXPECT_EQ(StatusOf(r), 431) << r.substr(0, 300);
    EXPECT_EQ(ErrorCodeOf(r), "headers_too_large");
  }
  {
    // Many small headers add up the same way.
    Raw c(server_->port());
    std::string h = "GET /healthz HTTP/1.1\r\nHost: x\r\n";
    for (int i = 0; i < 2000; ++i) h += "X-H" + std::to_string(i) + ": " + std::string(60, 'v') + "\r\n";
    c.SendUntilAnswered(h, h.size());
    const std::string r = c.ReadAll();
    EXPECT_EQ(StatusOf(r), 431) << r.substr(0, 300);
  }
  ExpectHealthyFast(100);
}

TEST_F(HostileTest, MalformedHttpGetsTheEnvelopeAndTheServerStaysUp) {
  const std::vector<std::string> junk = {
      "GARBAGE\r\n\r\n",
      "GET\r\n\r\n",
      "GET /healthz HTTP/9.9\r\n\r\n",
      std::string("\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03", 11) + std::string(300, '\xAA') + "\r\n\r\n",
      "GET /" + std::string(20000, 'a') + " HTTP/1.1\r\nHost: x\r\n\r\n",
      "POST /v1/clips HTTP/1.1\r\nContent-Length: -1\r\n\r\n",
  };
  for (const std::string& j : junk) {
    Raw c(server_->port());
    c.Send(j);
    const std::string r = c.ReadAll(3000);
    if (!r.empty()) {
      EXPECT_GE(StatusOf(r), 400) << r.substr(0, 200);
      EXPECT_EQ(ErrorCodeOf(r).rfind("(no envelope", 0), std::string::npos) << r.substr(0, 300);
    }
  }
  ExpectHealthyFast(100);
}

TEST_F(HostileTest, ManySmallRequestsOnKeepAliveConnections) {
  std::atomic<int> ok{0}, bad{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 8; ++t) {
    threads.emplace_back([&] {
      auto c = server_->Client();
      c->set_keep_alive(true);
      for (int i = 0; i < 250; ++i) {
        auto r = c->Get("/healthz");
        (r && r->status == 200 ? ok : bad)++;
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(ok.load(), 2000);
  EXPECT_EQ(bad.load(), 0);
}

TEST_F(HostileTest, UploadsCutMidwayStoreNothing) {
  const size_t clips_before = server_->server().service().clips().size();
  const std::string bvh = GeneratedBvh("cut_walk");
  {
    // Closed halfway.
    Raw c(server_->port());
    ASSERT_TRUE(c.Send("POST /v1/clips?name=cut1 HTTP/1.1\r\nHost: x\r\nContent-Length: " +
                       std::to_string(bvh.size()) + "\r\n\r\n" + bvh.substr(0, bvh.size() / 2)));
  }
  {
    // Stalled halfway: the read timeout (1 s) ends it with 408.
    Raw c(server_->port());
    ASSERT_TRUE(c.Send("POST /v1/clips?name=cut2 HTTP/1.1\r\nHost: x\r\nContent-Length: " +
                       std::to_string(bvh.size()) + "\r\n\r\n" + bvh.substr(0, bvh.size() / 2)));
    const std::string r = c.ReadAll(5000);
    EXPECT_EQ(StatusOf(r), 408) << r.substr(0, 300);
  }
  {
    // Chunked, closed before the last chunk.
    Raw c(server_->port());
    char size[16];
    std::snprintf(size, sizeof size, "%zx", bvh.size());
    ASSERT_TRUE(c.Send("POST /v1/clips?name=cut3 HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\n" +
                       std::string(size) + "\r\n" + bvh.substr(0, 1000)));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(server_->server().service().clips().size(), clips_before);
  for (const char* name : {"cut1", "cut2", "cut3"})
    EXPECT_FALSE(server_->server().service().clips().Resolve(name)) << name;
  ExpectHealthyFast(100);
}

// Issue 12: a pose tolerance of an hour made a 3,600 s walk. Capped at 600 s.
TEST_F(HostileTest, PoseToleranceCannotMakeAnHourLongWalk) {
  const std::string clip = server_->server().service().graphs().List().at(0).serving->graph().database().sources[0].name;
  auto r = server_->Client()->Post(
      "/v1/graphs/default/synthesize",
      R"({"constraints":{"poses":[{"clip":")" + clip + R"(","frame":0,"time_s":0,"tolerance_s":3600}]},"format":"json","deadline_ms":3000})",
      "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body.substr(0, 300);
  const Json j = JsonOf(r);
  EXPECT_LE(j["report"]["duration_s"].get<double>(), 600.0 + 1e-6);
}

TEST_F(HostileTest, HugeFiniteNumbersAre400) {
  for (const char* body : {R"({"path":[[0,0],[1e200,0]]})", R"({"path":[[-1e308,0],[1e308,0]]})",
                           R"({"path":[[0,0],[1e300,1e300]]})", R"({"path":[[0,0],[400,0]],"start_position":[1e308,1e308]})",
                           R"({"path":[[0,0],[400,0]],"start_heading_rad":1e300})",
                           R"({"constraints":{"locations":[{"position":[1e308,-1e308],"time_s":1}]}})",
                           R"({"constraints":{"locations":[{"position":[0,0],"time_s":1,"tolerance":1e300}]}})",
                           R"({"constraints":{"locations":[{"position":[0,0],"time_s":1,"facing_rad":1e300}]}})"}) {
    auto r = server_->Client()->Post("/v1/graphs/default/synthesize", body, "application/json");
    ASSERT_TRUE(r) << body;
    EXPECT_EQ(r->status, 400) << body << " -> " << r->body.substr(0, 300);
  }
}

TEST_F(HostileTest, BearerSchemeIsCaseInsensitive) {
  ServerOptions options = HostileOptions("hostile_auth");
  options.token = "s3cret";
  auto t = TestServer::Start(options, /*start_default=*/false);
  ASSERT_NE(t, nullptr);
  for (const char* scheme : {"Bearer", "bearer", "BEARER", "bEaReR"}) {
    auto c = t->Client();
    auto r = c->Post("/v1/graphs", {{"Authorization", std::string(scheme) + " s3cret"}}, "{}", "application/json");
    ASSERT_TRUE(r);
    EXPECT_NE(r->status, 401) << scheme;
  }
  auto r = t->Client()->Post("/v1/graphs", {{"Authorization", "Bearer wrong"}}, "{}", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401);
  r = t->Client()->Post("/v1/graphs", {{"Authorization", "Bearers3cret"}}, "{}", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401);
}

TEST_F(HostileTest, OpenApiListsEveryLimitWithThisServersValue) {
  auto r = server_->Client()->Get("/openapi.json");
  ASSERT_TRUE(r && r->status == 200);
  const Json doc = JsonOf(r);
  ASSERT_TRUE(doc["info"].contains("x-mograph-limits"));
  const Json& listed = doc["info"]["x-mograph-limits"];
  const auto all = api::DescribeLimits(server_->server().service().options().limits);
  ASSERT_EQ(listed.size(), all.size());
  for (size_t i = 0; i < all.size(); ++i) {
    EXPECT_EQ(listed[i]["flag"], all[i].flag);
    EXPECT_EQ(listed[i]["value"], all[i].value);
  }
  // This suite runs with a 1 MB body limit and a 2 s header timeout.
  bool body = false, header = false;
  for (const Json& l : listed) {
    body = body || (l["flag"] == "--max-body-mib" && l["value"] == "1");
    header = header || (l["flag"] == "--header-timeout-s" && l["value"] == "2");
  }
  EXPECT_TRUE(body && header) << listed.dump();
}

// With every connection thread taken and the wait queue full, a new connection is
// answered 503 at once instead of waiting forever.
TEST(HostileLimitsTest, FullServerSheds503) {
  ServerOptions options = HostileOptions("hostile_shed");
  options.service.limits.max_connections = 4;
  options.service.limits.max_queued_connections = 2;
  options.service.limits.header_timeout_s = 30;
  options.service.limits.read_timeout_s = 30;
  auto t = TestServer::Start(options, /*start_default=*/false);
  ASSERT_NE(t, nullptr);
  std::vector<std::unique_ptr<Raw>> hold;
  for (int i = 0; i < 6; ++i) {
    hold.push_back(std::make_unique<Raw>(t->port()));
    hold.back()->Send("GET /healthz HTTP/1.1\r\n");
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  Raw extra(t->port());
  const auto t0 = Clock::now();
  extra.Send("GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n");
  const std::string r = extra.ReadAll(3000);
  EXPECT_EQ(StatusOf(r), 503) << r;
  EXPECT_EQ(ErrorCodeOf(r), "unavailable");
  EXPECT_LT(MsSince(t0), 500);
  // Once the holders go, the server serves again.
  hold.clear();
  bool served = false;
  for (int i = 0; i < 50 && !served; ++i) {
    auto ok = t->Client()->Get("/healthz");
    served = ok && ok->status == 200;
    if (!served) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(served);
}

// A long synthesis in flight; Stop() (what SIGTERM calls) must answer it 503
// within 1 s and Run() must return within 2 s.
TEST(HostileLimitsTest, StopCancelsSynthesesInFlight) {
  ServerOptions options = HostileOptions("hostile_stop");
  auto t = TestServer::Start(options, /*start_default=*/true);
  ASSERT_NE(t, nullptr);
  // A long zig-zag that takes the search well past a second.
  std::string path = "[";
  for (int i = 0; i < 400; ++i) {
    if (i) path += ',';
    path += '[';
    path += std::to_string(i * 150);
    path += i % 2 ? ",300]" : ",0]";
  }
  path += ']';
  std::atomic<int> status{0};
  std::atomic<double> answered_at{0};
  const auto t0 = Clock::now();
  std::thread client([&] {
    auto c = t->Client();
    auto r = c->Post("/v1/graphs/default/synthesize",
                     R"({"path":)" + path + R"(,"deadline_ms":60000,"max_expansions":1000000000000})", "application/json");
    answered_at = MsSince(t0);
    status = r ? r->status : -1;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  ASSERT_EQ(status.load(), 0) << "the synthesis finished before the stop; make it longer";
  const auto stop_at = Clock::now();
  std::thread stopper([&] { t->Stop(); });
  client.join();
  const double answer_ms = answered_at.load() - std::chrono::duration<double, std::milli>(stop_at - t0).count();
  stopper.join();
  const double stop_ms = MsSince(stop_at);
  EXPECT_EQ(status.load(), 503);
  EXPECT_LT(answer_ms, 1000);
  EXPECT_LT(stop_ms, 2000);
}

TEST(HostileLimitsTest, DeleteDuringSynthesisAndDeleteDuringBuild) {
  ServerOptions options = HostileOptions("hostile_delete");
  std::atomic<bool> hold{true};
  options.service.before_build = [&](const std::string&) {
    while (hold.load()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  };
  auto t = TestServer::Start(options, /*start_default=*/false);
  ASSERT_NE(t, nullptr);
  // Build of a graph being deleted: queued behind the hook, deleted, released.
  for (const char* name : {"a1", "a2", "a3"}) {
    auto up = t->Client()->Post((std::string("/v1/clips?name=") + name).c_str(), GeneratedBvh(name, 20), "text/plain");
    ASSERT_TRUE(up && up->status == 201);
  }
  auto b = t->Client()->Post("/v1/graphs", R"({"name":"doomed"})", "application/json");
  ASSERT_TRUE(b && b->status == 202) << (b ? b->body : "");
  const std::string id = JsonOf(b)["id"];
  auto d = t->Client()->Delete("/v1/graphs/doomed");
  ASSERT_TRUE(d);
  EXPECT_EQ(d->status, 200);
  EXPECT_EQ(JsonOf(d)["cancelled"], true);
  hold = false;
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  auto g = t->Client()->Get("/v1/graphs/doomed");
  ASSERT_TRUE(g);
  EXPECT_EQ(g->status, 404);
  for (const char* ext : {".json", ".graph", ".png"})
    EXPECT_FALSE(std::filesystem::exists(options.service.data_dir / "graphs" / (id + ext))) << ext;

  // DELETE while a synthesis runs on the graph: the synthesis finishes on its
  // snapshot (the graph is shared, immutable), the delete succeeds.
  auto b2 = t->Client()->Post("/v1/graphs", R"({"name":"busy"})", "application/json");
  ASSERT_TRUE(b2 && b2->status == 202);
  auto ready = t->server().service().WaitForGraph("busy", 120);
  ASSERT_TRUE(ready.ok()) << ready.error().message;
  ASSERT_EQ(ready->status, api::GraphStatus::kReady) << ready->error;
  std::atomic<int> status{0};
  std::thread client([&] {
    auto r = t->Client()->Post("/v1/graphs/busy/synthesize", R"({"path":[[0,0],[3000,0],[3000,3000]],"deadline_ms":3000})",
                               "application/json");
    status = r ? r->status : -1;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  auto d2 = t->Client()->Delete("/v1/graphs/busy");
  ASSERT_TRUE(d2);
  EXPECT_EQ(d2->status, 200);
  client.join();
  EXPECT_TRUE(status == 200 || status == 404) << status;  // 404 when the delete came first
  auto after = t->Client()->Post("/v1/graphs/busy/synthesize", R"({"path":[[0,0],[300,0]]})", "application/json");
  ASSERT_TRUE(after);
  EXPECT_EQ(after->status, 404);
}

}  // namespace
}  // namespace mg::server

namespace mg::server {
namespace {

TEST(HostileStoreTest, NamesCannotLookLikeIds) {
  auto t = TestServer::Start(HostileOptions("hostile_names"), /*start_default=*/false);
  ASSERT_NE(t, nullptr);
  auto r = t->Client()->Post("/v1/clips?name=abcdef123456", GeneratedBvh("x"), "text/plain");
  const std::string m = ExpectError(r, 400, "invalid_argument");
  EXPECT_NE(m.find("has the form of an id"), std::string::npos) << m;
  auto g = t->Client()->Post("/v1/graphs", R"({"name":"zzzzzzzzzzzz"})", "application/json");
  const std::string gm = ExpectError(g, 400, "invalid_argument");
  EXPECT_NE(gm.find("has the form of an id"), std::string::npos) << gm;
}

// Store hygiene at start: temp files and orphans removed, damaged clips refused
// when read, a graph file of an older format version rebuilt from its clips.
TEST(HostileStoreTest, OrphansChecksumsAndOlderGraphFiles) {
  ServerOptions options = HostileOptions("hostile_store");
  const auto dir = options.service.data_dir;
  std::string clip_a, clip_b, graph_id;
  {
    auto t = TestServer::Start(options, /*start_default=*/false);
    ASSERT_NE(t, nullptr);
    for (const char* name : {"sa", "sb", "sc"}) {
      auto r = t->Client()->Post((std::string("/v1/clips?name=") + name).c_str(), GeneratedBvh(name, 25), "text/plain");
      ASSERT_TRUE(r && r->status == 201);
      (clip_a.empty() ? clip_a : clip_b.empty() ? clip_b : graph_id) = JsonOf(r)["id"];
    }
    graph_id.clear();
    auto b = t->Client()->Post("/v1/graphs", R"({"name":"older","clips":["sa","sb","sc"],"params":{"image_size":64}})",
                               "application/json");
    ASSERT_TRUE(b && b->status == 202);
    graph_id = JsonOf(b)["id"];
    auto ready = t->server().service().WaitForGraph(graph_id, 120);
    ASSERT_TRUE(ready.ok() && ready->status == api::GraphStatus::kReady);
  }
  namespace fs = std::filesystem;
  auto write = [](const fs::path& p, const std::string& text) {
    std::ofstream(p, std::ios::binary) << text;
  };
  write(dir / "clips" / "orphan000001.bvh", "HIERARCHY\n");
  write(dir / "clips" / (clip_a + ".bvh.tmp.999.1"), "partial");
  write(dir / "graphs" / "orphan000002.graph", "MOGRAPH");
  write(dir / "graphs" / (graph_id + ".json.tmp.999.2"), "{");
  // Damage clip_b's stored text (same size, one byte changed).
  {
    std::fstream f(dir / "clips" / (clip_b + ".bvh"), std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(200);
    f.put('#');
  }
  // The graph file as another format version wrote it.
  {
    std::fstream f(dir / "graphs" / (graph_id + ".graph"), std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(8);
    const char v[4] = {7, 0, 0, 0};
    f.write(v, 4);
  }
  auto t = TestServer::Start(options, /*start_default=*/false);
  ASSERT_NE(t, nullptr);
  EXPECT_FALSE(fs::exists(dir / "clips" / "orphan000001.bvh"));
  EXPECT_FALSE(fs::exists(dir / "clips" / (clip_a + ".bvh.tmp.999.1")));
  EXPECT_FALSE(fs::exists(dir / "graphs" / "orphan000002.graph"));
  EXPECT_FALSE(fs::exists(dir / "graphs" / (graph_id + ".json.tmp.999.2")));
  EXPECT_TRUE(t->LogContains("removed clips/orphan000001.bvh")) << t->Log();
  // The damaged clip: refused when read, saying what to do.
  auto bvh = t->Client()->Get(("/v1/clips/" + clip_b + "/bvh").c_str());
  const std::string m = ExpectError(bvh, 409, "failed_precondition");
  EXPECT_NE(m.find("does not match the checksum"), std::string::npos) << m;
  auto good = t->Client()->Get(("/v1/clips/" + clip_a + "/bvh").c_str());
  ASSERT_TRUE(good);
  EXPECT_EQ(good->status, 200);
  // The older graph file: rebuilt from the stored clips... which include the
  // damaged one, so the rebuild fails naming it; the message says what to do.
  auto done = t->server().service().WaitForGraph(graph_id, 120);
  ASSERT_TRUE(done.ok()) << done.error().message;
  EXPECT_TRUE(t->LogContains("older format version: rebuilding it")) << t->Log();
  EXPECT_EQ(done->status, api::GraphStatus::kFailed);
  EXPECT_NE(done->error.find("does not match the checksum"), std::string::npos) << done->error;
}

TEST(HostileStoreTest, OlderGraphFileIsRebuiltFromItsClips) {
  ServerOptions options = HostileOptions("hostile_rebuild");
  const auto dir = options.service.data_dir;
  std::string graph_id;
  {
    auto t = TestServer::Start(options, /*start_default=*/false);
    ASSERT_NE(t, nullptr);
    for (const char* name : {"ra", "rb", "rc"}) {
      auto r = t->Client()->Post((std::string("/v1/clips?name=") + name).c_str(), GeneratedBvh(name, 25), "text/plain");
      ASSERT_TRUE(r && r->status == 201);
    }
    auto b = t->Client()->Post("/v1/graphs", R"({"name":"older2","params":{"image_size":64}})", "application/json");
    ASSERT_TRUE(b && b->status == 202);
    graph_id = JsonOf(b)["id"];
    auto ready = t->server().service().WaitForGraph(graph_id, 120);
    ASSERT_TRUE(ready.ok() && ready->status == api::GraphStatus::kReady);
  }
  {
    std::fstream f(dir / "graphs" / (graph_id + ".graph"), std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(8);
    const char v[4] = {2, 0, 0, 0};
    f.write(v, 4);
  }
  auto t = TestServer::Start(options, /*start_default=*/false);
  ASSERT_NE(t, nullptr);
  auto done = t->server().service().WaitForGraph(graph_id, 120);
  ASSERT_TRUE(done.ok()) << done.error().message;
  EXPECT_EQ(done->status, api::GraphStatus::kReady) << done->error;
  EXPECT_EQ(done->name, "older2");
  auto r = t->Client()->Post("/v1/graphs/older2/synthesize", R"({"path":[[0,0],[300,0]]})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body.substr(0, 200);
}

// --max-stored-clips / --max-stored-graphs: the store cannot grow past them. 429
// store_full once full, checked before the upload is parsed, before a build's
// clips are looked at or anything is queued; graphs count whatever their status; a delete makes room; after a restart the limit
// still holds for what is on disk.
TEST(HostileStoreTest, StoreSizeLimitsAre429AndHold) {
  ServerOptions options = HostileOptions("hostile_store_limits");
  options.service.limits.max_stored_clips = 3;
  options.service.limits.max_stored_graphs = 2;
  const auto dir = options.service.data_dir;
  auto count = [](const std::filesystem::path& d, const std::string& ext) {
    int n = 0;
    for (const auto& e : std::filesystem::directory_iterator(d)) n += e.path().extension() == ext;
    return n;
  };
  {
    auto t = TestServer::Start(options, /*start_default=*/false);
    ASSERT_NE(t, nullptr);
    for (const char* name : {"la", "lb", "lc"}) {
      auto r = t->Client()->Post((std::string("/v1/clips?name=") + name).c_str(), GeneratedBvh(name, 25), "text/plain");
      ASSERT_TRUE(r && r->status == 201) << (r ? r->body : "no answer");
    }
    auto full = t->Client()->Post("/v1/clips?name=ld", GeneratedBvh("ld", 25), "text/plain");
    std::string m = ExpectError(full, 429, "store_full");
    EXPECT_NE(m.find("--max-stored-clips 3"), std::string::npos) << m;
    EXPECT_FALSE(full->has_header("Retry-After"));  // waiting does not help, a delete does
    // Refused before the upload is parsed: a body that is not BVH gets 429 too, not 400.
    ExpectError(t->Client()->Post("/v1/clips", "not a bvh", "text/plain"), 429, "store_full");
    EXPECT_EQ(count(dir / "clips", ".json"), 3);
    auto del = t->Client()->Delete("/v1/clips/lc");
    ASSERT_TRUE(del && del->status == 200);
    auto again = t->Client()->Post("/v1/clips?name=ld", GeneratedBvh("ld", 25), "text/plain");
    ASSERT_TRUE(again && again->status == 201) << (again ? again->body : "no answer");

    // Graphs: still building or ready, they count.
    auto g1 = t->Client()->Post("/v1/graphs", R"({"name":"g1","params":{"image_size":64}})", "application/json");
    ASSERT_TRUE(g1 && g1->status == 202) << (g1 ? g1->body : "no answer");
    auto g2 = t->Client()->Post("/v1/graphs", R"({"name":"g2","params":{"image_size":64}})", "application/json");
    ASSERT_TRUE(g2 && g2->status == 202) << (g2 ? g2->body : "no answer");
    m = ExpectError(t->Client()->Post("/v1/graphs", R"({"name":"g3"})", "application/json"), 429, "store_full");
    EXPECT_NE(m.find("--max-stored-graphs 2"), std::string::npos) << m;
    ASSERT_TRUE(t->server().service().WaitForGraph("g1", 120).ok());
    ASSERT_TRUE(t->server().service().WaitForGraph("g2", 120).ok());
    ExpectError(t->Client()->Post("/v1/graphs", R"({"name":"g3"})", "application/json"), 429, "store_full");
    // Checked before the clips are looked at; a malformed body is still told so.
    ExpectError(t->Client()->Post("/v1/graphs", R"({"clips":["nosuchclip"]})", "application/json"), 429, "store_full");
    ExpectError(t->Client()->Post("/v1/graphs", "{not json", "application/json"), 400, "invalid_argument");
    EXPECT_EQ(count(dir / "graphs", ".json"), 2);
    ASSERT_TRUE(t->Client()->Delete("/v1/graphs/g2"));
    auto g4 = t->Client()->Post("/v1/graphs", R"({"name":"g4","params":{"image_size":64}})", "application/json");
    ASSERT_TRUE(g4 && g4->status == 202) << (g4 ? g4->body : "no answer");
    ASSERT_TRUE(t->server().service().WaitForGraph("g4", 120).ok());
  }
  // A restart with what is on disk: still full.
  auto t = TestServer::Start(options, /*start_default=*/false);
  ASSERT_NE(t, nullptr);
  ExpectError(t->Client()->Post("/v1/clips?name=le", GeneratedBvh("le", 25), "text/plain"), 429, "store_full");
  ExpectError(t->Client()->Post("/v1/graphs", R"({"name":"g5"})", "application/json"), 429, "store_full");
}

// Concurrent uploads cannot pass the limit together: 12 at once into a store with
// room for 5 give exactly 5 clips.
TEST(HostileStoreTest, ConcurrentUploadsStopAtTheStoreLimit) {
  ServerOptions options = HostileOptions("hostile_store_race");
  options.service.limits.max_stored_clips = 5;
  options.service.limits.max_stored_graphs = 3;
  auto t = TestServer::Start(options, /*start_default=*/false);
  ASSERT_NE(t, nullptr);
  const std::string bvh = GeneratedBvh("race", 25, 20);  // 20 s: parsing takes a while
  std::atomic<int> created{0}, full{0}, other{0};
  std::vector<std::thread> clients;
  for (int i = 0; i < 12; ++i)
    clients.emplace_back([&] {
      auto r = t->Client()->Post("/v1/clips", bvh, "text/plain");
      const int s = r ? r->status : -1;
      (s == 201 ? created : s == 429 ? full : other)++;
    });
  for (auto& c : clients) c.join();
  EXPECT_EQ(created.load(), 5);
  EXPECT_EQ(full.load(), 7);
  EXPECT_EQ(other.load(), 0);
  EXPECT_EQ(t->server().service().clips().size(), 5u);
  // Graphs the same way (registration is quick; the builds queue behind each other).
  created = full = other = 0;
  clients.clear();
  for (int i = 0; i < 8; ++i)
    clients.emplace_back([&] {
      auto r = t->Client()->Post("/v1/graphs", R"({"params":{"image_size":64}})", "application/json");
      const int s = r ? r->status : -1;
      (s == 202 ? created : s == 429 ? full : other)++;
    });
  for (auto& c : clients) c.join();
  EXPECT_EQ(created.load(), 3);
  EXPECT_EQ(full.load(), 5);
  EXPECT_EQ(other.load(), 0);
  EXPECT_EQ(t->server().service().graphs().size(), 3u);
}

// --max-stored-joint-frames: the memory of the graphs held, as frames x joints
// (a ready graph's own, a build's estimate from its clips). Room for two
// one-clip graphs and three quarters: the third build is 429 before it is queued, and
// fits once one is deleted; half the frames (15 fps) fit beside two.
TEST(HostileStoreTest, StoredGraphMemoryLimitIs429) {
  ServerOptions options = HostileOptions("hostile_store_memory");
  long long weight = 0;
  {
    auto t = TestServer::Start(options, /*start_default=*/false);
    ASSERT_NE(t, nullptr);
    auto r = t->Client()->Post("/v1/clips?name=ma", GeneratedBvh("ma", 25), "text/plain");
    ASSERT_TRUE(r && r->status == 201);
    const Json clip = JsonOf(r);
    weight = clip["frames"].get<long long>() * clip["joints"].get<long long>();  // at the clip's own 30 fps
    ASSERT_GT(weight, 0);
  }
  options.service.limits.max_stored_joint_frames = weight * 11 / 4;
  auto t = TestServer::Start(options, /*start_default=*/false);
  ASSERT_NE(t, nullptr);
  for (const char* name : {"m1", "m2"}) {
    auto b = t->Client()->Post("/v1/graphs", std::string(R"({"clips":["ma"],"params":{"fps":30,"image_size":64},"name":")") +
                                                 name + "\"}",
                               "application/json");
    ASSERT_TRUE(b && b->status == 202) << (b ? b->body : "no answer");
  }
  auto third = t->Client()->Post("/v1/graphs", R"({"clips":["ma"],"params":{"fps":30,"image_size":64},"name":"m3"})",
                                 "application/json");
  const std::string m = ExpectError(third, 429, "store_full");
  EXPECT_NE(m.find("--max-stored-joint-frames"), std::string::npos) << m;
  EXPECT_FALSE(t->server().service().graphs().Find("m3"));
  for (const char* name : {"m1", "m2"}) {
    auto done = t->server().service().WaitForGraph(name, 120);
    ASSERT_TRUE(done.ok() && done->status == api::GraphStatus::kReady) << name;
  }
  EXPECT_LE(t->server().service().graphs().StoredJointFrames(), 2 * weight);
  EXPECT_GT(t->server().service().graphs().StoredJointFrames(), weight);
  ExpectError(t->Client()->Post("/v1/graphs", R"({"clips":["ma"],"params":{"fps":30,"image_size":64},"name":"m3"})",
                                "application/json"),
              429, "store_full");
  // At 15 fps the clip is half the frames: it fits beside the two.
  auto half = t->Client()->Post("/v1/graphs", R"({"clips":["ma"],"params":{"fps":15,"image_size":64},"name":"m4"})",
                                "application/json");
  ASSERT_TRUE(half && half->status == 202) << (half ? half->body : "no answer");
  ASSERT_TRUE(t->server().service().WaitForGraph("m4", 120).ok());
  ASSERT_TRUE(t->Client()->Delete("/v1/graphs/m1"));
  auto again = t->Client()->Post("/v1/graphs", R"({"clips":["ma"],"params":{"fps":30,"image_size":64},"name":"m3"})",
                                 "application/json");
  ASSERT_TRUE(again && again->status == 202) << (again ? again->body : "no answer");
}

}  // namespace
}  // namespace mg::server
