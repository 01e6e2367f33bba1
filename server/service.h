// The HTTP API's behaviour without the HTTP transport: every route is a method
// taking an HttpRequest and returning an HttpResponse (status, content type, body,
// extra headers). server/http_server.cc binds these methods to cpp-httplib routes
// through one route table and adds auth, CORS, limits, logging and metrics.
//
// State: a ClipStore (<data_dir>/clips), a GraphRegistry (<data_dir>/graphs) and a
// BuildQueue of max_builds workers. Served graphs are shared_ptr<const
// MotionGraph>, so any number of request threads synthesize on one graph at once.
//
// The `default` graph (StartDefaultGraph): built from the clips in bvh_dir when set
// (in the background), else from core::GenerateLocomotionSet() (quick). A stored
// ready graph named `default` built from exactly the same input (same files and
// checksums / same generated clips) is reused instead of rebuilt; a stale one is
// replaced. A `default` graph created through the API (origin "clips") is left alone.
// With default_graph false (serve --no-default) a stored `default` built by an
// earlier serve is not served (its files stay) and the name stays taken.
#pragma once

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "api/api_error.h"
#include "api/graph_info.h"
#include "api/limits.h"
#include "api/synthesize_request_json.h"
#include "core/result.h"
#include "server/build_job.h"
#include "server/build_queue.h"
#include "server/clip_store.h"
#include "server/graph_registry.h"
#include "server/log.h"
#include "server/memory_trim.h"
#include "server/metrics.h"
#include "server/request_watchdog.h"
#include "server/session_store.h"
#include "server/store_quota.h"

namespace mg::server {

struct ServiceOptions {
  std::filesystem::path data_dir = "mograph-data";
  std::optional<std::filesystem::path> bvh_dir;  // build `default` from these *.bvh files
  bool default_graph = true;                     // StartDefaultGraph does something
  api::Limits limits;                            // every limit (api/limits.h); the HTTP layer's too
  SessionLimits sessions;                        // motion-matching sessions (server/session_store.h)
  // Build parameters a POST /v1/graphs body does not set, and those of `default`
  // (mograph serve --up sets up_axis).
  graph::BuildParams build_defaults;
  LogSink log = StderrLog;
  // Called on the build worker just before each build starts (graph id). A test
  // seam: tests hold builds here to observe the "building" state deterministically.
  std::function<void(const std::string& graph_id)> before_build;
};

struct HttpRequest {
  std::string method;
  std::vector<std::string> params;                          // path parameters ({id}), in pattern order
  std::vector<std::pair<std::string, std::string>> query;   // decoded query parameters
  std::string_view body;                                    // valid during the call
  std::optional<std::string> Query(std::string_view key) const;
};

struct HttpResponse {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
};

HttpResponse JsonResponse(int status, const api::Json& body);
HttpResponse ErrorResponse(const api::ApiError& error);

class Service {
 public:
  static Result<std::unique_ptr<Service>> Create(ServiceOptions options);
  ~Service();  // Shutdown()
  Service(const Service&) = delete;
  Service& operator=(const Service&) = delete;

  // See the file comment. wait = block until `default` is ready or failed.
  Status StartDefaultGraph(bool wait);
  // Blocks until the graph is no longer building (or timeout_s passes: kCancelled).
  Result<api::GraphInfo> WaitForGraph(std::string_view id_or_name, double timeout_s) const;
  // Cancels running builds, drops queued ones (recorded failed: "interrupted by
  // shutdown"), joins the build workers; synthesize calls in flight see cancel and end
  // with 503. Idempotent.
  void Shutdown();
  // The first step of Shutdown, callable from any thread at once when a stop is
  // requested: syntheses in flight see cancel and end with 503 within their next
  // poll, new builds and syntheses are refused. Idempotent.
  void BeginShutdown() {
    stopping_.store(true);
    synth_cv_.notify_all();
  }

