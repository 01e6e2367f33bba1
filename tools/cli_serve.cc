// mograph serve: the HTTP JSON service (server/http_server.h) with a `default`
// graph: built from the built-in generated walking set before serving, or, with
// --bvh DIR, from DIR's clips in the background (the API answers 409 "building"
// for it meanwhile). SIGTERM / SIGINT: stop accepting, answer requests in flight,
// exit 0.
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>

#include "server/http_server.h"
#include "server/signal_watcher.h"
#include "tools/cli.h"
#include "tools/cli_util.h"

namespace mg::cli {
namespace {

struct ServeArgs {
  std::string host = "127.0.0.1";
  int port = 8080;
  std::string data_dir = "mograph-data";
  std::string bvh;
  std::string token;
  std::string cors = "*";
  double max_body_mb = 64;
  int threads = 0;
  int max_builds = 1;
  int deadline_cap_ms = 10000;
  bool no_default = false;
  bool quiet = false;
};

void ServeMain(const ServeArgs& a) {
  // Before any thread exists, so every server thread inherits the blocked mask and
  // only the watcher thread receives SIGINT / SIGTERM.
  server::BlockShutdownSignals();

  server::ServerOptions options;
  options.host = a.host;
  options.port = a.port;
  options.token = a.token;
  options.cors_origin = a.cors == "none" ? "" : a.cors;
  options.max_body_bytes = static_cast<size_t>(a.max_body_mb * 1024 * 1024);
  options.threads = a.threads;
  options.access_log = !a.quiet;
  options.service.data_dir = a.data_dir;
  if (!a.bvh.empty()) options.service.bvh_dir = a.bvh;
  options.service.default_graph = !a.no_default;
  options.service.max_builds = a.max_builds;
  options.service.deadline_cap_ms = a.deadline_cap_ms;

  std::unique_ptr<server::HttpServer> http = Unwrap(server::HttpServer::Create(options));
  const int port = Unwrap(http->Bind());
  server::HttpServer* raw = http.get();
  server::ShutdownSignalWatcher watcher([raw](int sig) {
    server::StderrLog(std::string("serve: ") + (sig == SIGTERM ? "SIGTERM" : "SIGINT") +
                      ": no new connections, finishing requests in flight (again to exit at once)");
    raw->Stop();
  });
  // The generated set builds in moments: serve it ready. Real clips build in the background.
  Check(http->service().StartDefaultGraph(/*wait=*/a.bvh.empty()));
  const std::string url = "http://" + a.host + ":" + std::to_string(port);
  server::StderrLog("serve: listening on " + url + " (" + std::to_string(http->threads()) + " request threads, data in " +
                    a.data_dir + (a.token.empty() ? "" : ", writes need the token") + ")");
  server::StderrLog("serve: try: curl -s -X POST " + a.host + ":" + std::to_string(port) +
                    "/v1/graphs/default/synthesize -d '{\"path\":[[0,0],[400,0],[400,400]]}' -o walk.bvh");
  Check(http->Run());
  server::StderrLog("serve: stopped");
}

}  // namespace

void AddServeCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("serve", "HTTP JSON service: clips, graph builds, synthesis (see docs/api.md)");
  auto a = std::make_shared<ServeArgs>();
  cmd->add_option("--host", a->host, "Address to listen on")->capture_default_str();
  cmd->add_option("--port", a->port, "Port (0 = any free port)")->check(CLI::Range(0, 65535))->capture_default_str();
  cmd->add_option("--data-dir", a->data_dir, "Store for clips and graphs (created if missing)")->capture_default_str();
  cmd->add_option("--bvh", a->bvh, "Build the `default` graph from this folder's *.bvh files (in the background)");
  cmd->add_option("--token", a->token, "Require 'Authorization: Bearer TOKEN' for POST and DELETE");
  cmd->add_option("--cors", a->cors, "Access-Control-Allow-Origin value ('none': no CORS headers)")->capture_default_str();
  cmd->add_option("--max-body-mb", a->max_body_mb, "Largest request body, MB (413 beyond)")
      ->check(CLI::Range(0.001, 4096.0))
      ->capture_default_str();
  cmd->add_option("--threads", a->threads, "Request worker threads (0 = max(8, 2 x cores))")
      ->check(CLI::Range(0, 1024))
      ->capture_default_str();
  cmd->add_option("--max-builds", a->max_builds, "Graph builds running at once (the rest queue)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cmd->add_option("--deadline-cap-ms", a->deadline_cap_ms, "Upper limit for a request's search deadline_ms")
      ->check(CLI::Range(1, 3600000))
      ->capture_default_str();
  cmd->add_flag("--no-default", a->no_default, "Do not build or serve the `default` graph");
  cmd->add_flag("--quiet", a->quiet, "No access log lines");
  cmd->callback([a] {
    ServeMain(*a);
    SetExitCode(0);
  });
}

}  // namespace mg::cli
