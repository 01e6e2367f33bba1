// Issue 12's build and start-up cases, as a careless or hostile client would try
// them against a real server on an ephemeral loopback port: build requests over
// every build limit (refused 400 before anything is registered or queued), a full
// build queue (429), a build running past its deadline (cancelled, failed), an
// upload whose Frame Time would resample a 2-frame clip to millions of frames, a
// 500 whose details (file paths) stay in the log, and `mograph serve` on a
// non-loopback address without a token. ctest label `hostile`.
#include <sys/wait.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "server/http_test_support.h"
#include "test_data.h"

namespace mg::server {
namespace {

namespace fs = std::filesystem;
using api::Json;
using testing::ExpectError;
using testing::GeneratedBvh;
using testing::JsonOf;
using testing::TestServer;
using Clock = std::chrono::steady_clock;

ServerOptions Options(const std::string& dir) {
  ServerOptions options;
  options.service.data_dir = test::TempDir() / dir;
  fs::remove_all(options.service.data_dir);
  options.access_log = false;
  return options;
}

void Upload(TestServer& t, const std::string& name, double seconds = 4) {
  auto r = t.Client()->Post(("/v1/clips?name=" + name).c_str(), GeneratedBvh(name, 25, seconds), "text/plain");
  ASSERT_TRUE(r && r->status == 201) << name << ": " << (r ? r->body : "no answer");
}

// A two-frame clip whose Frame Time is `frame_time` seconds.
std::string TwoFrameBvh(const std::string& frame_time) {
  return "HIERARCHY\nROOT hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
         "Yrotation\n JOINT knee\n {\n  OFFSET 0 -40 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n"
         "   OFFSET 0 -40 0\n  }\n }\n}\nMOTION\nFrames: 2\nFrame Time: " +
         frame_time + "\n0 90 0 0 0 0 0 0 0\n1 90 0 0 0 0 0 0 0\n";
}

TEST(HostileBuildTest, BuildRequestsOverTheLimitsAre400BeforeAnythingIsQueued) {
  ServerOptions options = Options("hostile_build_limits");
  api::Limits& l = options.service.limits;
  l.max_build_clips = 2;
  l.max_build_frames = 300;  // a 4 s clip is 121 frames at 30 fps, 481 at 120
  // image_size and dense_limit_frames: the default limits (4096, 100000).
  auto t = TestServer::Start(options, /*start_default=*/false);
  ASSERT_NE(t, nullptr);
  for (const char* name : {"ba", "bb", "bc"}) Upload(*t, name);
  struct Case {
    std::string body, needle;
  };
  const Case cases[] = {
      {R"({"clips":["ba","bb","bc"]})", "--max-build-clips"},
      {R"({})", "--max-build-clips"},  // every stored clip: 3
      {R"({"clips":["ba","ba"]})", "listed twice"},
      {R"({"clips":["ba",")" + t->server().service().clips().Resolve("ba")->id + R"("]})", "listed twice"},
      {R"({"clips":["ba"],"params":{"fps":120}})", "--max-build-frames"},
      {R"({"clips":["ba","bb","ba"]})", "--max-build-clips"},
      {R"({"clips":["ba"],"params":{"image_size":16384}})", "image_size"},
      {R"({"clips":["ba"],"params":{"dense_limit_frames":100000000}})", "dense_limit_frames"},
  };
  for (const Case& c : cases) {
    const std::string m = ExpectError(t->Client()->Post("/v1/graphs", c.body, "application/json"), 400, "invalid_argument");
    EXPECT_NE(m.find(c.needle), std::string::npos) << c.body << " -> " << m;
  }
  // Nothing was registered or queued.
  EXPECT_EQ(t->server().service().graphs().size(), 0u);
  auto list = t->Client()->Get("/v1/graphs");
  ASSERT_TRUE(list && list->status == 200);
  EXPECT_TRUE(JsonOf(list)["graphs"].empty()) << list->body;
  // Within the limits it builds.
  auto ok = t->Client()->Post("/v1/graphs", R"({"clips":["ba","bb"],"params":{"image_size":64}})", "application/json");
  ASSERT_TRUE(ok && ok->status == 202) << (ok ? ok->body : "no answer");
}

// Issue 12: any Frame Time was accepted, so a 2-frame clip could resample to
// millions of frames.
TEST(HostileBuildTest, UploadFrameTimeOutsideTheLimitsIs400) {
  auto t = TestServer::Start(Options("hostile_frame_time"), /*start_default=*/false);
  ASSERT_NE(t, nullptr);
  for (const char* ft : {"3600", "2", "0.000001", "1e-9"}) {
    const std::string m =
        ExpectError(t->Client()->Post("/v1/clips?name=long", TwoFrameBvh(ft), "text/plain"), 400, "invalid_argument");
    EXPECT_NE(m.find("--max-frame-time-s"), std::string::npos) << ft << " -> " << m;
  }
  EXPECT_EQ(t->server().service().clips().size(), 0u);
  auto ok = t->Client()->Post("/v1/clips?name=fine", TwoFrameBvh("0.0333333"), "text/plain");
  ASSERT_TRUE(ok && ok->status == 201) << (ok ? ok->body : "no answer");
}

// Issue 12: the build queue was unbounded. One build running (held), one waiting:
// the next is 429 with Retry-After, and nothing is registered for it.
TEST(HostileBuildTest, FullBuildQueueIs429) {
  ServerOptions options = Options("hostile_build_queue");
  options.service.limits.max_builds = 1;
  options.service.limits.max_queued_builds = 1;
  std::atomic<bool> hold{true};
  std::atomic<int> started{0};
  options.service.before_build = [&](const std::string&) {
    ++started;
    while (hold.load()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  };
  auto t = TestServer::Start(options, /*start_default=*/false);
  ASSERT_NE(t, nullptr);
  Upload(*t, "qa");
  auto first = t->Client()->Post("/v1/graphs", R"({"name":"q1","params":{"image_size":64}})", "application/json");
  ASSERT_TRUE(first && first->status == 202);
  for (int i = 0; i < 400 && started.load() == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ(started.load(), 1);
  auto second = t->Client()->Post("/v1/graphs", R"({"name":"q2","params":{"image_size":64}})", "application/json");
  ASSERT_TRUE(second && second->status == 202);
  auto third = t->Client()->Post("/v1/graphs", R"({"name":"q3","params":{"image_size":64}})", "application/json");
  const std::string m = ExpectError(third, 429, "too_many_requests");
  EXPECT_NE(m.find("--max-queued-builds"), std::string::npos) << m;
  EXPECT_TRUE(third->has_header("Retry-After"));
  EXPECT_FALSE(t->server().service().graphs().Find("q3"));
  hold = false;
  for (const char* name : {"q1", "q2"}) {
    auto done = t->server().service().WaitForGraph(name, 120);
    ASSERT_TRUE(done.ok()) << done.error().message;
    EXPECT_EQ(done->status, api::GraphStatus::kReady) << name << ": " << done->error;
  }
}

// Issue 12: no per-build deadline. A build that needs far more than a second
// (dense distances over 3 x 60 s clips) with --build-deadline-s 1 is cancelled
// and recorded failed within a few seconds, and the server keeps building.
TEST(HostileBuildTest, BuildPastItsDeadlineIsCancelled) {
  ServerOptions options = Options("hostile_build_deadline");
  options.service.limits.build_deadline_s = 1;
  auto t = TestServer::Start(options, /*start_default=*/false);
  ASSERT_NE(t, nullptr);
  for (const char* name : {"da", "db", "dc"}) Upload(*t, name, 60);
  const auto t0 = Clock::now();
  auto b = t->Client()->Post("/v1/graphs", R"({"name":"slow","params":{"fps":60,"image_size":64}})", "application/json");
  ASSERT_TRUE(b && b->status == 202) << (b ? b->body : "no answer");
  auto done = t->server().service().WaitForGraph("slow", 120);
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  ASSERT_TRUE(done.ok()) << done.error().message;
  EXPECT_EQ(done->status, api::GraphStatus::kFailed);
  EXPECT_NE(done->error.find("build deadline of 1 s passed"), std::string::npos) << done->error;
  EXPECT_LT(s, 10) << "the build ran " << s << " s past a 1 s deadline";
  // The worker is free again: a small build within the deadline succeeds.
  Upload(*t, "dd", 2);
  auto small = t->Client()->Post("/v1/graphs", R"({"name":"small","clips":["dd"],"params":{"image_size":64}})",
                                 "application/json");
  ASSERT_TRUE(small && small->status == 202);
  auto ready = t->server().service().WaitForGraph("small", 120);
  ASSERT_TRUE(ready.ok());
  EXPECT_EQ(ready->status, api::GraphStatus::kReady) << ready->error;
}

// Issue 12: every limit has a flag. --max-output-fps: a request's fps above it is
// 400; fps 0 on a graph built at a higher rate is rendered at the cap (a warning
// says so). --max-expansions-cap: a request asking for a million expansions gets
// the cap (the search stops there: the budget is reported hit).
TEST(HostileBuildTest, OutputFpsAndSearchExpansionsAreCapped) {
  ServerOptions options = Options("hostile_synth_caps");
  options.service.limits.max_output_fps = 20;
  options.service.limits.max_expansions_cap = 20;
  auto t = TestServer::Start(options, /*start_default=*/false);
  ASSERT_NE(t, nullptr);
  Upload(*t, "fa", 6);
  auto b = t->Client()->Post("/v1/graphs", R"({"name":"caps","params":{"fps":30,"image_size":64}})", "application/json");
  ASSERT_TRUE(b && b->status == 202) << (b ? b->body : "no answer");
  auto ready = t->server().service().WaitForGraph("caps", 120);
  ASSERT_TRUE(ready.ok()) << ready.error().message;
  ASSERT_EQ(ready->status, api::GraphStatus::kReady) << ready->error;
  const std::string path = R"("path":[[0,0],[150,0],[300,60]])";
  const std::string m = ExpectError(
      t->Client()->Post("/v1/graphs/caps/synthesize", "{" + path + R"(,"fps":24})", "application/json"), 400,
      "invalid_argument");
  EXPECT_NE(m.find("fps: expected 0 (the graph's) or 1..20, got 24"), std::string::npos) << m;
  auto r = t->Client()->Post("/v1/graphs/caps/synthesize", "{" + path + R"(,"max_expansions":1000000})",
                             "application/json");
  ASSERT_TRUE(r && r->status == 200) << (r ? r->body.substr(0, 300) : "no answer");
  EXPECT_EQ(r->get_header_value("X-Mograph-Fps"), "20");
  EXPECT_EQ(r->get_header_value("X-Mograph-Budget-Hit"), "true");
  EXPECT_LE(std::stoll(r->get_header_value("X-Mograph-Expanded")), 20);
  bool warned = false;
  for (size_t i = 0; i < r->get_header_value_count("X-Mograph-Warning"); ++i)
    warned = warned || r->get_header_value("X-Mograph-Warning", i).find("--max-output-fps of 20 Hz") != std::string::npos;
  EXPECT_TRUE(warned) << "no warning that fps 0 (the graph's 30 Hz) was lowered";
  EXPECT_NE(r->body.find("\nFrame Time: 0.05\n"), std::string::npos) << r->body.substr(0, 2000);
}

// Issue 12: 500 messages carried e.what() with file paths. The store's clips
// folder replaced by a file: the upload's write fails; the client gets a generic
// message, the log the details.
TEST(HostileBuildTest, InternalErrorsCarryNoPaths) {
  ServerOptions options = Options("hostile_500");
  const fs::path dir = options.service.data_dir;
  auto t = TestServer::Start(options, /*start_default=*/false);
  ASSERT_NE(t, nullptr);
  fs::remove_all(dir / "clips");
  std::ofstream(dir / "clips") << "not a folder";
  auto r = t->Client()->Post("/v1/clips?name=x", GeneratedBvh("x"), "text/plain");
  ASSERT_TRUE(r);
  EXPECT_GE(r->status, 500);
  EXPECT_NE(r->status, 503);
  EXPECT_EQ(r->body.find(dir.string()), std::string::npos) << r->body;
  EXPECT_EQ(r->body.find("clips/"), std::string::npos) << r->body;
  EXPECT_NE(r->body.find("the server log has the details"), std::string::npos) << r->body;
  EXPECT_TRUE(t->LogContains(dir.string())) << t->Log();
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// `mograph serve` with `env` and `args` for at most `seconds` (then SIGTERM): the
// exit status (124 when it was still running) and its stderr.
std::pair<int, std::string> Serve(const std::string& env, const std::string& args, int seconds) {
  const fs::path log = test::TempDir() / "hostile_serve_start.log";
  fs::remove(log);
  const std::string cmd = env + " timeout -s TERM " + std::to_string(seconds) + " " + MOGRAPH_EXE +
                          " serve --port 0 --no-default " + args + " </dev/null >/dev/null 2>" + log.string();
  const int raw = std::system(cmd.c_str());
  return {WIFEXITED(raw) ? WEXITSTATUS(raw) : -1, Slurp(log)};
}

// Secure defaults: on a non-loopback address without a token, `serve` refuses to
// start and says how to pass one; with MOGRAPH_TOKEN, --token-file or
// --allow-unauthenticated it starts. CORS: none off loopback unless asked for, `*`
// on loopback.
TEST(HostileStartTest, NonLoopbackWithoutATokenRefusesToStart) {
  const std::string data = "--data-dir " + (test::TempDir() / "hostile_start").string();
  const auto t0 = Clock::now();
  auto [status, log] = Serve("env -u MOGRAPH_TOKEN", "--host 0.0.0.0 " + data, 20);
  EXPECT_NE(status, 0) << log;
  EXPECT_NE(status, 124) << "still running after 20 s: " << log;
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 15);
  EXPECT_NE(log.find("refusing to listen on 0.0.0.0 without a token"), std::string::npos) << log;
  EXPECT_NE(log.find("MOGRAPH_TOKEN"), std::string::npos) << log;
  EXPECT_NE(log.find("--allow-unauthenticated"), std::string::npos) << log;
  EXPECT_EQ(log.find("listening on"), std::string::npos) << log;

  const fs::path token_file = test::TempDir() / "hostile_start_token";
  std::ofstream(token_file) << "t0ken\n";
  for (const auto& [env, args] : {std::pair<std::string, std::string>{"MOGRAPH_TOKEN=t0ken", ""},
                                  {"env -u MOGRAPH_TOKEN", "--token-file " + token_file.string()},
                                  {"env -u MOGRAPH_TOKEN", "--allow-unauthenticated"}}) {
    auto [st, out] = Serve(env, "--host 0.0.0.0 " + data + " " + args, 8);
    EXPECT_EQ(st, 124) << env << " " << args << ": " << out;
    EXPECT_NE(out.find("listening on http://0.0.0.0:"), std::string::npos) << env << " " << args << ": " << out;
    EXPECT_EQ(out.find("t0ken"), std::string::npos) << "the token was logged: " << out;
    // CORS `*` only on loopback unless asked for.
    EXPECT_NE(out.find(", no CORS)"), std::string::npos) << out;
  }
  auto [st, cors] = Serve("MOGRAPH_TOKEN=t0ken", "--host 0.0.0.0 " + data + " --cors https://studio.example", 8);
  EXPECT_EQ(st, 124) << cors;
  EXPECT_NE(cors.find(", CORS https://studio.example)"), std::string::npos) << cors;
  auto [st2, local] = Serve("env -u MOGRAPH_TOKEN", data, 8);
  EXPECT_EQ(st2, 124) << local;
  EXPECT_NE(local.find("listening on http://127.0.0.1:"), std::string::npos) << local;
  EXPECT_NE(local.find(", CORS *)"), std::string::npos) << local;
}

}  // namespace
}  // namespace mg::server
