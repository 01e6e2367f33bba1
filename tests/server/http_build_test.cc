// Graph builds over HTTP with builds held at the start (ServiceOptions::before_build):
// the "building" answers, queueing past --max-builds, and DELETE cancelling.
#include <gtest/gtest.h>

#include <condition_variable>
#include <filesystem>
#include <mutex>

#include "http_test_support.h"
#include "test_data.h"

namespace mg::server {
namespace {

using api::Json;
using testing::ExpectError;
using testing::GeneratedBvh;
using testing::JsonOf;
using testing::TestServer;

// Holds every build at its start until released.
struct Gate {
  std::mutex mu;
  std::condition_variable cv;
  bool open = false;
  int waiting = 0;
  void Wait() {
    std::unique_lock<std::mutex> lock(mu);
    ++waiting;
    cv.notify_all();
    cv.wait(lock, [this] { return open; });
    --waiting;
  }
  void WaitForHeld(int n) {
    std::unique_lock<std::mutex> lock(mu);
    cv.wait_for(lock, std::chrono::seconds(30), [&] { return waiting >= n; });
  }
  void Open() {
    std::lock_guard<std::mutex> lock(mu);
    open = true;
    cv.notify_all();
  }
};

TEST(HttpBuild, BuildingStateQueueAndCancel) {
  auto gate = std::make_shared<Gate>();
  ServerOptions options;
  const auto data = test::TempDir() / "http_build";
  options.service.data_dir = data;
  options.service.default_graph = false;
  options.service.limits.max_builds = 1;
  options.service.before_build = [gate](const std::string&) { gate->Wait(); };
  auto server = TestServer::Start(options, /*start_default=*/false);
  ASSERT_NE(server, nullptr);
  auto c = server->Client();

  // No clips yet: nothing to build from.
  EXPECT_NE(ExpectError(c->Post("/v1/graphs", "", "application/json"), 409, "failed_precondition").find("no clips"),
            std::string::npos);
  for (const auto& [name, turn] : std::vector<std::pair<std::string, double>>{{"b_straight", 0}, {"b_left", 30}}) {
    auto r = c->Post(("/v1/clips?name=" + name).c_str(), GeneratedBvh(name, turn), "text/plain");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201) << r->body;
  }

  auto r = c->Post("/v1/graphs", R"({"name": "first"})", "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 202) << r->body;
  const std::string first = JsonOf(r)["id"];
  r = c->Post("/v1/graphs", R"({"name": "second"})", "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 202) << r->body;
  const std::string second = JsonOf(r)["id"];
  gate->WaitForHeld(1);  // "first" holds the only build worker; "second" waits in the queue

  r = c->Get("/v1/graphs/second");
  ASSERT_TRUE(r);
  Json g = JsonOf(r);
  EXPECT_EQ(g["status"], "building");
  EXPECT_EQ(g["stage"], "queued");
  EXPECT_EQ(g["progress"], 0.0);
  // The metadata is on disk before the build starts.
  EXPECT_TRUE(std::filesystem::exists(data / "graphs" / (second + ".json")));

  const std::string msg = ExpectError(
      c->Post("/v1/graphs/first/synthesize", R"({"path":[[0,0],[100,0]]})", "application/json"), 409, "building");
  EXPECT_NE(msg.find("still building"), std::string::npos) << msg;
  ExpectError(c->Get("/v1/graphs/first/distance.png"), 409, "building");

  r = c->Get("/metrics");
  ASSERT_TRUE(r);
  EXPECT_NE(r->body.find("mograph_builds_running 1\n"), std::string::npos) << r->body;
  EXPECT_NE(r->body.find("mograph_builds_queued 1\n"), std::string::npos) << r->body;

  // DELETE cancels the held build and the queued one.
  r = c->Delete(("/v1/graphs/" + first).c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(JsonOf(r)["cancelled"], true);
  r = c->Delete("/v1/graphs/second");
  ASSERT_TRUE(r);
  EXPECT_EQ(JsonOf(r)["cancelled"], true);
  gate->Open();

  // A third build runs to the end.
  r = c->Post("/v1/graphs", R"({"name": "third", "params": {"window_s": 0.2}})", "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 202) << r->body;
  const std::string third = JsonOf(r)["id"];
  auto done = server->server().service().WaitForGraph(third, 60);
  ASSERT_TRUE(done.ok());
  EXPECT_EQ(done->status, api::GraphStatus::kReady) << done->error;
  EXPECT_NEAR(done->params.window_s, 0.2, 1e-12);

  ExpectError(c->Get(("/v1/graphs/" + first).c_str()), 404, "not_found");
  ExpectError(c->Get(("/v1/graphs/" + second).c_str()), 404, "not_found");
  for (const std::string& id : {first, second})
    for (const char* ext : {".json", ".graph", ".png"})
      EXPECT_FALSE(std::filesystem::exists(data / "graphs" / (id + ext))) << id << ext;
  EXPECT_TRUE(std::filesystem::exists(data / "graphs" / (third + ".graph")));
}

}  // namespace
}  // namespace mg::server
