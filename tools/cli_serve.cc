// mograph serve: the HTTP JSON service (server/http_server.h) with a `default`
// graph: built from the built-in generated walking set before serving, or, with
// --bvh DIR, from DIR's clips in the background (the API answers 409 "building"
// for it meanwhile). SIGTERM / SIGINT: stop accepting, cancel syntheses in flight
// (503), exit 0.
//
// Secure defaults: writes need a token unless the server listens on loopback only;
// on any other address `serve` refuses to start without one, unless
// --allow-unauthenticated says so. The token comes from $MOGRAPH_TOKEN,
// --token-file (first line) or --token (visible to every local user in the process
// list: the first two are preferred). CORS: `*` on loopback by default, none
// otherwise unless --cors names origins (or `*`).
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fmt/format.h>
#include <fstream>
#include <memory>
#include <optional>
#include <string>

#include "api/limits.h"
#include "core/up_axis.h"
#include "server/http_server.h"
#include "server/memory_trim.h"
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
  std::string token_file;
  bool allow_unauthenticated = false;
  std::string cors = "auto";
  double max_body_mib = 64;
  std::optional<double> max_body_mb_deprecated;  // --max-body-mb: the old name of --max-body-mib
  int max_header_kb = 64;
  api::Limits limits;
  server::SessionLimits sessions;
  bool no_default = false;
  std::string up = "auto";
  bool quiet = false;
};

