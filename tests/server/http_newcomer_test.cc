// What a newcomer meets on the HTTP API (issue 15): a wrong method gets 405 with
// Allow, refused bodies are logged with their route, the graph list is small by
// default, `--no-default` does not serve a stored `default`, and positions in a
// clip can be given in the source file's frames or seconds, with the answer in
// both numberings.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include "http_test_support.h"
#include "test_data.h"

namespace mg::server {
namespace {

using api::Json;
using testing::ExpectError;
using testing::JsonOf;
using testing::TestServer;

class NewcomerTest : public testing::SuiteServerTest<NewcomerTest> {
 public:
  static constexpr bool kStartDefault = true;
  static ServerOptions Options() {
    ServerOptions options;
    options.service.data_dir = test::TempDir() / "http_newcomer";
    options.service.limits.deadline_cap_ms = 60000;
    options.service.limits.max_body_bytes = size_t{1} << 20;
    return options;
  }
  static bool WaitForLog(const std::string& needle) {
    for (int i = 0; i < 200 && !server_->LogContains(needle); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    return server_->LogContains(needle);
  }
};

TEST_F(NewcomerTest, WrongMethodIs405WithAllow) {
  auto c = server_->Client();
  auto put = c->Put("/v1/graphs", "{}", "application/json");
  EXPECT_NE(ExpectError(put, 405, "method_not_allowed").find("PUT is not allowed on /v1/graphs"), std::string::npos);
  EXPECT_EQ(put->get_header_value("Allow"), "POST, GET, HEAD, OPTIONS");
  auto del = c->Delete("/v1/clips");
  ExpectError(del, 405, "method_not_allowed");
  EXPECT_EQ(del->get_header_value("Allow"), "POST, GET, HEAD, OPTIONS");
  auto get = c->Get("/v1/graphs/default/synthesize");
  ExpectError(get, 405, "method_not_allowed");
  EXPECT_EQ(get->get_header_value("Allow"), "POST, OPTIONS");
  auto post = c->Post("/v1/graphs/default", "{}", "application/json");
  ExpectError(post, 405, "method_not_allowed");
  EXPECT_EQ(post->get_header_value("Allow"), "GET, DELETE, HEAD, OPTIONS");
  // Logged and counted under the route's pattern; a path no route has stays 404 / unmatched.
  EXPECT_TRUE(WaitForLog("http PUT /v1/graphs 405 ")) << server_->Log();
  EXPECT_TRUE(WaitForLog("http POST /v1/graphs/{id} 405 ")) << server_->Log();
  ExpectError(c->Put("/v2/nothing", "{}", "application/json"), 404, "not_found");
  EXPECT_TRUE(WaitForLog("http PUT unmatched 404 ")) << server_->Log();
}

TEST_F(NewcomerTest, RefusedBodiesAreLoggedWithTheirRoute) {
  auto c = server_->Client();
  const std::string big((size_t{1} << 20) + 10, 'x');
  EXPECT_NE(ExpectError(c->Post("/v1/clips?name=big", big, "text/plain"), 413, "payload_too_large").find("1 MiB"),
            std::string::npos);
  EXPECT_TRUE(WaitForLog("http POST /v1/clips 413 ")) << server_->Log();
  ExpectError(c->Post("/v1/graphs/default/synthesize", big, "application/json"), 413, "payload_too_large");
  EXPECT_TRUE(WaitForLog("http POST /v1/graphs/{id}/synthesize 413 ")) << server_->Log();
  EXPECT_FALSE(server_->LogContains("http POST unmatched 413")) << server_->Log();
}

TEST_F(NewcomerTest, GraphListIsSmallUnlessAskedForInFull) {
  auto c = server_->Client();
  auto small = c->Get("/v1/graphs");
  ASSERT_TRUE(small);
  ASSERT_EQ(small->status, 200);
  auto full = c->Get("/v1/graphs?view=full");
  ASSERT_TRUE(full);
  ASSERT_EQ(full->status, 200);
  const Json s = JsonOf(small)["graphs"], f = JsonOf(full)["graphs"];
  ASSERT_EQ(s.size(), f.size());
  ASSERT_GE(s.size(), 1u);
  for (size_t i = 0; i < s.size(); ++i) {
    EXPECT_EQ(s[i]["id"], f[i]["id"]);
    EXPECT_FALSE(s[i].contains("params"));
    EXPECT_FALSE(s[i].contains("clips"));
    EXPECT_EQ(s[i]["num_clips"], f[i]["clips"].size());
    EXPECT_TRUE(f[i].contains("params"));
    if (f[i]["status"] != "ready") continue;
    EXPECT_TRUE(f[i]["stats"].contains("hygiene_findings"));
    EXPECT_FALSE(s[i]["stats"].contains("hygiene_findings"));
    EXPECT_FALSE(s[i]["stats"].contains("stages"));
    EXPECT_EQ(s[i]["stats"]["hygiene_findings_count"], f[i]["stats"]["hygiene_findings"].size());
    // The web page reads units_per_metre from the list.
    EXPECT_EQ(s[i]["stats"]["units_per_metre"], f[i]["stats"]["units_per_metre"]);
    EXPECT_EQ(s[i]["stats"]["body_length"], f[i]["stats"]["body_length"]);
  }
  EXPECT_LT(small->body.size(), full->body.size());
  // One graph in full is what GET /v1/graphs/{id} gives.
  auto one = c->Get(("/v1/graphs/" + f[0]["id"].get<std::string>()).c_str());
  ASSERT_TRUE(one);
  EXPECT_EQ(JsonOf(one), f[0]);
  EXPECT_EQ(ExpectError(c->Get("/v1/graphs?view=tiny"), 400, "invalid_argument"),
            "view: expected summary or full, got 'tiny'");
}

// Clip positions in the source file's frames / seconds. The clip is uploaded at
// 60 fps and the graph built at 30 fps, so source frame 2k is graph frame k.
TEST_F(NewcomerTest, SourceFramesAndSecondsMapToGraphFrames) {
  auto c = server_->Client();
  core::LocomotionOptions opt;
  opt.fps = 60;
  core::WalkSpec spec;
  spec.name = "src60";
  spec.seconds = 6;
  core::Motion m = core::GenerateWalk(spec, opt);
  m.set_name("src60");
  auto r = c->Post("/v1/clips?name=src60", core::FormatBvh(m), "text/plain");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const int source_frames = JsonOf(r)["frames"].get<int>();
  ASSERT_EQ(source_frames, m.num_frames());
  r = c->Post("/v1/graphs", R"({"name":"g60","clips":["src60"],"params":{"fps":30,"trim_hygiene":false}})",
              "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 202) << r->body;
  auto done = server_->server().service().WaitForGraph("g60", 120);
  ASSERT_TRUE(done.ok()) << done.error().message;
  ASSERT_EQ(done->status, api::GraphStatus::kReady) << done->error;
  const int graph_frames = (source_frames - 1) / 2 + 1;  // 60 -> 30 fps

  auto synth = [&](const std::string& start) {
    return c->Post("/v1/graphs/g60/synthesize",
                   R"({"path":[[0,0],[0,300]],"format":"json","deadline_ms":60000,"start":)" + start + "}",
                   "application/json");
  };
  // A graph frame past the clip's graph frames but inside its source frames: the
  // message gives both numberings and says how to name a source frame.
  const std::string msg = ExpectError(synth(R"({"clip":"src60","frame":300})"), 400, "invalid_argument");
  EXPECT_EQ(msg.rfind("start.frame: 300 outside clip 'src60' (0.." + std::to_string(graph_frames - 1) +
                          " graph frames at 30 fps; source frames 0.." + std::to_string(source_frames - 1) +
                          " at 60 fps; give source_frame or source_time_s",
                      0),
            0u)
      << msg;
  // Source frame 300 = 5 s = graph frame 150: the walk's first segment starts at
  // the clip's node nearest it, and reports it in both numberings.
  Json first_by_frame, first_by_source, first_by_time;
  for (const auto& [start, out] :
       {std::pair<std::string, Json*>{R"({"clip":"src60","frame":150})", &first_by_frame},
        {R"({"clip":"src60","source_frame":300})", &first_by_source},
        {R"({"clip":"src60","source_time_s":5.0})", &first_by_time}}) {
    auto res = synth(start);
    ASSERT_TRUE(res);
    ASSERT_EQ(res->status, 200) << start << ": " << res->body;
    *out = JsonOf(res)["report"]["segments"][0];
  }
  EXPECT_EQ(first_by_source, first_by_frame);
  EXPECT_EQ(first_by_time, first_by_frame);
  EXPECT_EQ(first_by_frame["clip"], "src60");
  EXPECT_EQ(first_by_frame["source_clip"], "src60");
  EXPECT_EQ(first_by_frame["source_begin"].get<int>(), 2 * first_by_frame["begin"].get<int>());
  EXPECT_EQ(first_by_frame["source_end"].get<int>(), 2 * (first_by_frame["end"].get<int>() - 1) + 1);
  // Out of the source file, both at once, negative: refused naming the field.
  EXPECT_NE(ExpectError(synth(R"({"clip":"src60","source_frame":100000})"), 400, "invalid_argument")
                .find("start.source_frame: 100000 of clip 'src60' is not in the graph: its pieces keep source frames 0.." +
                      std::to_string(source_frames - 1)),
            std::string::npos);
  EXPECT_EQ(ExpectError(synth(R"({"clip":"src60","frame":3,"source_frame":6})"), 400, "invalid_argument")
                .rfind("start.frame: give one of frame", 0),
            0u);
  EXPECT_EQ(ExpectError(synth(R"({"clip":"src60","source_time_s":-1})"), 400, "invalid_argument"),
            "start.source_time_s: expected >= 0 s, got -1");
  // A pose constraint by source frame, and the error path style of the search's
  // own checks (constraints.poses[i], as the parser's).
  auto pose = c->Post("/v1/graphs/g60/synthesize",
                      R"({"path":[[0,0],[0,300]],"format":"json","deadline_ms":60000,
                          "constraints":{"poses":[{"clip":"src60","source_frame":240,"time_s":1.0,"tolerance_s":3}]}})",
                      "application/json");
  ASSERT_TRUE(pose);
  EXPECT_EQ(pose->status, 200) << pose->body;
  EXPECT_NE(ExpectError(c->Post("/v1/graphs/g60/synthesize",
                                R"({"path":[[0,0],[0,300]],"constraints":{"poses":[{"clip":"src60","frame":100000,"time_s":1}]}})",
                                "application/json"),
                        400, "invalid_argument")
                .rfind("constraints.poses[0].frame: 100000 outside clip 'src60'", 0),
            std::string::npos);
  EXPECT_EQ(ExpectError(c->Post("/v1/graphs/g60/synthesize",
                                R"({"path":[[0,0],[0,300]],"constraints":{"poses":[{"clip":"src60","frame":1}]}})",
                                "application/json"),
                        400, "invalid_argument")
                .rfind("constraints.poses[0].time_s: required", 0),
            0u);
}

// POST /v1/graphs with no body at all (every field is optional): a build of every
// stored clip, 202, as with "{}".
TEST_F(NewcomerTest, GraphFromAnEmptyBody) {
  auto c = server_->Client();
  auto up = c->Post("/v1/clips?name=for_empty_body", core::FormatBvh(core::GenerateLocomotionSet().front()), "text/plain");
  ASSERT_TRUE(up);
  ASSERT_EQ(up->status, 201) << up->body;
  auto r = c->Post("/v1/graphs", "", "");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 202) << r->body;
  auto done = server_->server().service().WaitForGraph(JsonOf(r)["id"].get<std::string>(), 120);
  ASSERT_TRUE(done.ok()) << done.error().message;
  EXPECT_NE(done->status, api::GraphStatus::kBuilding);
}

// `--no-default` (ServiceOptions::default_graph = false) does not serve the
// `default` an earlier serve built; its files stay, and a later serve uses them.
TEST(NoDefault, StoredDefaultIsNotServed) {
  const auto dir = test::TempDir() / "http_no_default";
  std::filesystem::remove_all(dir);
  ServerOptions options;
  options.service.data_dir = dir;
  std::string id;
  {
    auto s = TestServer::Start(options, /*start_default=*/true);
    ASSERT_NE(s, nullptr);
    auto g = s->Client()->Get("/v1/graphs/default");
    ASSERT_TRUE(g);
    ASSERT_EQ(g->status, 200);
    id = JsonOf(g)["id"].get<std::string>();
  }
  {
    options.service.default_graph = false;
    auto s = TestServer::Start(options, /*start_default=*/true);
    ASSERT_NE(s, nullptr);
    auto c = s->Client();
    ExpectError(c->Get("/v1/graphs/default"), 404, "not_found");
    ExpectError(c->Post("/v1/graphs/default/synthesize", R"({"path":[[0,0],[100,0]]})", "application/json"), 404,
                "not_found");
    auto list = c->Get("/v1/graphs");
    ASSERT_TRUE(list);
    EXPECT_EQ(JsonOf(list)["graphs"].size(), 0u) << list->body;
    EXPECT_NE(ExpectError(c->Post("/v1/graphs", R"({"name":"default"})", "application/json"), 409,
                          "failed_precondition")
                  .find("--no-default"),
              std::string::npos);
    EXPECT_TRUE(s->LogContains("--no-default: not serving stored graph " + id)) << s->Log();
    EXPECT_TRUE(std::filesystem::exists(dir / "graphs" / (id + ".graph")));
  }
  {
    options.service.default_graph = true;
    auto s = TestServer::Start(options, /*start_default=*/true);
    ASSERT_NE(s, nullptr);
    EXPECT_TRUE(s->LogContains("default: serving stored graph " + id)) << s->Log();
  }
}

}  // namespace
}  // namespace mg::server