  // Routes (see api/openapi.cc for the contract of each).
  HttpResponse Healthz(const HttpRequest& req);
  HttpResponse MetricsText(const HttpRequest& req);
  HttpResponse OpenApi(const HttpRequest& req);
  HttpResponse WebPage(const HttpRequest& req);  // the embedded clients/web/index.html
  HttpResponse CreateClip(const HttpRequest& req);
  HttpResponse ListClips(const HttpRequest& req);
  HttpResponse GetClip(const HttpRequest& req);
  HttpResponse GetClipBvh(const HttpRequest& req);
  HttpResponse DeleteClip(const HttpRequest& req);
  HttpResponse CreateGraph(const HttpRequest& req);
  HttpResponse ListGraphs(const HttpRequest& req);
  HttpResponse GetGraph(const HttpRequest& req);
  HttpResponse DeleteGraph(const HttpRequest& req);
  HttpResponse GetDistancePng(const HttpRequest& req);
  HttpResponse Synthesize(const HttpRequest& req);
  // Motion-matching sessions (server/session_routes.cc, server/session_store.h).
  HttpResponse CreateSession(const HttpRequest& req);
  HttpResponse StepSession(const HttpRequest& req);
  HttpResponse DeleteSession(const HttpRequest& req);
  SessionStore& sessions() { return sessions_; }

  Metrics& metrics() { return metrics_; }
  const ClipStore& clips() const { return *clips_; }
  const GraphRegistry& graphs() const { return *graphs_; }
  const ServiceOptions& options() const { return options_; }
  const LogSink& log() const { return options_.log; }

 private:
  explicit Service(ServiceOptions options);
  // Registers and queues a build; the response body of POST /v1/graphs.
  // joint_frames: the build's estimated size (GraphRegistry::Create).
  Result<std::shared_ptr<GraphEntry>> StartBuild(api::GraphInfo info, ClipLoader loader, long long joint_frames = 0);
  // Queues the build of a registered entry (false: shutting down, entry failed).
  bool QueueBuild(const std::shared_ptr<GraphEntry>& entry, ClipLoader loader);
  // Graphs whose file has an older format version: rebuilt from their stored clips.
  void RebuildOlderFormats();
  // The graph for a read / synthesize: 404 unknown, 409 building / failed.
  // False (and *error set) when the graph cannot serve.
  bool ReadyGraph(std::string_view id_or_name, GraphSnapshot* out, api::ApiError* error) const;
  // A synthesis slot (Limits::max_syntheses), waited for within the request's
  // deadline_ms behind at most max_queued_syntheses others: nullopt when taken (give it
  // back with ReleaseSynthesisSlot), else the 503 to send (busy, or shutting down).
  std::optional<HttpResponse> AcquireSynthesisSlot(int deadline_ms);
  void ReleaseSynthesisSlot();

  ServiceOptions options_;
  Metrics metrics_;
  std::unique_ptr<ClipStore> clips_;
  std::unique_ptr<GraphRegistry> graphs_;
  std::unique_ptr<BuildQueue> builds_;
  SessionStore sessions_;
  std::atomic<bool> stopping_{false};
  std::atomic<bool> shut_down_{false};
  // Synthesis slots (Limits::max_syntheses running, max_queued_syntheses waiting).
  std::mutex synth_mu_;
  std::condition_variable synth_cv_;
  int synth_running_ = 0, synth_waiting_ = 0;
  std::unique_ptr<RequestWatchdog> watchdog_;  // hard deadlines and stops of syntheses in flight
  std::mutex hidden_mu_;
  std::string hidden_default_id_;  // the stored `default` that --no-default does not serve
  // --max-stored-clips / --max-stored-graphs: a slot is taken before an upload is
  // parsed or a build registered.
  std::unique_ptr<StoreQuota> clip_quota_, graph_quota_, joint_frame_quota_;
  // Gives malloc's free pages back after syntheses, builds and deletes (memory_trim.h).
  std::unique_ptr<MemoryTrimmer> trimmer_;
};

}  // namespace mg::server
