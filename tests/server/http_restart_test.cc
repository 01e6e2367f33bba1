// Restart with the same data dir: clips and graphs come back, the default graph is
// reused, a build that was running is reported failed, a corrupted graph file is
// refused (not served).
#include <gtest/gtest.h>

#include <filesystem>
#include <set>

#include "core/file_io.h"
#include "http_test_support.h"
#include "test_data.h"

namespace mg::server {
namespace {

using api::Json;
using testing::ExpectError;
using testing::GeneratedBvh;
using testing::JsonOf;
using testing::TestServer;

TEST(HttpRestart, RestoresClipsAndGraphsRefusesCorruptFiles) {
  const auto data = test::TempDir() / "http_restart";
  ServerOptions options;
  options.service.data_dir = data;
  options.service.limits.deadline_cap_ms = 60000;
  const std::string path_body = R"({"path":[[0,0],[300,0],[300,300]], "deadline_ms": 60000})";

  std::string clip_a, clip_b, kept, corrupt, default_id, walk_before, clip_json_before;
  {
    auto server = TestServer::Start(options);
    ASSERT_NE(server, nullptr);
    auto c = server->Client();
    auto r = c->Post("/v1/clips?name=r_straight", GeneratedBvh("r_straight"), "text/plain");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201);
    clip_a = JsonOf(r)["id"];
    clip_json_before = api::DumpJson(JsonOf(r));
    r = c->Post("/v1/clips?name=r_left", GeneratedBvh("r_left", 30), "text/plain");
    ASSERT_TRUE(r);
    clip_b = JsonOf(r)["id"];
    for (const char* name : {"kept", "corrupt"}) {
      r = c->Post("/v1/graphs", api::DumpJson({{"name", name}}), "application/json");
      ASSERT_TRUE(r);
      ASSERT_EQ(r->status, 202) << r->body;
      const std::string id = JsonOf(r)["id"];
      auto done = server->server().service().WaitForGraph(id, 60);
      ASSERT_TRUE(done.ok());
      ASSERT_EQ(done->status, api::GraphStatus::kReady) << done->error;
      (std::string(name) == "kept" ? kept : corrupt) = id;
    }
    r = c->Post("/v1/graphs/kept/synthesize", path_body, "application/json");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << r->body;
    walk_before = r->body;
    default_id = JsonOf(c->Get("/v1/graphs/default"))["id"];
  }

  // Damage: flip one byte in the middle of a graph file; pretend a build was
  // running when the process died (metadata says building, no graph file).
  const auto graphs = data / "graphs";
  {
    auto bytes = core::ReadFileToString(graphs / (corrupt + ".graph"));
    ASSERT_TRUE(bytes.ok());
    std::string b = bytes.value();
    ASSERT_GT(b.size(), 1000u);
    b[b.size() / 2] ^= 0x40;
    ASSERT_TRUE(core::WriteFileAtomic(graphs / (corrupt + ".graph"), b).ok());
    auto meta = core::ReadFileToString(graphs / (kept + ".json"));
    ASSERT_TRUE(meta.ok());
    Json j = Json::parse(meta.value());
    j["id"] = "interrupted1";
    j["name"] = "interrupted";
    j["status"] = "building";
    j["stage"] = "transitions";
    j["progress"] = 0.4;
    j["stats"] = Json::object();
    ASSERT_TRUE(core::WriteFileAtomic(graphs / "interrupted1.json", j.dump()).ok());
    // Junk that must be ignored: a name that is not an id, a half-written temp file.
    ASSERT_TRUE(core::WriteFileAtomic(graphs / "not-an-id.json", "{}").ok());
    ASSERT_TRUE(core::WriteFileAtomic(graphs / (kept + ".json.tmp.1.1"), "partial").ok());
  }

  auto server = TestServer::Start(options);
  ASSERT_NE(server, nullptr);
  auto c = server->Client();

