// The motion-matching session routes over HTTP (server/session_routes.cc): create,
// step, delete on the generated `default` graph; the bounded count (429); unknown,
// ended and other graphs' sessions (404); hostile and malformed bodies (400), each
// answered with the error envelope {"error": {"code", "message"}}.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "http_test_support.h"
#include "test_data.h"

namespace mg::server {
namespace {

using api::Json;
using testing::ExpectError;
using testing::GeneratedBvh;
using testing::JsonOf;
using testing::TestServer;

constexpr int kMaxSessions = 3;

class SessionHttpTest : public testing::SuiteServerTest<SessionHttpTest> {
 public:
  static ServerOptions Options() {
    ServerOptions options;
    options.service.data_dir = test::TempDir() / "session_http";
    options.service.sessions.max_sessions = kMaxSessions;
    options.service.sessions.max_frames_per_step = 120;
    return options;
  }
  static constexpr bool kStartDefault = true;

 protected:
  static std::string Create(httplib::Client& c, const std::string& body = "") {
    auto r = c.Post("/v1/graphs/default/sessions", body, "application/json");
    EXPECT_TRUE(r);
    if (!r) return "";
    EXPECT_EQ(r->status, 201) << r->body;
    const Json j = JsonOf(r);
    return j.contains("id") ? j["id"].get<std::string>() : "";
  }
  static httplib::Result Step(httplib::Client& c, const std::string& sid, const std::string& body,
                              const std::string& graph = "default") {
    return c.Post(("/v1/graphs/" + graph + "/sessions/" + sid + "/step").c_str(), body, "application/json");
  }
  static void Delete(httplib::Client& c, const std::string& sid) {
    auto r = c.Delete(("/v1/graphs/default/sessions/" + sid).c_str());
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200) << r->body;
  }
};

TEST_F(SessionHttpTest, CreateStepDeleteMovesInTheCommandedDirection) {
  auto c = server_->Client();
  auto r = c->Post("/v1/graphs/default/sessions", R"({"position": [50, -20], "heading_rad": 0})", "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const Json created = JsonOf(r);
  const std::string sid = created["id"];
  EXPECT_EQ(r->get_header_value("Location"), "/v1/graphs/" + created["graph"].get<std::string>() + "/sessions/" + sid);
  const size_t joints = created["joints"].size();
  ASSERT_GT(joints, 1u);
  EXPECT_EQ(created["parents"].size(), joints);
  EXPECT_EQ(created["frame"]["rotations"].size(), joints);
  EXPECT_NEAR(created["frame"]["floor"]["position"][0].get<double>(), 50, 1e-6);
  EXPECT_NEAR(created["frame"]["floor"]["position"][1].get<double>(), -20, 1e-6);

  // +X at 1.2 m/s (centimetres), 2 x 90 frames (6 s at 30 Hz).
  std::vector<Json> steps;
  for (int k = 0; k < 2; ++k) {
    r = Step(*c, sid, R"({"velocity": [120, 0], "frames": 90})");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << r->body;
    steps.push_back(JsonOf(r));
    ASSERT_EQ(steps.back()["frames"].size(), 90u);
  }
  const Json& f0 = steps[1]["frames"][0];
  const Json& f1 = steps[1]["frames"][89];
  EXPECT_EQ(f1["rotations"].size(), joints);
  EXPECT_EQ(f1["positions"].size(), joints);
  EXPECT_EQ(f1["root"]["rotation"].size(), 4u);
  const double dx = f1["floor"]["position"][0].get<double>() - f0["floor"]["position"][0].get<double>();
  const double dz = f1["floor"]["position"][1].get<double>() - f0["floor"]["position"][1].get<double>();
  EXPECT_GT(dx, 150) << dx << " " << dz;
  EXPECT_GT(dx, 3 * std::abs(dz)) << dx << " " << dz;
  // A unit quaternion per joint.
  for (const Json& q : f1["rotations"]) {
    double n = 0;
    for (const Json& v : q) n += v.get<double>() * v.get<double>();
    EXPECT_NEAR(n, 1, 1e-9);
  }

  // A short trajectory instead of a velocity: along -Z.
  const double x = f1["floor"]["position"][0], z = f1["floor"]["position"][1];
  const std::string traj = "{\"trajectory\": [[" + std::to_string(x) + ", " + std::to_string(z - 40) + ", 3.14159], [" +
                           std::to_string(x) + ", " + std::to_string(z - 80) + ", 3.14159], [" + std::to_string(x) +
                           ", " + std::to_string(z - 120) + ", 3.14159]], \"frames\": 10}";
  r = Step(*c, sid, traj);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;

  Delete(*c, sid);
  ExpectError(Step(*c, sid, "{}"), 404, "not_found");
  ExpectError(c->Delete(("/v1/graphs/default/sessions/" + sid).c_str()), 404, "not_found");
}

TEST_F(SessionHttpTest, BoundedInNumber) {
  auto c = server_->Client();
  std::vector<std::string> ids;
  for (int i = 0; i < kMaxSessions; ++i) ids.push_back(Create(*c));
  const std::string msg =
      ExpectError(c->Post("/v1/graphs/default/sessions", "", "application/json"), 429, "too_many_sessions");
  EXPECT_NE(msg.find("the limit is 3"), std::string::npos) << msg;
  Delete(*c, ids.back());
  ids.back() = Create(*c);  // a slot again
  for (const std::string& id : ids) Delete(*c, id);
}

TEST_F(SessionHttpTest, UnknownSessionsAndGraphs) {
  auto c = server_->Client();
  ExpectError(Step(*c, "no0such0session", "{}"), 404, "not_found");
  ExpectError(c->Delete("/v1/graphs/default/sessions/no0such0session"), 404, "not_found");
  ExpectError(c->Post("/v1/graphs/no0such0graph/sessions", "", "application/json"), 404, "not_found");
  const std::string sid = Create(*c);
  ExpectError(Step(*c, sid, "{}", "no0such0graph"), 404, "not_found");
  ExpectError(c->Post("/v1/graphs/default/sessions", R"({"start": {"clip": "no0such0clip"}})", "application/json"), 404,
              "not_found");

  // A second graph: the first graph's session is not reachable through it, and
  // deleting a graph ends its sessions.
  for (const auto& [name, turn] : std::vector<std::pair<std::string, double>>{{"s_straight", 0}, {"s_left", 30}}) {
    auto r = c->Post(("/v1/clips?name=" + name).c_str(), GeneratedBvh(name, turn, 6), "text/plain");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201) << r->body;
  }
  auto r = c->Post("/v1/graphs", R"({"name": "other", "clips": ["s_straight", "s_left"]})", "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 202) << r->body;
  const std::string other = JsonOf(r)["id"];
  auto done = server_->server().service().WaitForGraph(other, 120);
  ASSERT_TRUE(done.ok());
  ASSERT_EQ(done->status, api::GraphStatus::kReady) << done->error;
  ExpectError(Step(*c, sid, "{}", "other"), 404, "not_found");
  EXPECT_EQ(Step(*c, sid, "{}")->status, 200);
  r = c->Post("/v1/graphs/other/sessions", "", "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string on_other = JsonOf(r)["id"];
  EXPECT_EQ(Step(*c, on_other, "{}", "other")->status, 200);
  r = c->Delete("/v1/graphs/other");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  ExpectError(Step(*c, on_other, "{}", "other"), 404, "not_found");
  EXPECT_EQ(server_->server().service().sessions().size(), 1);
  Delete(*c, sid);
}

TEST_F(SessionHttpTest, HostileAndMalformedBodiesAre400WithTheEnvelope) {
  auto c = server_->Client();
  const std::string sid = Create(*c);
  const std::vector<std::pair<std::string, std::string>> steps = {
      {"{", "malformed JSON"},
      {"[1, 2]", "object"},
      {std::string(200, '[') + std::string(200, ']'), "deeper than"},
      {R"({"velocity": [1, 2], "velocity": [3, 4]})", "duplicate"},
      {R"({"velocity": "fast"})", "velocity"},
      {R"({"velocity": [1]})", "velocity"},
      {R"({"velocity": [1e400, 0]})", ""},
      {R"({"frames": 0})", "frames"},
      {R"({"frames": 121})", "frames"},
      {R"({"frames": 2.5})", "frames"},
      {R"({"frames": -99999999999999999999})", "frames"},
      {R"({"facing_rad": "north"})", "facing_rad"},
      {R"({"trajectory": [[0, 0, 0]]})", "trajectory"},
      {R"({"trajectory": [[0, 0], [0, 0], [0, 0]]})", "trajectory[0]"},
      {R"({"trajectory": [[0, 0, 0], [0, 0, 0], [0, 0, "x"]]})", "trajectory[2][2]"},
      {R"({"trajectory": [[0, 0, 0], [0, 0, 0], [0, 0, 0]], "velocity": [1, 0]})", "either"},
      {R"({"speed": 3})", "speed"},
  };
  for (const auto& [body, needle] : steps) {
    SCOPED_TRACE(body.substr(0, 60));
    const std::string msg = ExpectError(Step(*c, sid, body), 400, "invalid_argument");
    EXPECT_NE(msg.find(needle), std::string::npos) << msg;
  }
  const std::vector<std::pair<std::string, std::string>> creates = {
      {"{", "malformed JSON"},
      {R"({"start": 3})", "start"},
      {R"({"start": {"frame": -1}})", "start.frame"},
      {R"({"start": {"frame": 100000000}})", "start.frame"},
      {R"({"position": [0, 0, 0]})", "position"},
      {R"({"heading_rad": null})", "heading_rad"},
      {R"({"matching": {"weights": {"foot_position": -1}}})", "weights.foot_position"},
      {R"({"matching": {"search_interval_s": 0}})", "matching"},
      {R"({"matching": {"bogus": 1}})", "bogus"},
      {R"({"colour": "red"})", "colour"},
  };
  for (const auto& [body, needle] : creates) {
    SCOPED_TRACE(body);
    const std::string msg =
        ExpectError(c->Post("/v1/graphs/default/sessions", body, "application/json"), 400, "invalid_argument");
    EXPECT_NE(msg.find(needle), std::string::npos) << msg;
  }
  // None of them left a session behind; the session still steps.
  EXPECT_EQ(server_->server().service().sessions().size(), 1);
  EXPECT_EQ(Step(*c, sid, "{}")->status, 200);
  Delete(*c, sid);
}

}  // namespace
}  // namespace mg::server
