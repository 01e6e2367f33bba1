// Every route the server registers, driven from its route table (RegisteredRoutes()), not
// from a hand-written list: which routes need the token, and whether the OpenAPI
// document's `security` says the same; and DELETE of a graph while its build is in each
// stage (and while a synthesis runs on it).
#include <gtest/gtest.h>
#include <sys/inotify.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <condition_variable>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "api/openapi.h"
#include "core/bvh_reader.h"
#include "graph/build_stages.h"
#include "http_test_support.h"
#include "test_data.h"

namespace mg::server {
namespace {

using api::Json;
using testing::GeneratedBvh;
using testing::JsonOf;
using testing::TestServer;

constexpr const char* kToken = "route-coverage-token";

// A fresh store under the test's scratch directory; `default` only when asked.
ServerOptions StoreOptions(const std::string& dir, bool default_graph) {
  ServerOptions options;
  options.service.data_dir = test::TempDir() / dir;
  options.service.default_graph = default_graph;
  return options;
}

// "/v1/graphs/{id}/synthesize" -> "/v1/graphs/no0such0id00/synthesize".
std::string Concrete(std::string pattern) {
  for (size_t open; (open = pattern.find('{')) != std::string::npos;)
    pattern.replace(open, pattern.find('}', open) - open + 1, "no0such0id00");
  return pattern;
}

httplib::Result Send(httplib::Client& c, const std::string& method, const std::string& path,
                     const httplib::Headers& headers) {
  if (method == "GET") return c.Get(path.c_str(), headers);
  if (method == "POST") return c.Post(path.c_str(), headers, "{}", "application/json");
  if (method == "DELETE") return c.Delete(path.c_str(), headers);
  ADD_FAILURE() << "route table method this test does not know: " << method;
  return c.Get(path.c_str(), headers);
}

// The security requirement of an OpenAPI operation: its own `security`, else the
// document's; true when it asks for the bearer scheme.
bool OpenApiNeedsBearer(const Json& doc, const std::string& method, const std::string& pattern) {
  std::string m = method;
  for (char& ch : m) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  const Json& op = doc.at("paths").at(pattern).at(m);
  const Json* security = op.contains("security") ? &op.at("security") : doc.contains("security") ? &doc.at("security") : nullptr;
  if (!security) return false;
  for (const Json& requirement : *security)
    if (requirement.contains("bearer")) return true;
  return false;
}

// Every registered route, with a token set: without it (and with a wrong one) writes are
// 401 and reads are not; with it no route is 401; the OpenAPI operation of each route
// asks for the bearer scheme exactly when the route answered 401.
TEST(RouteCoverage, TokenOnEveryWriteRouteAndOpenApiSecurityAgrees) {
  ServerOptions options = StoreOptions("route_coverage_auth", false);
  options.token = kToken;
  auto t = TestServer::Start(options, /*start_default=*/false);
  ASSERT_NE(t, nullptr);
  const Json doc = api::OpenApiDocument();
  const auto routes = RegisteredRoutes();
  int writes = 0;
  for (const RouteInfo& r : routes) {
    SCOPED_TRACE(r.method + " " + r.pattern);
    const std::string path = Concrete(r.pattern);
    auto c = t->Client();
    auto none = Send(*c, r.method, path, {});
    auto wrong = Send(*c, r.method, path, {{"Authorization", std::string("Bearer x") + kToken}});
    auto right = Send(*c, r.method, path, {{"Authorization", std::string("Bearer ") + kToken}});
    ASSERT_TRUE(none && wrong && right);
    const bool write = r.method != "GET";
    writes += write;
    const bool needs = none->status == 401;
    EXPECT_EQ(needs, write) << "without a token: " << none->status << " " << none->body;
    EXPECT_EQ(wrong->status == 401, write) << "wrong token: " << wrong->status << " " << wrong->body;
    EXPECT_NE(right->status, 401) << right->body;
    if (needs) {
      EXPECT_EQ(none->get_header_value("WWW-Authenticate"), "Bearer realm=\"mograph\"");
    }
    EXPECT_EQ(OpenApiNeedsBearer(doc, r.method, r.pattern), needs)
        << "OpenAPI security of " << r.method << " " << r.pattern << " disagrees with the server";
  }
  EXPECT_GE(writes, 5);  // POST clips, graphs, synthesize; DELETE clips, graphs
  EXPECT_EQ(api::OpenApiOperations(doc).size(), routes.size());
}

// Without a token every route is open (the same table, no 401 anywhere).
TEST(RouteCoverage, WithoutATokenNoRouteAsksForOne) {
  auto t = TestServer::Start(StoreOptions("route_coverage_open", false), /*start_default=*/false);
  ASSERT_NE(t, nullptr);
  for (const RouteInfo& r : RegisteredRoutes()) {
    auto c = t->Client();
    auto res = Send(*c, r.method, Concrete(r.pattern), {});
    ASSERT_TRUE(res);
    EXPECT_NE(res->status, 401) << r.method << " " << r.pattern;
  }
}

// ---------------------------------------------------------------------------------------
// DELETE during each build stage. The build worker reports each stage through the
// service's log ("build 'NAME' (ID): STAGE N% ..."; "saving: graph file written" once the
// graph file is on disk and its metadata not yet); the test's log sink holds the worker
// there, on the line of the stage under test, while the DELETE is sent.

class StageGate {
 public:
  // Arms the gate: the first log line of `graph`'s build that contains `needle` blocks.
  void Arm(const std::string& graph, const std::string& needle) {
    std::lock_guard<std::mutex> lock(mu_);
    prefix_ = "build '" + graph + "' (";
    needle_ = needle;
    held_ = false;
    open_ = false;
  }
  void Log(std::string_view line) {
    {
      std::lock_guard<std::mutex> lock(lines_mu_);
      lines_.emplace_back(line);
    }
    std::unique_lock<std::mutex> lock(mu_);
    if (needle_.empty() || line.rfind(prefix_, 0) != 0 || line.find(needle_) == std::string_view::npos) return;
    needle_.clear();  // hold once
    held_ = true;
    cv_.notify_all();
    cv_.wait(lock, [&] { return open_; });
  }
  bool WaitHeld(double seconds) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return held_; });
  }
  void Open() {
    std::lock_guard<std::mutex> lock(mu_);
    open_ = true;
    cv_.notify_all();
  }
  std::string Lines() const {
    std::lock_guard<std::mutex> lock(lines_mu_);
    std::string out;
    for (const auto& l : lines_) out += l + "\n";
    return out;
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::string prefix_, needle_;
  bool held_ = false, open_ = false;
  mutable std::mutex lines_mu_;
  std::vector<std::string> lines_;
};