  // Clips: same ids, same metadata, same bytes.
  auto r = c->Get("/v1/clips");
  ASSERT_TRUE(r);
  const Json clips = JsonOf(r);
  std::set<std::string> ids;
  for (const Json& e : clips["clips"]) ids.insert(e["id"].get<std::string>());
  EXPECT_EQ(ids, (std::set<std::string>{clip_a, clip_b}));
  r = c->Get(("/v1/clips/" + clip_a).c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(api::DumpJson(JsonOf(r)), clip_json_before);
  r = c->Get(("/v1/clips/" + clip_a + "/bvh").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->body, GeneratedBvh("r_straight"));

  // The default graph was reused, not rebuilt.
  EXPECT_EQ(JsonOf(c->Get("/v1/graphs/default"))["id"], default_id);
  EXPECT_TRUE(server->LogContains("default: serving stored graph " + default_id)) << server->Log();

  // The kept graph serves the very same walk.
  r = c->Get("/v1/graphs/kept");
  ASSERT_TRUE(r);
  EXPECT_EQ(JsonOf(r)["status"], "ready");
  EXPECT_GT(JsonOf(r)["stats"]["nodes"].get<int>(), 0);
  r = c->Post("/v1/graphs/kept/synthesize", path_body, "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  EXPECT_TRUE(r->body == walk_before) << "walk differs after restart";

  // The corrupted graph: refused with a log line, reported failed, not served.
  r = c->Get(("/v1/graphs/" + corrupt).c_str());
  ASSERT_TRUE(r);
  Json g = JsonOf(r);
  EXPECT_EQ(g["status"], "failed");
  EXPECT_NE(g["error"].get<std::string>().find("checksum"), std::string::npos) << g.dump();
  EXPECT_TRUE(server->LogContains("refusing graph " + corrupt)) << server->Log();
  EXPECT_NE(ExpectError(c->Post("/v1/graphs/corrupt/synthesize", path_body, "application/json"), 409,
                        "failed_precondition")
                .find("checksum"),
            std::string::npos);

  // The interrupted build.
  r = c->Get("/v1/graphs/interrupted");
  ASSERT_TRUE(r);
  g = JsonOf(r);
  EXPECT_EQ(g["status"], "failed");
  EXPECT_EQ(g["error"], "interrupted by restart");
  EXPECT_EQ(JsonOf(c->Get("/v1/graphs"))["graphs"].size(), 4u);  // default, kept, corrupt, interrupted
  EXPECT_FALSE(std::filesystem::exists(graphs / (kept + ".json.tmp.1.1")));

  // Deleting the failed ones works and removes their files.
  ASSERT_TRUE(c->Delete("/v1/graphs/corrupt"));
  EXPECT_FALSE(std::filesystem::exists(graphs / (corrupt + ".graph")));
}

TEST(HttpRestart, DefaultRebuiltWhenItsFileIsCorrupt) {
  const auto data = test::TempDir() / "http_restart_default";
  ServerOptions options;
  options.service.data_dir = data;
  std::string first_id;
  {
    auto server = TestServer::Start(options);
    ASSERT_NE(server, nullptr);
    first_id = JsonOf(server->Client()->Get("/v1/graphs/default"))["id"];
  }
  auto bytes = core::ReadFileToString(data / "graphs" / (first_id + ".graph"));
  ASSERT_TRUE(bytes.ok());
  std::string b = bytes.value();
  b.resize(b.size() / 2);  // truncated
  ASSERT_TRUE(core::WriteFileAtomic(data / "graphs" / (first_id + ".graph"), b).ok());

  auto server = TestServer::Start(options);
  ASSERT_NE(server, nullptr);
  const Json g = JsonOf(server->Client()->Get("/v1/graphs/default"));
  EXPECT_EQ(g["status"], "ready");
  EXPECT_NE(g["id"], first_id);
  EXPECT_TRUE(server->LogContains("refusing graph " + first_id)) << server->Log();
}

}  // namespace
}  // namespace mg::server
