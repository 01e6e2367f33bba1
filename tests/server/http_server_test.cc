// The HTTP API end to end on an ephemeral port, on the generated default graph.
#include "server/http_server.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <latch>
#include <thread>

#include "api/names.h"
#include "api/openapi.h"
#include "core/bvh_reader.h"
#include "http_test_support.h"
#include "test_data.h"

namespace mg::server {
namespace {

using api::Json;
using testing::ExpectError;
using testing::GeneratedBvh;
using testing::JsonOf;
using testing::TestServer;

constexpr size_t kMaxBody = size_t{2} << 20;  // 2 MB for this suite

class HttpServerTest : public testing::SuiteServerTest<HttpServerTest> {
 public:
  static constexpr bool kStartDefault = true;
  static ServerOptions Options() {
    ServerOptions options;
    options.service.data_dir = test::TempDir() / "http_main";
    options.service.limits.deadline_cap_ms = 60000;
    options.service.limits.max_body_bytes = kMaxBody;
    return options;
  }

 protected:

  static std::string UploadClip(const std::string& name, double turn = 0) {
    auto c = server_->Client();
    auto r = c->Post(("/v1/clips?name=" + name).c_str(), GeneratedBvh(name, turn), "text/plain");
    EXPECT_TRUE(r);
    if (!r) return "";
    EXPECT_EQ(r->status, 201) << r->body;
    return JsonOf(r)["id"].get<std::string>();
  }
};

TEST_F(HttpServerTest, Healthz) {
  auto r = server_->Client()->Get("/healthz");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(JsonOf(r), Json({{"status", "ok"}}));
  EXPECT_EQ(r->get_header_value("Access-Control-Allow-Origin"), "*");
}

TEST_F(HttpServerTest, OpenApiIsServed) {
  auto r = server_->Client()->Get("/openapi.json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  // The served document is the static one plus this server's limits (info.x-mograph-limits).
  Json served = JsonOf(r);
  ASSERT_TRUE(served["info"].contains("x-mograph-limits"));
  EXPECT_TRUE(served["info"]["x-mograph-limits"].is_array());
  EXPECT_FALSE(served["info"]["x-mograph-limits"].empty());
  served["info"].erase("x-mograph-limits");
  EXPECT_EQ(served, api::OpenApiDocument());
}

TEST_F(HttpServerTest, MetricsCountRequestsByRouteAndStatus) {
  auto c = server_->Client();
  ASSERT_TRUE(c->Get("/healthz"));
  ASSERT_TRUE(c->Get("/v1/clips/zzzzzzzzzzzz"));
  // A request is counted by the access logger right after its response is written,
  // possibly on another server thread: poll briefly.
  const std::string not_found_line =
      "mograph_http_requests_total{method=\"GET\",route=\"/v1/clips/{id}\",status=\"404\"}";
  const std::string health_line = "mograph_http_requests_total{method=\"GET\",route=\"/healthz\",status=\"200\"}";
  auto r = c->Get("/metrics");
  for (int i = 0; i < 300 && r &&
                  (r->body.find(not_found_line) == std::string::npos || r->body.find(health_line) == std::string::npos);
       ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    r = c->Get("/metrics");
  }
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type").rfind("text/plain", 0), 0u);
  const std::string& m = r->body;
  EXPECT_NE(m.find("# TYPE mograph_http_requests_total counter"), std::string::npos);
  EXPECT_NE(m.find("mograph_http_requests_total{method=\"GET\",route=\"/healthz\",status=\"200\"}"), std::string::npos);
  EXPECT_NE(m.find("mograph_http_requests_total{method=\"GET\",route=\"/v1/clips/{id}\",status=\"404\"}"),
            std::string::npos);
  EXPECT_NE(m.find("mograph_http_request_duration_seconds_bucket{method=\"GET\",route=\"/healthz\",le=\"+Inf\"}"),
            std::string::npos);
  EXPECT_NE(m.find("mograph_builds_running "), std::string::npos);
  EXPECT_NE(m.find("mograph_graphs_stored{status=\"ready\"} "), std::string::npos);
  EXPECT_GE(server_->server().service().metrics().Count("GET", "/healthz", 200), 1);
}

TEST_F(HttpServerTest, AccessLogLinePerRequest) {
  ASSERT_TRUE(server_->Client()->Get("/v1/graphs"));
  // The logger runs after the response is written; give it a moment.
  for (int i = 0; i < 100 && !server_->LogContains("http GET /v1/graphs 200 "); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_TRUE(server_->LogContains("http GET /v1/graphs 200 ")) << server_->Log();
}

TEST_F(HttpServerTest, UnknownRouteGetsEnvelope) {
  const std::string msg = ExpectError(server_->Client()->Get("/v2/nothing"), 404, "not_found");
  EXPECT_EQ(msg, "no route for GET /v2/nothing (see GET /openapi.json)");
}

TEST_F(HttpServerTest, ClipLifecycle) {
  auto c = server_->Client();
  const std::string bvh = GeneratedBvh("life_walk");
  auto r = c->Post("/v1/clips?name=life_walk", bvh, "text/plain");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const Json clip = JsonOf(r);
  const std::string id = clip["id"];
  EXPECT_TRUE(api::IsValidId(id));
  EXPECT_EQ(r->get_header_value("Location"), "/v1/clips/" + id);
  EXPECT_EQ(clip["name"], "life_walk");
  EXPECT_EQ(clip["frames"], 121);  // 4 s at 30 fps
  EXPECT_NEAR(clip["fps"].get<double>(), 30.0, 1e-6);  // Frame Time is written with 9 digits
  EXPECT_EQ(clip["joints"], 21);
  EXPECT_NEAR(clip["duration_s"].get<double>(), 4.0, 1e-6);
  EXPECT_TRUE(clip["hygiene"].is_array());

  r = c->Get("/v1/clips");
  ASSERT_TRUE(r);
  const Json clips = JsonOf(r);
  bool listed = false;
  for (const Json& e : clips["clips"]) listed = listed || e["id"] == id;
  EXPECT_TRUE(listed);

  r = c->Get(("/v1/clips/" + id).c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(JsonOf(r), clip);
  r = c->Get("/v1/clips/life_walk");  // names work too
  ASSERT_TRUE(r);
  EXPECT_EQ(JsonOf(r)["id"], id);

  r = c->Get(("/v1/clips/" + id + "/bvh").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->body, bvh);  // byte for byte as uploaded

  r = c->Delete(("/v1/clips/" + id).c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(JsonOf(r)["deleted"], true);
  ExpectError(c->Get(("/v1/clips/" + id).c_str()), 404, "not_found");
  ExpectError(c->Get(("/v1/clips/" + id + "/bvh").c_str()), 404, "not_found");
  ExpectError(c->Delete(("/v1/clips/" + id).c_str()), 404, "not_found");
}

TEST_F(HttpServerTest, FormEncodedLabelIsIgnored) {
  // What `curl --data-binary @clip.bvh` sends: a large body labelled form-urlencoded.
  const std::string bvh = GeneratedBvh("curl_upload", 0, 8);
  ASSERT_GT(bvh.size(), 8192u);
  auto r = server_->Client()->Post("/v1/clips?name=curl_upload", bvh, "application/x-www-form-urlencoded");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 201) << r->body;
  EXPECT_EQ(JsonOf(r)["name"], "curl_upload");
  r = server_->Client()->Post("/v1/graphs/default/synthesize", R"({"path":[[0,0],[200,0]]})",
                              "application/x-www-form-urlencoded");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
}

TEST_F(HttpServerTest, BadBvhNamesTheLine) {
  std::string bvh = GeneratedBvh("broken");
  const size_t pos = bvh.find("CHANNELS", bvh.find("JOINT"));
  ASSERT_NE(pos, std::string::npos);
  const int line = 1 + static_cast<int>(std::count(bvh.begin(), bvh.begin() + pos, '\n'));
  bvh.replace(pos, 8, "CHANELS");
  const std::string msg =
      ExpectError(server_->Client()->Post("/v1/clips?name=broken", bvh, "text/plain"), 400, "parse_error");
  EXPECT_NE(msg.find("line " + std::to_string(line)), std::string::npos) << msg;
  EXPECT_NE(msg.find("broken"), std::string::npos) << msg;
}

TEST_F(HttpServerTest, ClipUploadErrors) {
  auto c = server_->Client();
  ExpectError(c->Post("/v1/clips?name=empty", "", "text/plain"), 400, "invalid_argument");
  const std::string msg = ExpectError(c->Post("/v1/clips?name=a%20b", GeneratedBvh("x"), "text/plain"), 400,
                                      "invalid_argument");
  EXPECT_EQ(msg.rfind("name: expected", 0), 0u) << msg;
  UploadClip("dup_name");
  const std::string dup =
      ExpectError(c->Post("/v1/clips?name=dup_name", GeneratedBvh("dup_name"), "text/plain"), 409, "failed_precondition");
  EXPECT_NE(dup.find("already used"), std::string::npos);
}

TEST_F(HttpServerTest, OversizedBodyIs413) {
  const std::string big(kMaxBody + 1024, 'x');
  const std::string msg =
      ExpectError(server_->Client()->Post("/v1/clips?name=big", big, "text/plain"), 413, "payload_too_large");
  EXPECT_NE(msg.find("2 MiB"), std::string::npos) << msg;
  const std::string msg2 = ExpectError(
      server_->Client()->Post("/v1/graphs/default/synthesize", big, "application/json"), 413, "payload_too_large");
  EXPECT_FALSE(msg2.empty());
}

TEST_F(HttpServerTest, UnknownIdsAre404) {
  auto c = server_->Client();
  EXPECT_EQ(ExpectError(c->Get("/v1/graphs/nosuchgraph"), 404, "not_found"), "graph 'nosuchgraph' not found");
  ExpectError(c->Get("/v1/graphs/zzzzzzzzzzzz/distance.png"), 404, "not_found");
  ExpectError(c->Delete("/v1/graphs/zzzzzzzzzzzz"), 404, "not_found");
  ExpectError(c->Post("/v1/graphs/nosuchgraph/synthesize", R"({"path":[[0,0],[100,0]]})", "application/json"), 404,
              "not_found");
  // Ids never reach the file system: path-like ids are just unknown.
  ExpectError(c->Get("/v1/clips/..%2F..%2Fetc%2Fpasswd"), 404, "not_found");
  ExpectError(c->Get("/v1/clips/.."), 404, "not_found");
}

TEST_F(HttpServerTest, DefaultGraphIsReady) {
  auto r = server_->Client()->Get("/v1/graphs/default");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  const Json g = JsonOf(r);
  EXPECT_EQ(g["name"], "default");
  EXPECT_EQ(g["status"], "ready");
  EXPECT_EQ(g["progress"], 1.0);
  EXPECT_GT(g["stats"]["nodes"].get<int>(), 0);
  EXPECT_GT(g["stats"]["transitions"].get<int>(), 0);
  EXPECT_EQ(g["origin"].get<std::string>().rfind("generated:", 0), 0u);
  // By id too.
  auto by_id = server_->Client()->Get(("/v1/graphs/" + g["id"].get<std::string>()).c_str());
  ASSERT_TRUE(by_id);
  EXPECT_EQ(JsonOf(by_id)["name"], "default");

  auto list = server_->Client()->Get("/v1/graphs");
  ASSERT_TRUE(list);
  const Json graphs = JsonOf(list);
  bool listed = false;
  for (const Json& e : graphs["graphs"]) listed = listed || e["name"] == "default";
  EXPECT_TRUE(listed);
}

TEST_F(HttpServerTest, DistancePng) {
  auto r = server_->Client()->Get("/v1/graphs/default/distance.png");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "image/png");
  ASSERT_GT(r->body.size(), 8u);
  EXPECT_EQ(r->body.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
}

TEST_F(HttpServerTest, SynthesizeBvhWithReportHeaders) {
  // A deadline no search reaches, so the walk does not depend on the machine's load.
  auto r = server_->Client()->Post("/v1/graphs/default/synthesize",
                                   R"({"path":[[0,0],[400,0],[400,400]],"deadline_ms":60000})", "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  auto motion = core::ParseBvh(r->body, "walk");
  ASSERT_TRUE(motion.ok()) << motion.error().message;
  EXPECT_EQ(std::to_string(motion->num_frames()), r->get_header_value("X-Mograph-Frames"));
  EXPECT_GT(motion->num_frames(), 30);
  for (const char* h : {"X-Mograph-Path-Error-Mean", "X-Mograph-Progress", "X-Mograph-Duration-S",
                        "X-Mograph-Deadline-Hit", "X-Mograph-Search-Ms", "X-Mograph-Deadline-Ms"})
    EXPECT_TRUE(r->has_header(h)) << h;
  // The walk reaches the path's end (docs/quality.md's progress target), and says so.
  EXPECT_GE(std::stod(r->get_header_value("X-Mograph-Progress")), 0.98);
  EXPECT_EQ(r->get_header_value("X-Mograph-Deadline-Hit"), "false");
  EXPECT_EQ(r->get_header_value("X-Mograph-Constraints-Satisfied"), "true");
  EXPECT_EQ(r->get_header_value("X-Mograph-Warnings"), "0");
  EXPECT_NE(r->get_header_value("Access-Control-Expose-Headers").find("X-Mograph-Progress"), std::string::npos);
}

// A walk that stops short of the path's end (1 s of motion for a 6 m path) is
// not `satisfied`, and says so in the headers a BVH-only client gets.
TEST_F(HttpServerTest, SynthesizeStopsShortWarnsInHeaders) {
  auto r = server_->Client()->Post("/v1/graphs/default/synthesize",
                                   R"({"path":[[0,0],[0,600]],"constraints":{"duration_s":1},"deadline_ms":60000})",
                                   "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(r->get_header_value("X-Mograph-Constraints-Satisfied"), "false");
  EXPECT_GE(std::stoi(r->get_header_value("X-Mograph-Warnings")), 1);
  bool short_warning = false;
  for (size_t i = 0; i < r->get_header_value_count("X-Mograph-Warning"); ++i)
    short_warning = short_warning ||
                    r->get_header_value("X-Mograph-Warning", i).find("path: the walk stops short") != std::string::npos;
  EXPECT_TRUE(short_warning);
  EXPECT_NE(r->get_header_value("Access-Control-Expose-Headers").find("X-Mograph-Warning"), std::string::npos);
  // A walk that reaches the end: no warning header, satisfied.
  auto ok = server_->Client()->Post("/v1/graphs/default/synthesize", R"({"path":[[0,0],[0,600]],"deadline_ms":60000})",
                                    "application/json");
  ASSERT_TRUE(ok);
  ASSERT_EQ(ok->status, 200);
  EXPECT_EQ(ok->get_header_value("X-Mograph-Warnings"), "0");
  EXPECT_FALSE(ok->has_header("X-Mograph-Warning"));
  EXPECT_EQ(ok->get_header_value("X-Mograph-Constraints-Satisfied"), "true");
}

TEST_F(HttpServerTest, SynthesizeJsonFormat) {
  auto r = server_->Client()->Post("/v1/graphs/default/synthesize",
                                   R"({"path":[[0,0],[300,0]], "format":"json", "deadline_ms": 999999})",
                                   "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const Json j = JsonOf(r);
  ASSERT_TRUE(j["bvh"].is_string());
  auto motion = core::ParseBvh(j["bvh"].get<std::string>(), "walk");
  ASSERT_TRUE(motion.ok()) << motion.error().message;
  const Json& report = j["report"];
  EXPECT_EQ(report["frames"], motion->num_frames());
  EXPECT_TRUE(report["segments"].is_array());
  EXPECT_GT(report["segments"].size(), 0u);
  EXPECT_TRUE(report["search"]["expanded"].is_number());
  EXPECT_EQ(report["deadline_ms"], 60000);  // capped by the server
  bool warned = false;
  for (const Json& w : report["warnings"]) warned = warned || w.get<std::string>().find("cap") != std::string::npos;
  EXPECT_TRUE(warned);
}

TEST_F(HttpServerTest, SynthesizeRequestErrors) {
  auto c = server_->Client();
  auto post = [&](const std::string& body) {
    return c->Post("/v1/graphs/default/synthesize", body, "application/json");
  };
  EXPECT_EQ(ExpectError(post(R"({"path":[[0,0]]})"), 400, "invalid_argument"), "path: expected at least 2 points, got 1");
  EXPECT_EQ(ExpectError(post(R"({"path":[[0,0],["1",0]]})"), 400, "invalid_argument"),
            "path[1][0]: expected number, got string");
  EXPECT_EQ(ExpectError(post(R"({"path":[[0,0],[1,null]]})"), 400, "invalid_argument"),
            "path[1][1]: expected number, got null");
  EXPECT_NE(ExpectError(post(R"({"path":[[0,0],[1e400,0]]})"), 400, "invalid_argument").find("finite"),
            std::string::npos);
  EXPECT_NE(ExpectError(post(R"({"path":[[0,0],[1,0]])"), 400, "invalid_argument").find("malformed JSON"),
            std::string::npos);
  EXPECT_EQ(ExpectError(post(R"({"path":[[0,0],[1,0]], "sped": 2})"), 400, "invalid_argument").rfind(
                "sped: unknown field", 0),
            0u);
  EXPECT_EQ(ExpectError(post(R"({"path":[[0,0],[1,0]], "seed": "x"})"), 400, "invalid_argument"),
            "seed: expected non-negative integer, got string");
  EXPECT_EQ(ExpectError(post(R"({"path":[[0,0],[100,0]], "start": {"clip": "no_such_clip"}})"), 404, "not_found"),
            "start.clip: unknown clip 'no_such_clip'");
  ExpectError(post(""), 400, "invalid_argument");
}

TEST_F(HttpServerTest, GraphFromUploadedClips) {
  const std::string a = UploadClip("g_straight");
  const std::string b = UploadClip("g_left", 30);
  const std::string d = UploadClip("g_right", -30);
  auto c = server_->Client();
  const Json body = {{"name", "mine"}, {"clips", {a, "g_left", d}}, {"params", {{"fps", 30}}}};
  auto r = c->Post("/v1/graphs", api::DumpJson(body), "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 202) << r->body;
  const Json created = JsonOf(r);
  const std::string id = created["id"];
  EXPECT_EQ(created["status"], "building");
  EXPECT_EQ(created["name"], "mine");
  EXPECT_EQ(r->get_header_value("Location"), "/v1/graphs/" + id);

  auto done = server_->server().service().WaitForGraph(id, 60);
  ASSERT_TRUE(done.ok()) << done.error().message;
  ASSERT_EQ(done->status, api::GraphStatus::kReady) << done->error;

  r = c->Get("/v1/graphs/mine");
  ASSERT_TRUE(r);
  const Json g = JsonOf(r);
  EXPECT_EQ(g["id"], id);
  EXPECT_EQ(g["status"], "ready");
  EXPECT_EQ(g["clips"], Json({a, b, d}));
  EXPECT_EQ(g["stats"]["clips_in"], 3);
  EXPECT_GT(g["stats"]["transitions"].get<int>(), 0);

  r = c->Post("/v1/graphs/mine/synthesize", R"({"path":[[0,0],[200,0],[200,200]]})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  r = c->Get(("/v1/graphs/" + id + "/distance.png").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);

  r = c->Delete("/v1/graphs/mine");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(JsonOf(r)["cancelled"], false);
  ExpectError(c->Get(("/v1/graphs/" + id).c_str()), 404, "not_found");
  const auto dir = test::TempDir() / "http_main" / "graphs";
  EXPECT_FALSE(std::filesystem::exists(dir / (id + ".graph")));
  EXPECT_FALSE(std::filesystem::exists(dir / (id + ".json")));
}

TEST_F(HttpServerTest, GraphCreateErrors) {
  auto c = server_->Client();
  auto post = [&](const std::string& body) { return c->Post("/v1/graphs", body, "application/json"); };
  EXPECT_NE(ExpectError(post("{\"name\":"), 400, "invalid_argument").find("malformed JSON"), std::string::npos);
  EXPECT_EQ(ExpectError(post(R"({"params":{"fps":"30"}})"), 400, "invalid_argument"),
            "params.fps: expected number, got string");
  EXPECT_EQ(ExpectError(post(R"({"params":{"fps":0}})"), 400, "invalid_argument"), "params.fps: expected 1..240, got 0");
  EXPECT_EQ(ExpectError(post(R"({"nmae":"x"})"), 400, "invalid_argument").rfind("nmae: unknown field", 0), 0u);
  EXPECT_EQ(ExpectError(post(R"({"clips":["zzzzzzzzzzzz"]})"), 404, "not_found"),
            "clips[0]: unknown clip 'zzzzzzzzzzzz'");
  UploadClip("for_dup_graph");
  EXPECT_NE(ExpectError(post(R"({"name":"default"})"), 409, "failed_precondition").find("already used"),
            std::string::npos);
}

TEST_F(HttpServerTest, ParallelSynthesizeMatchesSequential) {
  // 8 different requests x 4 copies; no deadline (cap 60 s) so results cannot
  // depend on how busy the machine is.
  std::vector<std::string> bodies;
  for (int i = 0; i < 8; ++i) {
    const double len = 200 + 60 * i;
    const double turn = (i % 2 ? 1 : -1) * 100.0 * (i % 4);
    bodies.push_back(api::DumpJson(
        {{"path", {{0, 0}, {len, 0}, {len, turn}}}, {"seed", i}, {"deadline_ms", 60000}}));
  }
  std::vector<std::string> expected;
  auto c = server_->Client();
  for (const std::string& b : bodies) {
    auto r = c->Post("/v1/graphs/default/synthesize", b, "application/json");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << r->body;
    ASSERT_EQ(r->get_header_value("X-Mograph-Deadline-Hit"), "false");
    expected.push_back(r->body);
  }
  constexpr int kThreads = 32;
  std::vector<std::string> got(kThreads);
  std::vector<int> status(kThreads, 0);
  std::vector<std::thread> threads;
  std::latch ready(kThreads);  // blocking, not spinning: spinners would starve the server on 2 cores
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      auto client = server_->Client();
      ready.arrive_and_wait();  // fire together
      auto r = client->Post("/v1/graphs/default/synthesize", bodies[t % bodies.size()], "application/json");
      if (r) {
        status[t] = r->status;
        got[t] = r->body;
      } else {
        got[t] = "no response: " + httplib::to_string(r.error());
      }
    });
  }
  for (auto& th : threads) th.join();
  for (int t = 0; t < kThreads; ++t) {
    EXPECT_EQ(status[t], 200) << "request " << t << ": " << got[t].substr(0, 200);
    EXPECT_TRUE(got[t] == expected[t % expected.size()]) << "request " << t << " differs from the sequential result";
  }
}

}  // namespace
}  // namespace mg::server
