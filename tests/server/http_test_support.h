// Test support for the HTTP server suites: a server on an ephemeral port
// (bind_to_any_port via ServerOptions::port = 0) running on its own thread, log
// lines captured, and small helpers around httplib::Client.
#pragma once

#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "api/json_fields.h"
#include "core/bvh_writer.h"
#include "core/locomotion_generator.h"
#include "server/http_server.h"

// After Eigen (pulled in above): httplib brings <resolv.h>, whose `#define _res`
// breaks Eigen headers parsed after it.
#include <httplib.h>

namespace mg::server::testing {

class TestServer {
 public:
  // Creates, binds to a free loopback port, optionally builds/reuses `default`
  // (waiting for it), and serves on a background thread.
  static std::unique_ptr<TestServer> Start(ServerOptions options, bool start_default = true) {
    auto t = std::unique_ptr<TestServer>(new TestServer);
    TestServer* raw = t.get();
    options.host = "127.0.0.1";
    options.port = 0;
    options.service.log = [raw](std::string_view line) {
      std::lock_guard<std::mutex> lock(raw->mu_);
      raw->lines_.emplace_back(line);
    };
    auto server = HttpServer::Create(options);
    EXPECT_TRUE(server.ok()) << server.error().message;
    if (!server.ok()) return nullptr;
    t->server_ = std::move(server.value());
    auto port = t->server_->Bind();
    EXPECT_TRUE(port.ok()) << port.error().message;
    if (!port.ok()) return nullptr;
    t->port_ = port.value();
    if (start_default) {
      Status st = t->server_->service().StartDefaultGraph(/*wait=*/true);
      EXPECT_TRUE(st.ok()) << st.error().message;
    }
    t->thread_ = std::thread([raw] {
      Status st = raw->server_->Run();
      EXPECT_TRUE(st.ok()) << st.error().message;
    });
    return t;
  }
  ~TestServer() { Stop(); }

  void Stop() {
    if (!server_) return;
    server_->Stop();
    if (thread_.joinable()) thread_.join();
    server_.reset();
  }

  int port() const { return port_; }
  HttpServer& server() { return *server_; }
  std::unique_ptr<httplib::Client> Client() const {
    auto c = std::make_unique<httplib::Client>("127.0.0.1", port_);
    c->set_read_timeout(120, 0);
    c->set_write_timeout(60, 0);
    c->set_connection_timeout(10, 0);
    return c;
  }
  bool LogContains(const std::string& needle) const {
    std::lock_guard<std::mutex> lock(mu_);
    for (const auto& l : lines_)
      if (l.find(needle) != std::string::npos) return true;
    return false;
  }
  std::string Log() const {
    std::lock_guard<std::mutex> lock(mu_);
    std::string out;
    for (const auto& l : lines_) out += l + "\n";
    return out;
  }

 private:
  TestServer() = default;
  std::unique_ptr<HttpServer> server_;
  std::thread thread_;
  int port_ = 0;
  mutable std::mutex mu_;
  std::vector<std::string> lines_;
};

// A fixture sharing one TestServer across its test suite. Derived provides
// `static ServerOptions Options()` and `static constexpr bool kStartDefault`
// (build/reuse the `default` graph before serving).
template <class Derived>
class SuiteServerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { server_ = TestServer::Start(Derived::Options(), Derived::kStartDefault).release(); }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
  }
  void SetUp() override { ASSERT_NE(server_, nullptr); }
  static inline TestServer* server_ = nullptr;
};

inline api::Json JsonOf(const httplib::Result& r) {
  if (!r) return api::Json();
  auto j = api::ParseJson(r->body, "response");
  EXPECT_TRUE(j.ok()) << r->body;
  return j.ok() ? j.value() : api::Json();
}

// Checks status and the error envelope; returns the message.
inline std::string ExpectError(const httplib::Result& r, int status, const std::string& code) {
  EXPECT_TRUE(r) << "no response";
  if (!r) return "";
  EXPECT_EQ(r->status, status) << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/json");
  const api::Json j = JsonOf(r);
  EXPECT_TRUE(j.contains("error")) << r->body;
  if (!j.contains("error")) return "";
  EXPECT_EQ(j["error"]["code"], code) << r->body;
  return j["error"]["message"].get<std::string>();
}

// BVH text of a generated walk (centimetres).
inline std::string GeneratedBvh(const std::string& name, double turn_deg_s = 0, double seconds = 4) {
  core::WalkSpec spec;
  spec.name = name;
  spec.turn_rate_deg_s = turn_deg_s;
  spec.seconds = seconds;
  core::Motion m = core::GenerateWalk(spec);
  m.set_name(name);
  return core::FormatBvh(m);
}

}  // namespace mg::server::testing