bool IsLoopback(const std::string& host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

std::string ReadToken(const ServeArgs& a) {
  std::string token = a.token;
  if (!a.token_file.empty()) {
    std::ifstream in(a.token_file);
    if (!in) Fail("--token-file: cannot read " + a.token_file);
    std::getline(in, token);
    while (!token.empty() && (token.back() == '\r' || token.back() == ' ' || token.back() == '\t')) token.pop_back();
    if (token.empty()) Fail("--token-file: " + a.token_file + ": the first line is empty");
  } else if (token.empty()) {
    if (const char* env = std::getenv("MOGRAPH_TOKEN")) token = env;
  }
  return token;
}

// The "try:" line: a curl that fails loudly (--fail-with-body: exit 22 and the
// error JSON in walk.bvh instead of exit 0), with the token header when writes need
// one (never the token itself), on a graph this server has: `default`, or with
// --no-default the first ready stored graph (its path scaled to its body length);
// none when there is nothing to try yet.
std::string TryLine(const ServeArgs& a, const server::Service& service, const std::string& where, bool token) {
  std::string graph = "default";
  std::string path = "[[0,0],[400,0],[400,400]]";
  if (a.no_default) {
    graph.clear();
    for (const server::GraphSnapshot& g : service.graphs().List()) {
      if (g.info.status != api::GraphStatus::kReady) continue;
      graph = g.info.name;
      const double bl = g.info.report ? g.info.report->body_length : 0;
      if (bl > 0) {
        const std::string d = fmt::format("{:.4g}", 3 * bl);
        path = "[[0,0],[" + d + ",0],[" + d + "," + d + "]]";
      }
      break;
    }
    if (graph.empty())
      return "serve: no graph to try yet (--no-default, no ready graph in " + a.data_dir +
             "): upload clips with POST /v1/clips, then build one with POST /v1/graphs (docs/api.md)";
  }
  std::string header;
  if (token) {
    const std::string value = !a.token_file.empty() ? "$(head -n1 " + a.token_file + ")"
                              : a.token.empty()     ? "$MOGRAPH_TOKEN"
                                                    : "<token>";
    header = " -H \"Authorization: Bearer " + value + "\"";
  }
  return "serve: try: curl -sS --fail-with-body -X POST " + where + "/v1/graphs/" + graph + "/synthesize" + header +
         " -d '{\"path\":" + path + "}' -o walk.bvh";
}

void ServeMain(const ServeArgs& a) {
  // Before any thread exists, so every server thread inherits the blocked mask and
  // only the watcher thread receives SIGINT / SIGTERM.
  server::BlockShutdownSignals();
  // Also before any thread: malloc arenas bounded (server/memory_trim.h).
  server::LimitMallocArenas();

  server::ServerOptions options;
  options.host = a.host;
  options.port = a.port;
  options.token = ReadToken(a);
  const bool loopback = IsLoopback(a.host);
  if (options.token.empty() && !loopback && !a.allow_unauthenticated)
    Fail("serve: refusing to listen on " + a.host +
         " without a token: anyone who reaches it could upload, build and delete. Set MOGRAPH_TOKEN "
         "(or --token-file FILE) so that writes need 'Authorization: Bearer <token>', or pass "
         "--allow-unauthenticated if the network in front of it is trusted");
  if (a.cors == "auto") {
    options.cors_origin = loopback ? "*" : "";
  } else {
    options.cors_origin = a.cors == "none" ? "" : a.cors;
  }
  options.access_log = !a.quiet;
  options.service.data_dir = a.data_dir;
  if (!a.bvh.empty()) options.service.bvh_dir = a.bvh;
  options.service.default_graph = !a.no_default;
  options.service.limits = a.limits;
  options.service.sessions = a.sessions;
  double body_mib = a.max_body_mib;
  if (a.max_body_mb_deprecated) {
    server::StderrLog("serve: --max-body-mb is deprecated: it is MiB (2^20 bytes) and now spelled --max-body-mib");
    body_mib = *a.max_body_mb_deprecated;
  }
  options.service.limits.max_body_bytes = static_cast<size_t>(body_mib * 1024 * 1024);
  options.service.limits.max_header_bytes = static_cast<size_t>(a.max_header_kb) << 10;
  auto up = core::ParseUpAxis(a.up);
  if (!up) Fail("serve: --up: expected y, z or auto, got '" + a.up + "'");
  options.service.build_defaults.up_axis = *up;

  std::unique_ptr<server::HttpServer> http = Unwrap(server::HttpServer::Create(options));
  const int port = Unwrap(http->Bind());
  server::HttpServer* raw = http.get();
  server::ShutdownSignalWatcher watcher([raw](int sig) {
    server::StderrLog(std::string("serve: ") + (sig == SIGTERM ? "SIGTERM" : "SIGINT") +
                      ": no new connections, syntheses in flight cancelled (503) (again to exit at once)");
    raw->Stop();
  });
  // The generated set builds in moments: serve it ready. Real clips build in the background.
  Check(http->service().StartDefaultGraph(/*wait=*/a.bvh.empty()));
  const std::string url = "http://" + a.host + ":" + std::to_string(port);
  server::StderrLog("serve: listening on " + url + " (up to " + std::to_string(http->max_connections()) +
                    " connections, data in " + a.data_dir +
                    (options.token.empty() ? ", no token: writes are open" : ", writes need the token") +
                    (options.cors_origin.empty() ? ", no CORS" : ", CORS " + options.cors_origin) + ")");
  server::StderrLog(TryLine(a, http->service(), a.host + ":" + std::to_string(port), !options.token.empty()));
  Check(http->Run());
  server::StderrLog("serve: stopped");
}

}  // namespace