// A server whose log goes to a StageGate (TestServer installs its own sink).
struct GatedServer {
  std::unique_ptr<HttpServer> server;
  std::thread thread;
  int port = 0;
  ~GatedServer() {
    if (server) server->Stop();
    if (thread.joinable()) thread.join();
  }
  std::unique_ptr<httplib::Client> Client() const {
    auto c = std::make_unique<httplib::Client>("127.0.0.1", port);
    c->set_read_timeout(120, 0);
    return c;
  }
};

std::unique_ptr<GatedServer> StartGated(ServerOptions options, StageGate* gate) {
  options.host = "127.0.0.1";
  options.port = 0;
  options.access_log = false;
  options.service.log = [gate](std::string_view line) { gate->Log(line); };
  auto g = std::make_unique<GatedServer>();
  auto s = HttpServer::Create(options);
  EXPECT_TRUE(s.ok()) << s.error().message;
  if (!s.ok()) return nullptr;
  g->server = std::move(s.value());
  auto port = g->server->Bind();
  EXPECT_TRUE(port.ok());
  if (!port.ok()) return nullptr;
  g->port = port.value();
  HttpServer* raw = g->server.get();
  g->thread = std::thread([raw] { EXPECT_TRUE(raw->Run().ok()); });
  return g;
}

// Files created or renamed into `dir` while it is watched (inotify: a file written and
// removed again between two looks at the directory is seen too).
class DirWatch {
 public:
  explicit DirWatch(const std::filesystem::path& dir) : fd_(inotify_init1(IN_NONBLOCK | IN_CLOEXEC)) {
    if (fd_ >= 0) wd_ = inotify_add_watch(fd_, dir.c_str(), IN_CREATE | IN_MOVED_TO | IN_CLOSE_WRITE);
  }
  ~DirWatch() {
    if (fd_ >= 0) close(fd_);
  }
  bool ok() const { return fd_ >= 0 && wd_ >= 0; }
  // The names of the files written so far whose names start with `prefix`.
  std::vector<std::string> Written(const std::string& prefix) {
    alignas(inotify_event) char buf[8192];
    for (ssize_t n; (n = read(fd_, buf, sizeof buf)) > 0;) {
      for (ssize_t off = 0; off < n;) {
        const auto* ev = reinterpret_cast<const inotify_event*>(buf + off);
        if (ev->len > 0) names_.emplace_back(ev->name);
        off += static_cast<ssize_t>(sizeof(inotify_event) + ev->len);
      }
    }
    std::vector<std::string> out;
    for (const std::string& name : names_)
      if (name.rfind(prefix, 0) == 0) out.push_back(name);
    return out;
  }

