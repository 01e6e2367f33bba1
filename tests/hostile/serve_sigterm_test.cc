// `mograph serve` as a real process stopped by a real SIGTERM (issue 12): with a
// synthesis running, a build running, idle keep-alive connections, half-sent
// headers and a stalled body open, the process exits 0 within 2 s of the signal,
// the synthesis is answered 503 within 1 s, no temp file is left in the store, and
// a restart on the same store serves every clip and every graph that was ready.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "server/http_test_support.h"
#include "test_data.h"

extern char** environ;

namespace mg::server {
namespace {

namespace fs = std::filesystem;
using api::Json;
using testing::GeneratedBvh;
using testing::JsonOf;
using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// `mograph serve --port 0 ...` with stderr to a file; the port from its
// "listening on" line.
class ServeProcess {
 public:
  ServeProcess(const fs::path& data_dir, const fs::path& log) : log_(log) {
    std::vector<std::string> args = {MOGRAPH_EXE,          "serve",   "--port",
                                     "0",                  "--data-dir", data_dir.string(),
                                     "--deadline-cap-ms",  "60000",   "--keep-alive-timeout-s",
                                     "60",                 "--header-timeout-s", "60",
                                     "--read-timeout-s",   "60",      "--body-timeout-s",
                                     "60"};
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
    if (posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
    const size_t offset = fs::exists(log) ? Slurp(log).size() : 0;
    const auto until = Clock::now() + std::chrono::seconds(120);
    const std::regex listening(R"(listening on http://127\.0\.0\.1:(\d+))");
    while (pid_ > 0 && Clock::now() < until && port_ < 0) {
      const std::string text = Slurp(log).substr(std::min(offset, Slurp(log).size()));
      std::smatch m;
      if (std::regex_search(text, m, listening)) port_ = std::stoi(m[1]);
      int st = 0;
      if (port_ < 0 && ::waitpid(pid_, &st, WNOHANG) == pid_) {
        pid_ = -1;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }
  ~ServeProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  int port() const { return port_; }
  std::unique_ptr<httplib::Client> Client() const {
    auto c = std::make_unique<httplib::Client>("127.0.0.1", port_);
    c->set_read_timeout(120, 0);
    return c;
  }
  // SIGTERM, then waits (up to 20 s) for the exit. The exit status (-1: killed
  // or still running) and the milliseconds from the signal to the exit.
  std::pair<int, double> Terminate() {
    const auto t0 = Clock::now();
    ::kill(pid_, SIGTERM);
    while (MsSince(t0) < 20000) {
      int st = 0;
      if (::waitpid(pid_, &st, WNOHANG) == pid_) {
        pid_ = -1;
        return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, MsSince(t0)};
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return {-1, MsSince(t0)};
  }

 private:
  fs::path log_;
  pid_t pid_ = -1;
  int port_ = -1;
};

// A connection held open by a "client": the request bytes sent, then nothing.
int OpenAndSend(int port, const std::string& bytes) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
      ::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(bytes.size())) {
    ::close(fd);
    return -1;
  }
  return fd;
}

std::vector<std::string> TempFilesUnder(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().filename().string().find(".tmp.") != std::string::npos) out.push_back(e.path().string());
  return out;
}

TEST(ServeSigterm, ExitsWithinTwoSecondsAndLosesNothing) {
  const fs::path root = test::TempDir() / "serve_sigterm";
  fs::remove_all(root);
  fs::create_directories(root);
  const fs::path data = root / "store", log = root / "serve.log";
  std::vector<std::string> clips;
  std::string kept;
  {
    ServeProcess p(data, log);
    ASSERT_GT(p.port(), 0) << Slurp(log);
    auto c = p.Client();
    for (const char* name : {"s_straight", "s_left", "s_right"}) {
      auto r = c->Post((std::string("/v1/clips?name=") + name).c_str(),
                       GeneratedBvh(name, name[2] == 'l' ? 30 : name[2] == 'r' ? -30 : 0), "text/plain");
      ASSERT_TRUE(r && r->status == 201) << (r ? r->body : "no answer");
      clips.push_back(JsonOf(r)["id"]);
    }
    auto b = c->Post("/v1/graphs", R"({"name":"kept","params":{"image_size":64}})", "application/json");
    ASSERT_TRUE(b && b->status == 202) << (b ? b->body : "no answer");
    kept = JsonOf(b)["id"];
    for (int i = 0; i < 1200; ++i) {
      auto g = c->Get(("/v1/graphs/" + kept).c_str());
      ASSERT_TRUE(g && g->status == 200);
      if (JsonOf(g)["status"] != "building") {
        ASSERT_EQ(JsonOf(g)["status"], "ready") << g->body;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    // A build that runs for a while: a long clip (minutes of walking).
    auto up = c->Post("/v1/clips?name=s_long", GeneratedBvh("s_long", 10, 240), "text/plain");
    ASSERT_TRUE(up && up->status == 201) << (up ? up->body : "no answer");
    clips.push_back(JsonOf(up)["id"]);
    auto slow = c->Post("/v1/graphs", R"({"name":"inflight"})", "application/json");
    ASSERT_TRUE(slow && slow->status == 202) << (slow ? slow->body : "no answer");

    // Idle keep-alive connections (one request answered, then silence), half-sent
    // headers, a stalled body.
    std::vector<int> held;
    for (int i = 0; i < 16; ++i) {
      held.push_back(OpenAndSend(p.port(), "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n"));
    }
    for (int i = 0; i < 8; ++i) held.push_back(OpenAndSend(p.port(), "GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: a"));
    held.push_back(OpenAndSend(p.port(), "POST /v1/clips?name=x HTTP/1.1\r\nHost: x\r\nContent-Length: 100000\r\n\r\nHIER"));
    for (int fd : held) ASSERT_GE(fd, 0);

    // A synthesis that runs for many seconds (a long zig-zag, a 60 s deadline).
    std::string path = "[";
    for (int i = 0; i < 400; ++i) path += std::string(i ? "," : "") + "[" + std::to_string(i * 150) + (i % 2 ? ",300]" : ",0]");
    path += "]";
    std::atomic<int> status{0};
    std::atomic<double> answered_ms{0};
    const auto t0 = Clock::now();
    std::thread client([&] {
      auto r = p.Client()->Post("/v1/graphs/default/synthesize",
                                R"({"path":)" + path + R"(,"deadline_ms":60000,"max_expansions":1000000000000})",
                                "application/json");
      answered_ms = MsSince(t0);
      status = r ? r->status : -1;
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(800));
    ASSERT_EQ(status.load(), 0) << "the synthesis finished before the signal; make it longer";
    auto during = c->Get("/v1/graphs/inflight");
    ASSERT_TRUE(during);
    EXPECT_EQ(JsonOf(during)["status"], "building") << "the build finished before the signal; make it longer";

    const double signal_ms = MsSince(t0);
    const auto [code, exit_ms] = p.Terminate();
    client.join();
    for (int fd : held) ::close(fd);
    EXPECT_EQ(code, 0) << Slurp(log);
    EXPECT_LT(exit_ms, 2000) << "exit took " << exit_ms << " ms after SIGTERM";
    EXPECT_EQ(status.load(), 503);
    EXPECT_LT(answered_ms.load() - signal_ms, 1000) << "the synthesis was answered "
                                                    << answered_ms.load() - signal_ms << " ms after SIGTERM";
    std::printf("[ measured ] SIGTERM -> exit %.0f ms, -> synthesis answered %.0f ms\n", exit_ms,
                answered_ms.load() - signal_ms);
  }
  EXPECT_TRUE(TempFilesUnder(data).empty()) << TempFilesUnder(data).front();
  for (const char* ext : {".json", ".graph"})
    EXPECT_TRUE(fs::exists(data / "graphs" / (kept + ext))) << kept << ext;

  // Restarted on the same store: every clip, the ready graph ready, the build that
  // was cut recorded failed (not lost, not served half-built).
  ServeProcess again(data, log);
  ASSERT_GT(again.port(), 0) << Slurp(log);
  auto c = again.Client();
  auto list = c->Get("/v1/clips");
  ASSERT_TRUE(list && list->status == 200);
  std::set<std::string> listed;
  const Json listed_json = JsonOf(list);
  for (const Json& j : listed_json["clips"]) listed.insert(j["id"].get<std::string>());
  for (const std::string& id : clips) EXPECT_TRUE(listed.count(id)) << "clip " << id << " lost";
  auto g = c->Get(("/v1/graphs/" + kept).c_str());
  ASSERT_TRUE(g && g->status == 200);
  EXPECT_EQ(JsonOf(g)["status"], "ready") << g->body;
  auto inflight = c->Get("/v1/graphs/inflight");
  ASSERT_TRUE(inflight && inflight->status == 200) << (inflight ? inflight->body : "no answer");
  EXPECT_EQ(JsonOf(inflight)["status"], "failed") << inflight->body;
  auto walk = c->Post(("/v1/graphs/" + kept + "/synthesize").c_str(), R"({"path":[[0,0],[300,0]]})", "application/json");
  ASSERT_TRUE(walk);
  EXPECT_EQ(walk->status, 200) << walk->body;
  const auto [code2, exit2_ms] = again.Terminate();
  EXPECT_EQ(code2, 0);
  EXPECT_LT(exit2_ms, 2000);
}

}  // namespace
}  // namespace mg::server