namespace {

// An int option in [lo, hi], its default shown in --help.
void IntOption(CLI::App* cmd, const char* flag, int* v, int lo, int hi, const char* help) {
  cmd->add_option(flag, *v, help)->check(CLI::Range(lo, hi))->capture_default_str();
}

// Where `serve` listens and who may write: host, port, store, token, CORS.
void AddListenOptions(CLI::App* cmd, ServeArgs* a) {
  cmd->add_option("--host", a->host, "Address to listen on (not loopback: needs a token or --allow-unauthenticated)")
      ->capture_default_str();
  cmd->add_option("--port", a->port, "Port (0 = any free port)")->check(CLI::Range(0, 65535))->capture_default_str();
  cmd->add_option("--data-dir", a->data_dir, "Store for clips and graphs (created if missing)")->capture_default_str();
  cmd->add_option("--bvh", a->bvh, "Build the `default` graph from this folder's *.bvh files (in the background)");
  cmd->add_option("--token", a->token,
                  "Require 'Authorization: Bearer TOKEN' for POST and DELETE (visible in the process list: prefer "
                  "$MOGRAPH_TOKEN or --token-file)");
  cmd->add_option("--token-file", a->token_file, "Read the token from the first line of this file");
  cmd->add_flag("--allow-unauthenticated", a->allow_unauthenticated,
                "Listen on a non-loopback address without a token (writes open to anyone who reaches it)");
  cmd->add_option("--cors", a->cors,
                  "Access-Control-Allow-Origin value: an origin, '*' or 'none'; auto = '*' on loopback, none elsewhere")
      ->capture_default_str();
}

// Limits of one connection and request: body and header sizes, connections, timeouts, JSON
// shape, path points, constraints.
void AddConnectionOptions(CLI::App* cmd, ServeArgs* a, api::Limits& l) {
  cmd->add_option("--max-body-mib", a->max_body_mib, "Largest request body, MiB (2^20 bytes), chunked included (413 beyond)")
      ->check(CLI::Range(0.001, 4096.0))
      ->capture_default_str();
  // The old name: the same MiB (it always was), kept working with a note.
  cmd->add_option("--max-body-mb", a->max_body_mb_deprecated, "Deprecated: the same as --max-body-mib (MiB)")
      ->check(CLI::Range(0.001, 4096.0));
  cmd->add_option("--max-header-kb", a->max_header_kb, "Largest request line + headers, KiB (431 beyond)")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  IntOption(cmd, "--max-connections", &l.max_connections, 1, 4096, "Connections served at once, one thread each");
  IntOption(cmd, "--max-queued-connections", &l.max_queued_connections, 0, 4096,
                 "Connections waiting beyond --max-connections (more get 503)");
  IntOption(cmd, "--header-timeout-s", &l.header_timeout_s, 1, 3600, "Request line + headers must arrive within (408)");
  IntOption(cmd, "--read-timeout-s", &l.read_timeout_s, 1, 3600, "Longest pause while a request is received (408)");
  IntOption(cmd, "--body-timeout-s", &l.body_timeout_s, 1, 86400, "A request body must arrive within (408)");
  IntOption(cmd, "--keep-alive-timeout-s", &l.keep_alive_timeout_s, 1, 3600, "Idle keep-alive connections closed after");
  IntOption(cmd, "--write-timeout-s", &l.write_timeout_s, 1, 3600, "Longest pause while a response is written");
  IntOption(cmd, "--json-max-depth", &l.json_max_depth, 1, 10000, "Nesting depth of a JSON body (400 beyond)");
  cmd->add_option("--json-max-elements", l.json_max_elements, "Values in a JSON body (400 beyond)")
      ->check(CLI::Range(size_t{1}, size_t{1} << 40))
      ->capture_default_str();
  cmd->add_option("--max-path-points", l.max_path_points, "Points of a synthesize path (400 beyond)")
      ->check(CLI::Range(size_t{2}, size_t{1} << 30))
      ->capture_default_str();
  cmd->add_option("--max-constraints", l.max_constraints, "Pose + location constraints per request (400 beyond)")
      ->check(CLI::Range(size_t{0}, size_t{1} << 30))
      ->capture_default_str();
}

// Limits of syntheses and motion-matching sessions.
void AddSynthesisOptions(CLI::App* cmd, ServeArgs* a, api::Limits& l) {
  cmd->add_option("--max-synth-seconds", l.max_synth_seconds, "Seconds of synthesized motion, whatever the constraints (<= 600)")
      ->check(CLI::Range(1.0, 600.0))
      ->capture_default_str();
  cmd->add_option("--max-synth-joint-frames", l.max_synth_joint_frames, "Output frames x joints of one synthesis")
      ->check(CLI::Range(1000LL, 1LL << 40))
      ->capture_default_str();
  cmd->add_option("--max-output-fps", l.max_output_fps,
                  "Largest fps of a synthesize request, Hz (<= 240; 400 beyond; fps 0 on a faster graph renders at it)")
      ->check(CLI::Range(1.0, 240.0))
      ->capture_default_str();
  cmd->add_option("--max-expansions-cap", l.max_expansions_cap,
                  "Upper limit for a request's max_expansions (search node expansions)")
      ->check(CLI::Range(1LL, 1LL << 62))
      ->capture_default_str();
  IntOption(cmd, "--deadline-cap-ms", &l.deadline_cap_ms, 1, 3600000, "Upper limit for a request's deadline_ms");
  IntOption(cmd, "--max-syntheses", &l.max_syntheses, 0, 1024, "Syntheses running at once (0 = hardware threads)");
  IntOption(cmd, "--max-queued-syntheses", &l.max_queued_syntheses, 0, 100000, "Syntheses waiting for a slot (more get 503)");
  IntOption(cmd, "--max-sessions", &a->sessions.max_sessions, 1, 100000,
                 "Live motion-matching sessions, all graphs (creates beyond get 429)");
  cmd->add_option("--session-idle-s", a->sessions.idle_timeout_s, "A session without a request this long ends")
      ->check(CLI::Range(1.0, 86400.0))
      ->capture_default_str();
  IntOption(cmd, "--max-session-frames", &a->sessions.max_frames_per_step, 1, 100000, "Frames one session step may ask for (400 beyond)");
}

// Limits of graph builds and of the store; uploaded clips' frame times.
void AddBuildAndStoreOptions(CLI::App* cmd, api::Limits& l) {
  IntOption(cmd, "--max-build-clips", &l.max_build_clips, 1, 1000000, "Clips in one build (400 beyond)");
  cmd->add_option("--max-build-frames", l.max_build_frames, "Frames of a build after resampling (400 beyond)")
      ->check(CLI::Range(1LL, 1LL << 40))
      ->capture_default_str();
  IntOption(cmd, "--max-image-size", &l.max_image_size, 0, 16384, "Largest params.image_size (400 beyond)");
  IntOption(cmd, "--max-dense-limit-frames", &l.max_dense_limit_frames, 0, 10000000, "Largest params.dense_limit_frames (400 beyond)");
  IntOption(cmd, "--max-builds", &l.max_builds, 1, 64, "Graph builds running at once (the rest queue)");
  IntOption(cmd, "--max-queued-builds", &l.max_queued_builds, 0, 100000, "Builds waiting (more get 429)");
  IntOption(cmd, "--build-deadline-s", &l.build_deadline_s, 1, 604800, "A build running longer fails");
  IntOption(cmd, "--max-stored-clips", &l.max_stored_clips, 1, 10000000, "Clips in the store (uploads beyond get 429)");
  IntOption(cmd, "--max-stored-graphs", &l.max_stored_graphs, 1, 100000,
                 "Graphs in the store, any status (builds beyond get 429)");
  cmd->add_option("--max-stored-joint-frames", l.max_stored_joint_frames,
                  "Frames x joints of the graphs held in memory (builds beyond get 429)")
      ->check(CLI::Range(1LL, 1LL << 50))
      ->capture_default_str();
  cmd->add_option("--min-frame-time-s", l.min_frame_time_s, "Smallest Frame Time of an uploaded clip (400 below)")
      ->check(CLI::Range(1e-9, 1e9))
      ->capture_default_str();
  cmd->add_option("--max-frame-time-s", l.max_frame_time_s, "Largest Frame Time of an uploaded clip (400 above)")
      ->check(CLI::Range(1e-9, 1e9))
      ->capture_default_str();
}

}  // namespace

void AddServeCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("serve", "HTTP JSON service: clips, graph builds, synthesis (see docs/api.md)");
  auto a = std::make_shared<ServeArgs>();
  api::Limits& l = a->limits;
  AddListenOptions(cmd, a.get());
  AddConnectionOptions(cmd, a.get(), l);
  AddSynthesisOptions(cmd, a.get(), l);
  AddBuildAndStoreOptions(cmd, l);
  cmd->add_flag("--no-default", a->no_default, "Do not build or serve the `default` graph");
  cmd->add_option("--up", a->up,
                  "Up axis of the clips for the `default` graph and for builds whose params do not set up_axis: y, z, "
                  "or auto (read from the animated frames)")
      ->check(CLI::IsMember({"y", "z", "auto"}))
      ->capture_default_str();
  cmd->add_flag("--quiet", a->quiet, "No access log lines");
  cmd->callback([a] {
    ServeMain(*a);
    SetExitCode(0);
  });
}

}  // namespace mg::cli