 private:
  int fd_ = -1, wd_ = -1;
  std::vector<std::string> names_;
};

bool BuildsIdle(const GatedServer& s, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    auto m = s.Client()->Get("/metrics");
    if (m && m->body.find("mograph_builds_running 0\n") != std::string::npos &&
        m->body.find("mograph_builds_queued 0\n") != std::string::npos)
      return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

TEST(RouteCoverage, DeleteDuringEachBuildStage) {
  StageGate gate;
  ServerOptions options = StoreOptions("route_coverage_stages", false);
  // "queued": the build has not started; held before it starts.
  std::atomic<bool> hold_start{false};
  std::atomic<bool> start_held{false};
  options.service.before_build = [&](const std::string&) {
    if (!hold_start.load()) return;
    start_held = true;
    while (hold_start.load()) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  };
  auto s = StartGated(options, &gate);
  ASSERT_NE(s, nullptr);
  for (const auto& [name, turn] : std::vector<std::pair<std::string, double>>{{"st_a", 0}, {"st_b", 30}, {"st_c", -45}}) {
    auto r = s->Client()->Post(("/v1/clips?name=" + name).c_str(), GeneratedBvh(name, turn), "text/plain");
    ASSERT_TRUE(r && r->status == 201) << (r ? r->body : "no response");
  }
  // The stages a build reports (graph::kBuildStages with a weight), after "loading".
  std::vector<std::string> stages = {"queued", "loading"};
  for (const auto& st : graph::kBuildStages)
    if (st.weight > 0) stages.emplace_back(st.name);
  stages.emplace_back("saving");  // the registry writes the graph file, then its metadata
  ASSERT_GE(stages.size(), 9u);
  const std::filesystem::path graphs_dir = options.service.data_dir / "graphs";
  for (const std::string& stage : stages) {
    SCOPED_TRACE("stage " + stage);
    const std::string name = "doomed_" + stage;
    if (stage == "queued") {
      hold_start = true;
    } else {
      gate.Arm(name, stage == "loading"  ? std::string("): loading clips")
                     : stage == "saving" ? std::string("): saving: graph file written")
                                         : "): " + stage + " ");
    }
    auto b = s->Client()->Post("/v1/graphs", "{\"name\":\"" + name + "\"}", "application/json");
    ASSERT_TRUE(b && b->status == 202) << (b ? b->body : "no response");
    const std::string id = JsonOf(b)["id"];
    bool held = false;
    if (stage == "queued") {
      for (int i = 0; i < 6000 && !start_held.load(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
      held = start_held.load();
    } else {
      held = gate.WaitHeld(60);
    }
    ASSERT_TRUE(held) << "the build never reached stage " << stage << "\n" << gate.Lines();
    auto during = s->Client()->Get(("/v1/graphs/" + id).c_str());
    ASSERT_TRUE(during && during->status == 200);
    EXPECT_EQ(JsonOf(during)["status"], "building");
    if (stage != "queued") {
      EXPECT_EQ(JsonOf(during)["stage"], stage) << during->body;
    }

    auto d = s->Client()->Delete(("/v1/graphs/" + id).c_str());
    ASSERT_TRUE(d);
    EXPECT_EQ(d->status, 200) << d->body;
    EXPECT_EQ(JsonOf(d)["cancelled"], true) << d->body;
    // From the DELETE's answer on, the build writes nothing of the graph's: metadata
    // written after it (and removed only later) would bring the graph back if the server
    // stopped in between.
    DirWatch watch(graphs_dir);
    ASSERT_TRUE(watch.ok()) << "inotify: " << std::strerror(errno);
    if (stage == "queued") {
      hold_start = false;
      start_held = false;
    } else {
      gate.Open();
    }
    ASSERT_TRUE(BuildsIdle(*s, 120)) << "the build did not end after its DELETE";
    auto after = s->Client()->Get(("/v1/graphs/" + id).c_str());
    ASSERT_TRUE(after);
    EXPECT_EQ(after->status, 404) << after->body;
    auto list = s->Client()->Get("/v1/graphs");
    ASSERT_TRUE(list);
    EXPECT_EQ(list->body.find(id), std::string::npos) << list->body;
    for (const std::string& written : watch.Written(id)) ADD_FAILURE() << "written after the DELETE: " << written;
    const std::string label = "build '" + name + "' (" + id + "): ";
    EXPECT_EQ(gate.Lines().find(label + "ready"), std::string::npos) << gate.Lines();
    EXPECT_NE(gate.Lines().find(label + "failed: cancelled"), std::string::npos) << gate.Lines();
    for (const auto& f : std::filesystem::directory_iterator(graphs_dir))
      EXPECT_NE(f.path().filename().string().rfind(id, 0), 0u) << "left behind: " << f.path();
  }
  // The worker is free and the store sound: a build after all that is ready and serves.
  auto b = s->Client()->Post("/v1/graphs", R"({"name":"survivor"})", "application/json");
  ASSERT_TRUE(b && b->status == 202);
  auto ready = s->server->service().WaitForGraph("survivor", 120);
  ASSERT_TRUE(ready.ok()) << ready.error().message;
  EXPECT_EQ(ready->status, api::GraphStatus::kReady) << ready->error;
  auto synth = s->Client()->Post("/v1/graphs/survivor/synthesize", R"({"path":[[0,0],[300,0]]})", "application/json");
  ASSERT_TRUE(synth);
  EXPECT_EQ(synth->status, 200) << synth->body;

  // A restart on the same store brings back none of the deleted graphs and keeps the
  // survivor, ready and served.
  const std::string survivor_id = ready->id;
  s.reset();
  auto again = TestServer::Start(StoreOptions("route_coverage_stages", false), /*start_default=*/false);
  ASSERT_NE(again, nullptr);
  auto list = again->Client()->Get("/v1/graphs");
  ASSERT_TRUE(list && list->status == 200);
  const Json graphs = JsonOf(list)["graphs"];
  ASSERT_EQ(graphs.size(), 1u) << list->body;
  EXPECT_EQ(graphs[0]["id"], survivor_id);
  EXPECT_EQ(graphs[0]["status"], "ready");
  EXPECT_FALSE(again->LogContains("removed graphs/")) << again->Log();
  auto served = again->Client()->Post("/v1/graphs/survivor/synthesize", R"({"path":[[0,0],[300,0]]})",
                                      "application/json");
  ASSERT_TRUE(served);
  EXPECT_EQ(served->status, 200) << served->body.substr(0, 300);
}

// DELETE while a synthesis runs on the graph: the synthesis, started first and still
// running when the DELETE is answered, completes on its snapshot of the (immutable)
// graph; afterwards the graph is gone.
TEST(RouteCoverage, DeleteDuringASynthesisOnTheGraph) {
  auto t = TestServer::Start(StoreOptions("route_coverage_synth", true), /*start_default=*/true);
  ASSERT_NE(t, nullptr);
  // A long spiral (about 270 m, some 200 s of walking): searched and rendered for well over
  // the time the DELETE takes.
  std::ostringstream spiral;
  spiral << "[";
  for (int i = 0; i <= 300; ++i) {
    const double a = 0.05 * i, r = 300 + 10.0 * i;
    spiral << (i ? "," : "") << "[" << r * std::sin(a) << "," << r * std::cos(a) << "]";
  }
  spiral << "]";
  const std::string path = spiral.str();
  using Clock = std::chrono::steady_clock;
  std::atomic<int> status{0};
  std::atomic<int64_t> answered_ns{0};
  std::string body;
  std::thread client([&] {
    auto r = t->Client()->Post("/v1/graphs/default/synthesize", R"({"deadline_ms":8000,"path":)" + path + "}",
                               "application/json");
    answered_ns = Clock::now().time_since_epoch().count();
    status = r ? r->status : -1;
    if (r) body = r->body;
  });
  // Give the request a moment to reach the synthesis, then check it has not answered.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const bool in_flight = status.load() == 0;
  auto d = t->Client()->Delete("/v1/graphs/default");
  const int64_t deleted_ns = Clock::now().time_since_epoch().count();
  ASSERT_TRUE(d);
  EXPECT_EQ(d->status, 200) << d->body;
  client.join();
  ASSERT_TRUE(in_flight && answered_ns.load() > deleted_ns)
      << "the synthesis ended before the DELETE was answered: make the path longer";
  EXPECT_EQ(status.load(), 200) << body.substr(0, 500);
  auto bvh = core::ParseBvh(body, "synth");
  EXPECT_TRUE(bvh.ok()) << (bvh.ok() ? "" : bvh.error().message);
  if (bvh.ok()) {
    EXPECT_GT(bvh->num_frames(), 100);
  }
  auto after = t->Client()->Post("/v1/graphs/default/synthesize", R"({"path":[[0,0],[300,0]]})", "application/json");
  ASSERT_TRUE(after);
  EXPECT_EQ(after->status, 404);
}

}  // namespace
}  // namespace mg::server
