#include "server/service.h"

#include <chrono>
#include <cstdio>
#include <thread>

#include "api/clip_info.h"
#include "api/names.h"
#include "api/openapi.h"
#include "api/report_json.h"
#include "core/bvh_writer.h"
#include "core/file_io.h"
#include "core/format.h"
#include "core/locomotion_generator.h"
#include "graph/graph_builder.h"
#include "graph/graph_file.h"
#include "graph/synthesis.h"
#include "server/web_page.h"

namespace mg::server {

namespace fs = std::filesystem;
using api::Json;

namespace {

constexpr const char* kDefaultGraphName = "default";

std::string Hz(double fps) { return core::General(fps) + " Hz"; }

api::ApiError NotFound(std::string_view what, std::string_view id) {
  return api::MakeApiError(404, "not_found", std::string(what) + " '" + api::Printable(id) + "' not found");
}

// Serialises POST /v1/graphs from the store-size checks to the registration (one
// for the process: holding it across servers in one process costs nothing).
std::mutex& GraphAdmissionMutex() {
  static std::mutex mu;
  return mu;
}

// 429 store_full: the store is at its --max-stored-* size. No Retry-After: only a
// delete makes room.
HttpResponse StoreFull(const StoreQuota& quota, std::string_view what, std::string_view flag) {
  return ErrorResponse(api::MakeApiError(
      429, "store_full",
      "the store holds " + std::to_string(quota.stored()) + " " + std::string(what) + "s, its limit (" +
          std::string(flag) + " " + std::to_string(quota.capacity()) + "); delete one (DELETE /v1/" +
          std::string(what) + "s/{id}) first"));
}

// What `default` is built from, and a fingerprint of exactly that input.
struct DefaultSource {
  std::string origin;
  ClipLoader loader;
};

Result<DefaultSource> BvhDirSource(const fs::path& dir) {
  std::error_code ec;
  const fs::path canonical = fs::weakly_canonical(dir, ec);
  const fs::path shown = ec ? dir : canonical;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file() && e.path().extension() == ".bvh") files.push_back(e.path());
  if (ec) return MakeError(ErrorCode::kNotFound, "--bvh: cannot list " + dir.string() + ": " + ec.message());
  if (files.empty()) return MakeError(ErrorCode::kNotFound, "--bvh: no *.bvh files in " + dir.string());
  std::sort(files.begin(), files.end());
  // Fingerprint: names and contents of every file (what LoadClips will read).
  uint64_t h = graph::Fnv1a64("");
  for (const fs::path& f : files) {
    auto bytes = core::ReadFileToString(f);
    if (!bytes.ok()) return bytes.error();
    h = graph::Fnv1a64(f.filename().string() + '\n' + core::Hex64(graph::Fnv1a64(bytes.value())) + '\n', h);
  }
  DefaultSource src;
  src.origin = "bvh:" + shown.string() + ":" + core::Hex64(h);
  src.loader = [dir](const std::atomic<bool>*) -> Result<LoadedClips> {
    LoadedClips out;
    auto clips = graph::LoadClips({dir}, &out.sources);
    if (!clips.ok()) return clips.error();
    out.clips = std::move(clips.value());
    return out;
  };
  return src;
}

DefaultSource GeneratedSource() {
  auto clips = std::make_shared<const std::vector<core::Motion>>(core::GenerateLocomotionSet());
  auto sources = std::make_shared<std::vector<graph::ClipSource>>();
  uint64_t h = graph::Fnv1a64("");
  for (const core::Motion& m : *clips) {
    const std::string text = core::FormatBvh(m);
    graph::ClipSource s;
    s.name = m.name();
    s.path = "generated:" + m.name();
    s.source_checksum = graph::Fnv1a64(text);
    s.source_fps = m.fps();
    h = graph::Fnv1a64(m.name() + '\n' + core::Hex64(s.source_checksum) + '\n', h);
    sources->push_back(std::move(s));
  }
  DefaultSource src;
  src.origin = "generated:" + core::Hex64(h);
  src.loader = [clips, sources](const std::atomic<bool>*) -> Result<LoadedClips> {
    return LoadedClips{*clips, *sources};
  };
  return src;
}

// Loads stored clips for a build (on the build worker).
ClipLoader StoredClipLoader(const ClipStore* store, std::vector<api::ClipInfo> chosen) {
  return [store, chosen](const std::atomic<bool>* cancel) -> Result<LoadedClips> {
    LoadedClips out;
    for (const api::ClipInfo& c : chosen) {
      if (cancel && cancel->load()) return MakeError(ErrorCode::kCancelled, "cancelled");
      auto motion = store->LoadMotion(c.id);
      if (!motion.ok()) return MakeError(motion.error().code, "clip " + c.id + ": " + motion.error().message);
      graph::ClipSource src;
      src.name = c.name;
      src.path = "clips/" + c.id;
      src.source_checksum = c.checksum;
      src.source_fps = motion->fps();
      out.clips.push_back(std::move(motion.value()));
      out.sources.push_back(std::move(src));
    }
    return out;
  };
}

}  // namespace

std::optional<std::string> HttpRequest::Query(std::string_view key) const {
  for (const auto& [k, v] : query)
    if (k == key) return v;
  return std::nullopt;
}

HttpResponse JsonResponse(int status, const Json& body) {
  HttpResponse r;
  r.status = status;
  r.body = api::DumpJson(body);
  return r;
}

HttpResponse ErrorResponse(const api::ApiError& error) {
  HttpResponse r;
  r.status = error.status;
  r.body = api::ErrorEnvelope(error);
  return r;
}

Service::Service(ServiceOptions options) : options_(std::move(options)), sessions_(options_.sessions) {
  if (!options_.log) options_.log = StderrLog;
}

Result<std::unique_ptr<Service>> Service::Create(ServiceOptions options) {
  std::unique_ptr<Service> s(new Service(std::move(options)));
  auto clips = ClipStore::Open(s->options_.data_dir / "clips", s->options_.log);
  if (!clips.ok()) return clips.error();
  s->clips_ = std::move(clips.value());
  auto graphs = GraphRegistry::Open(s->options_.data_dir / "graphs", s->options_.log);
  if (!graphs.ok()) return graphs.error();
  s->graphs_ = std::move(graphs.value());
  s->builds_ = std::make_unique<BuildQueue>(std::max(1, s->options_.limits.max_builds));
  s->watchdog_ = std::make_unique<RequestWatchdog>(&s->stopping_);
  s->trimmer_ = std::make_unique<MemoryTrimmer>();
  const api::Limits& lim = s->options_.limits;
  ClipStore* clip_store = s->clips_.get();
  GraphRegistry* registry = s->graphs_.get();
  s->clip_quota_ = std::make_unique<StoreQuota>(lim.max_stored_clips,
                                                [clip_store] { return static_cast<long long>(clip_store->size()); });
  s->graph_quota_ = std::make_unique<StoreQuota>(lim.max_stored_graphs,
                                                 [registry] { return static_cast<long long>(registry->size()); });
  s->joint_frame_quota_ = std::make_unique<StoreQuota>(lim.max_stored_joint_frames,
                                                       [registry] { return registry->StoredJointFrames(); });
  s->RebuildOlderFormats();
  const auto counts = s->graphs_->counts();
  s->options_.log("store: " + s->options_.data_dir.string() + ": " + std::to_string(s->clips_->size()) + " clips, " +
                  std::to_string(counts.ready) + " ready graphs, " + std::to_string(counts.failed) + " failed");
  return s;
}

Service::~Service() { Shutdown(); }

void Service::Shutdown() {
  if (shut_down_.exchange(true)) return;
  BeginShutdown();
  std::vector<std::shared_ptr<GraphEntry>> building;
  for (const GraphSnapshot& g : graphs_->List()) {
    if (g.info.status != api::GraphStatus::kBuilding) continue;
    if (auto e = graphs_->Find(g.info.id)) {
      e->cancel.store(true);
      building.push_back(std::move(e));
    }
  }
  builds_->Shutdown();  // running builds see cancel and record "cancelled"
  for (const auto& e : building)
    if (GraphRegistry::Snapshot(*e).info.status == api::GraphStatus::kBuilding)
      graphs_->Fail(*e, "interrupted by shutdown");
}

void Service::RebuildOlderFormats() {
  for (const GraphSnapshot& g : graphs_->List()) {
    auto e = graphs_->Find(g.info.id);
    if (!e || g.info.status != api::GraphStatus::kFailed) continue;
    {
      std::lock_guard<std::mutex> lock(e->mu);
      if (!e->older_format) continue;
    }
    if (g.info.origin != "clips") continue;  // `default` is rebuilt by StartDefaultGraph
    std::vector<api::ClipInfo> chosen;
    std::string missing;
    for (const std::string& id : g.info.clips) {
      if (auto c = clips_->Get(id)) {
        chosen.push_back(std::move(*c));
      } else {
        missing += (missing.empty() ? "" : ", ") + id;
      }
    }
    if (!missing.empty() || chosen.empty()) {
      std::lock_guard<std::mutex> lock(e->mu);
      e->info.error += " (its clips " + (missing.empty() ? std::string("are unknown") : missing + " are no longer stored") +
                       ": upload them again first)";
      continue;
    }
    Status st = graphs_->Requeue(*e);
    if (!st.ok()) {
      options_.log("store: cannot rebuild graph " + g.info.id + ": " + st.error().message);
      continue;
    }
    options_.log("store: graph " + g.info.id + " ('" + g.info.name +
                 "') has a graph file of an older format version: rebuilding it from its " +
                 std::to_string(chosen.size()) + " stored clips");
    QueueBuild(e, StoredClipLoader(clips_.get(), std::move(chosen)));
  }
}

Result<std::shared_ptr<GraphEntry>> Service::StartBuild(api::GraphInfo info, ClipLoader loader,
                                                         long long joint_frames) {
  if (stopping_.load()) return MakeError(ErrorCode::kCancelled, "the server is shutting down");
  auto entry = graphs_->Create(std::move(info), joint_frames);
  if (!entry.ok()) return entry.error();
  std::shared_ptr<GraphEntry> e = entry.value();
  if (!QueueBuild(e, std::move(loader))) return MakeError(ErrorCode::kCancelled, "the server is shutting down");
  return e;
}

bool Service::QueueBuild(const std::shared_ptr<GraphEntry>& e, ClipLoader loader) {
  GraphRegistry* registry = graphs_.get();
  const LogSink log = options_.log;
  const auto hook = options_.before_build;
  const int deadline_s = std::max(1, options_.limits.build_deadline_s);
  MemoryTrimmer* trimmer = trimmer_.get();
  const bool queued = builds_->Submit([registry, e, loader = std::move(loader), log, hook, deadline_s, trimmer] {
    if (hook) hook(e->id);
    // The build's deadline: a watcher cancels it when it runs longer.
    std::mutex mu;
    std::condition_variable cv;
    bool done = false;
    std::thread watcher([&] {
      std::unique_lock<std::mutex> lock(mu);
      if (!cv.wait_for(lock, std::chrono::seconds(deadline_s), [&] { return done; })) {
        // Failed with the reason first, so no client sees a bare "cancelled".
        const std::string m = "build deadline of " + std::to_string(deadline_s) + " s passed (--build-deadline-s)";
        log("build '" + e->name + "' (" + e->id + "): failed: " + m);
        registry->Fail(*e, m);
        e->cancel.store(true);
      }
    });
    RunBuildJob(*registry, e, loader, log);
    {
      std::lock_guard<std::mutex> lock(mu);
      done = true;
    }
    cv.notify_all();
    watcher.join();
    trimmer->NoteRelease();  // the build's working memory
  });
  if (!queued) graphs_->Fail(*e, "interrupted by shutdown");
  return queued;
}

Status Service::StartDefaultGraph(bool wait) {
  if (!options_.default_graph) {
    // --no-default: a `default` an earlier `serve` built (origin generated: / bvh:)
    // is not served; its files stay for a later `serve` without the flag. One
    // created through the API is the user's own graph and stays served.
    auto existing = graphs_->Find(kDefaultGraphName);
    if (!existing) return Status::Ok();
    const GraphSnapshot snap = GraphRegistry::Snapshot(*existing);
    if (snap.info.origin.rfind("generated:", 0) != 0 && snap.info.origin.rfind("bvh:", 0) != 0) return Status::Ok();
    auto hidden = graphs_->Unload(snap.info.id);
    if (!hidden.ok()) return hidden.error();
    {
      std::lock_guard<std::mutex> lock(hidden_mu_);
      hidden_default_id_ = snap.info.id;
    }
    options_.log("default: --no-default: not serving stored graph " + snap.info.id + " ('default', built by an earlier "
                 "serve; its files stay in the store)");
    return Status::Ok();
  }
  DefaultSource source;
  if (options_.bvh_dir) {
    auto src = BvhDirSource(*options_.bvh_dir);
    if (!src.ok()) return src.error();
    source = std::move(src.value());
  } else {
    source = GeneratedSource();
  }
  if (auto existing = graphs_->Find(kDefaultGraphName)) {
    const GraphSnapshot snap = GraphRegistry::Snapshot(*existing);
    if (snap.info.origin == source.origin && snap.info.status == api::GraphStatus::kReady &&
        snap.info.params.up_axis == options_.build_defaults.up_axis) {
      options_.log("default: serving stored graph " + snap.info.id + " (same input: " + source.origin + ")");
      return Status::Ok();
    }
    if (snap.info.origin.rfind("generated:", 0) != 0 && snap.info.origin.rfind("bvh:", 0) != 0) {
      options_.log("default: keeping graph " + snap.info.id + " named 'default' created through the API");
      return Status::Ok();
    }
    options_.log("default: replacing stored graph " + snap.info.id + " (" + api::GraphStatusName(snap.info.status) +
                 ", built from other input)");
    auto removed = graphs_->Remove(snap.info.id);
    if (!removed.ok()) return removed.error();
  }
  api::GraphInfo info;
  info.name = kDefaultGraphName;
  info.origin = source.origin;
  info.params = options_.build_defaults;
  auto entry = StartBuild(std::move(info), std::move(source.loader));
  if (!entry.ok()) return entry.error();
  options_.log("default: building graph " + entry.value()->id + " from " + source.origin);
  if (!wait) return Status::Ok();
  auto done = WaitForGraph(entry.value()->id, 1e9);
  if (!done.ok()) return done.error();
  if (done->status != api::GraphStatus::kReady)
    return MakeError(ErrorCode::kFailedPrecondition, "default graph failed to build: " + done->error);
  return Status::Ok();
}

Result<api::GraphInfo> Service::WaitForGraph(std::string_view id_or_name, double timeout_s) const {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(std::min(timeout_s, 1e7));
  for (;;) {
    auto e = graphs_->Find(id_or_name);
    if (!e) return MakeError(ErrorCode::kNotFound, "graph '" + api::Printable(id_or_name) + "' not found");
    api::GraphInfo info = GraphRegistry::Snapshot(*e).info;
    if (info.status != api::GraphStatus::kBuilding) return info;
    if (std::chrono::steady_clock::now() > deadline)
      return MakeError(ErrorCode::kCancelled, "graph '" + info.name + "' still building after the wait");
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

bool Service::ReadyGraph(std::string_view id_or_name, GraphSnapshot* out, api::ApiError* error) const {
  auto e = graphs_->Find(id_or_name);
  if (!e) {
    *error = NotFound("graph", id_or_name);
    return false;
  }
  *out = GraphRegistry::Snapshot(*e);
  const api::GraphInfo& info = out->info;
  if (info.status == api::GraphStatus::kBuilding) {
    *error = api::MakeApiError(409, "building",
                               "graph '" + info.name + "' is still building (" +
                                   (info.stage.empty() ? std::string("queued") : info.stage) + ", " +
                                   core::Percent(info.progress) + "); poll GET /v1/graphs/" + info.id);
    return false;
  }
  if (info.status == api::GraphStatus::kFailed || !out->serving) {
    *error = api::MakeApiError(409, "failed_precondition",
                               "graph '" + info.name + "' failed to build: " + info.error);
    return false;
  }
  return true;
}

// ---- routes -----------------------------------------------------------------

HttpResponse Service::Healthz(const HttpRequest&) { return JsonResponse(200, {{"status", "ok"}}); }

HttpResponse Service::MetricsText(const HttpRequest&) {
  const auto counts = graphs_->counts();
  std::vector<Gauge> gauges = {
      {"mograph_builds_running", "Graph builds running now.", "", static_cast<double>(builds_->running())},
      {"mograph_builds_queued", "Graph builds waiting for a build worker.", "", static_cast<double>(builds_->queued())},
      {"mograph_graphs_stored", "Graphs known to the server, by status.", "status=\"building\"",
       static_cast<double>(counts.building)},
      {"mograph_graphs_stored", "Graphs known to the server, by status.", "status=\"ready\"",
       static_cast<double>(counts.ready)},
      {"mograph_graphs_stored", "Graphs known to the server, by status.", "status=\"failed\"",
       static_cast<double>(counts.failed)},
      {"mograph_clips_stored", "Clips in the store.", "", static_cast<double>(clips_->size())},
  };
  // Memory (server/memory_trim.h): a leak grows the heap in use; memory malloc keeps
  // unused grows only the resident set.
  const MemoryStats mem = ReadMemoryStats();
  if (mem.resident_bytes >= 0)
    gauges.push_back({"mograph_process_resident_bytes", "Resident set of the server process.", "", mem.resident_bytes});
  if (mem.heap_in_use_bytes >= 0) {
    gauges.push_back({"mograph_heap_in_use_bytes", "Bytes malloc has handed out and not got back.", "",
                      mem.heap_in_use_bytes});
    gauges.push_back({"mograph_heap_free_bytes", "Free bytes inside malloc's arenas (resident or given back).", "",
                      mem.heap_free_bytes});
  }
  gauges.push_back({"mograph_malloc_trims", "Times free heap pages were given back to the system.", "",
                    static_cast<double>(trimmer_->trims())});
  HttpResponse r;
  r.content_type = "text/plain; version=0.0.4; charset=utf-8";
  r.body = metrics_.Render(gauges);
  return r;
}

HttpResponse Service::OpenApi(const HttpRequest&) {
  // The document, plus this server's limits (api/limits.h) with their values,
  // flags and statuses.
  Json doc = api::OpenApiDocument();
  Json limits = Json::array();
  for (const api::LimitInfo& l : api::DescribeLimits(options_.limits))
    limits.push_back({{"name", l.name}, {"flag", l.flag}, {"value", l.value}, {"status", l.status}, {"description", l.what}});
  doc["info"]["x-mograph-limits"] = std::move(limits);
  HttpResponse r;
  r.body = api::DumpJson(doc, 2);
  return r;
}

HttpResponse Service::WebPage(const HttpRequest&) {
  HttpResponse r;
  r.content_type = "text/html; charset=utf-8";
  r.body = std::string(WebPageHtml());
  // The page is part of the binary: a new build may change it, so browsers revalidate.
  r.headers.emplace_back("Cache-Control", "no-cache");
  return r;
}

HttpResponse Service::CreateClip(const HttpRequest& req) {
  const std::string name = req.Query("name").value_or("");
  if (req.body.empty())
    return ErrorResponse(api::MakeApiError(400, "invalid_argument", "body: expected BVH text, got an empty body"));
  std::optional<Result<api::ClipInfo>> added;
  {
    const StoreQuota::Slot slot = clip_quota_->TryTake();  // held until the clip is stored
    if (!slot) return StoreFull(*clip_quota_, "clip", "--max-stored-clips");
    added.emplace(clips_->Add(name, req.body, ClipStore::UploadLimits{options_.limits.min_frame_time_s,
                                                                      options_.limits.max_frame_time_s}));
  }  // given back as soon as the clip counts in the store
  Result<api::ClipInfo>& info = *added;
  if (!info.ok()) return ErrorResponse(api::ToApiError(info.error()));
  HttpResponse r = JsonResponse(201, api::ClipInfoToJson(info.value()));
  r.headers.emplace_back("Location", "/v1/clips/" + info->id);
  options_.log("store: clip " + info->id + " ('" + info->name + "') stored: " + std::to_string(info->frames) +
               " frames, " + std::to_string(info->hygiene.size()) + " hygiene findings");
  return r;
}

HttpResponse Service::ListClips(const HttpRequest&) {
  Json list = Json::array();
  for (const api::ClipInfo& c : clips_->List()) list.push_back(api::ClipInfoToJson(c));
  return JsonResponse(200, {{"clips", std::move(list)}});
}

HttpResponse Service::GetClip(const HttpRequest& req) {
  const auto info = clips_->Resolve(req.params.at(0));
  if (!info) return ErrorResponse(NotFound("clip", req.params.at(0)));
  return JsonResponse(200, api::ClipInfoToJson(*info));
}

HttpResponse Service::GetClipBvh(const HttpRequest& req) {
  const auto info = clips_->Resolve(req.params.at(0));
  if (!info) return ErrorResponse(NotFound("clip", req.params.at(0)));
  auto text = clips_->ReadBvh(info->id);
  if (!text.ok()) return ErrorResponse(api::ToApiError(text.error()));
  HttpResponse r;
  r.content_type = "text/plain; charset=utf-8";
  r.body = std::move(text.value());
  r.headers.emplace_back("Content-Disposition", "attachment; filename=\"" + info->name + ".bvh\"");
  return r;
}

HttpResponse Service::DeleteClip(const HttpRequest& req) {
  const auto info = clips_->Resolve(req.params.at(0));
  if (!info) return ErrorResponse(NotFound("clip", req.params.at(0)));
  Status st = clips_->Remove(info->id);
  if (!st.ok()) return ErrorResponse(api::ToApiError(st.error()));
  options_.log("store: clip " + info->id + " ('" + info->name + "') deleted");
  trimmer_->NoteRelease();
  return JsonResponse(200, {{"id", info->id}, {"name", info->name}, {"deleted", true}});
}

HttpResponse Service::CreateGraph(const HttpRequest& req) {
  // The body first (bounded by the JSON limits): a malformed one is told so even
  // when the store is full.
  auto parsed = api::ParseGraphCreateRequest(req.body, options_.limits, options_.build_defaults);
  if (!parsed.ok()) return ErrorResponse(api::ToApiError(parsed.error()));
  // Admission and registration one request at a time (both are quick: metadata and
  // one small file), so a slot is given back only once its graph counts in the
  // store and concurrent builds are never refused while there is room.
  std::lock_guard<std::mutex> admission(GraphAdmissionMutex());
  const StoreQuota::Slot slot = graph_quota_->TryTake();  // held until the graph is registered
  if (!slot) return StoreFull(*graph_quota_, "graph", "--max-stored-graphs");
  if (parsed->name && *parsed->name == kDefaultGraphName) {
    std::lock_guard<std::mutex> lock(hidden_mu_);
    if (!hidden_default_id_.empty())
      return ErrorResponse(api::MakeApiError(
          409, "failed_precondition",
          "name: 'default' is taken by the stored graph " + hidden_default_id_ +
              ", which this server does not serve (--no-default); pick another name"));
  }
  std::vector<api::ClipInfo> chosen;
  if (parsed->clips) {
    for (size_t i = 0; i < parsed->clips->size(); ++i) {
      const std::string& ref = (*parsed->clips)[i];
      auto info = clips_->Resolve(ref);
      if (!info)
        return ErrorResponse(api::MakeApiError(
            404, "not_found", "clips[" + std::to_string(i) + "]: unknown clip '" + api::Printable(ref) + "'"));
      chosen.push_back(std::move(*info));
    }
  } else {
    chosen = clips_->List();
    if (chosen.empty())
      return ErrorResponse(api::MakeApiError(409, "failed_precondition",
                                             "clips: the store has no clips; upload some with POST /v1/clips first"));
  }
  // Limits known before queueing: the same clip twice (by id and by name), the
  // frames after resampling to params.fps (from the stored clips' metadata), the
  // build queue's length.
  const api::Limits& lim = options_.limits;
  if (chosen.size() > static_cast<size_t>(lim.max_build_clips))
    return ErrorResponse(api::MakeApiError(400, "invalid_argument",
                                           "clips: the build would use " + std::to_string(chosen.size()) +
                                               " clips, more than the limit of " + std::to_string(lim.max_build_clips) +
                                               " (--max-build-clips); list the clips to use"));
  double frames = 0, joint_frames = 0;
  for (size_t i = 0; i < chosen.size(); ++i) {
    for (size_t k = 0; k < i; ++k)
      if (chosen[k].id == chosen[i].id)
        return ErrorResponse(api::MakeApiError(400, "invalid_argument",
                                               "clips[" + std::to_string(i) + "]: clip " + chosen[i].id + " ('" +
                                                   chosen[i].name + "') is listed twice (also clips[" +
                                                   std::to_string(k) + "])"));
    // params.mirror adds a mirrored copy of every piece: twice the frames.
    const double copies = parsed->params.mirror ? 2 : 1;
    frames += copies * (chosen[i].duration_s * parsed->params.fps + 1);
    joint_frames += copies * (chosen[i].duration_s * parsed->params.fps + 1) * chosen[i].joints;
  }
  if (frames > static_cast<double>(lim.max_build_frames))
    return ErrorResponse(api::MakeApiError(
        400, "invalid_argument",
        "clips: " + std::to_string(static_cast<long long>(frames)) + " frames at params.fps " +
            api::Printable(std::to_string(parsed->params.fps)) + " is more than the limit of " +
            std::to_string(lim.max_build_frames) + " frames (--max-build-frames)"));
  // The memory the stored graphs take (held until the graph is registered with
  // this estimate).
  const long long weight = static_cast<long long>(std::min(joint_frames, 1e18));
  const StoreQuota::Slot memory_slot = joint_frame_quota_->TryTake(weight);
  if (!memory_slot)
    return ErrorResponse(api::MakeApiError(
        429, "store_full",
        "the stored graphs hold " + std::to_string(joint_frame_quota_->stored()) +
            " joint-frames (frames x joints) and this build would add about " + std::to_string(weight) +
            ", over the limit (--max-stored-joint-frames " + std::to_string(joint_frame_quota_->capacity()) +
            "); delete a graph (DELETE /v1/graphs/{id}) first, or build from fewer clips"));
  if (builds_->queued() >= lim.max_queued_builds) {
    HttpResponse busy = ErrorResponse(api::MakeApiError(
        429, "too_many_requests",
        std::to_string(builds_->queued()) + " builds are waiting already (--max-queued-builds " +
            std::to_string(lim.max_queued_builds) + "); retry when one has finished"));
    busy.headers.emplace_back("Retry-After", "30");
    return busy;
  }
  api::GraphInfo info;
  if (parsed->name) info.name = *parsed->name;
  info.origin = "clips";
  info.params = parsed->params;
  for (const auto& c : chosen) info.clips.push_back(c.id);
  const ClipStore* store = clips_.get();
  ClipLoader loader = StoredClipLoader(store, chosen);
  auto entry = StartBuild(std::move(info), std::move(loader), weight);
  if (!entry.ok()) return ErrorResponse(api::ToApiError(entry.error()));
  const std::shared_ptr<GraphEntry>& e = entry.value();
  options_.log("build '" + e->name + "' (" + e->id + "): queued, " + std::to_string(chosen.size()) + " clips");
  HttpResponse r = JsonResponse(202, {{"id", e->id}, {"name", e->name}, {"status", "building"}});
  r.headers.emplace_back("Location", "/v1/graphs/" + e->id);
  return r;
}

HttpResponse Service::ListGraphs(const HttpRequest& req) {
  // ?view=summary (default): small records; ?view=full: what GET /v1/graphs/{id} gives.
  const std::string view = req.Query("view").value_or("summary");
  if (view != "summary" && view != "full")
    return ErrorResponse(api::MakeApiError(400, "invalid_argument",
                                           "view: expected summary or full, got '" + api::Printable(view) + "'"));
  Json list = Json::array();
  for (const GraphSnapshot& g : graphs_->List())
    list.push_back(view == "full" ? api::GraphInfoToJson(g.info) : api::GraphSummaryToJson(g.info));
  return JsonResponse(200, {{"graphs", std::move(list)}});
}

HttpResponse Service::GetGraph(const HttpRequest& req) {
  auto e = graphs_->Find(req.params.at(0));
  if (!e) return ErrorResponse(NotFound("graph", req.params.at(0)));
  return JsonResponse(200, api::GraphInfoToJson(GraphRegistry::Snapshot(*e).info));
}

HttpResponse Service::DeleteGraph(const HttpRequest& req) {
  auto removed = graphs_->Remove(req.params.at(0));
  if (!removed.ok()) return ErrorResponse(api::ToApiError(removed.error()));
  const bool was_building = removed->info.status == api::GraphStatus::kBuilding;
  sessions_.RemoveGraph(removed->info.id);  // its sessions hold the graph too
  trimmer_->NoteRelease();  // the graph, once no synthesis holds it
  options_.log("store: graph " + removed->info.id + " ('" + removed->info.name + "') deleted" +
               (was_building ? " (build cancelled)" : ""));
  return JsonResponse(200, {{"id", removed->info.id},
                            {"name", removed->info.name},
                            {"deleted", true},
                            {"cancelled", was_building}});
}

HttpResponse Service::GetDistancePng(const HttpRequest& req) {
  GraphSnapshot g;
  api::ApiError error;
  if (!ReadyGraph(req.params.at(0), &g, &error)) return ErrorResponse(error);
  if (!g.png || g.png->empty())
    return ErrorResponse(api::MakeApiError(404, "not_found", "graph '" + g.info.name + "' has no distance picture"));
  HttpResponse r;
  r.content_type = "image/png";
  r.body = *g.png;
  return r;
}

std::optional<HttpResponse> Service::AcquireSynthesisSlot(int deadline_ms) {
  const api::Limits& lim = options_.limits;
  const int slots = lim.max_syntheses > 0 ? lim.max_syntheses
                                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::unique_lock<std::mutex> lock(synth_mu_);
  if (synth_running_ >= slots) {
    if (synth_waiting_ >= lim.max_queued_syntheses) {
      HttpResponse busy = ErrorResponse(api::MakeApiError(
          503, "unavailable",
          std::to_string(synth_running_) + " syntheses are running and " + std::to_string(synth_waiting_) +
              " waiting (--max-syntheses, --max-queued-syntheses); retry shortly"));
      busy.headers.emplace_back("Retry-After", "1");
      return busy;
    }
    ++synth_waiting_;
    const bool got = synth_cv_.wait_for(lock, std::chrono::milliseconds(deadline_ms), [&] {
      return synth_running_ < slots || stopping_.load();
    });
    --synth_waiting_;
    if (stopping_.load())
      return ErrorResponse(api::MakeApiError(503, "cancelled", "synthesis cancelled: the server is shutting down"));
    if (!got) {
      HttpResponse busy = ErrorResponse(api::MakeApiError(
          503, "unavailable",
          "no synthesis slot became free within the request's deadline of " + std::to_string(deadline_ms) +
              " ms (--max-syntheses " + std::to_string(slots) + "); retry shortly"));
      busy.headers.emplace_back("Retry-After", "1");
      return busy;
    }
  }
  ++synth_running_;
  return std::nullopt;
}

void Service::ReleaseSynthesisSlot() {
  {
    std::lock_guard<std::mutex> lock(synth_mu_);
    --synth_running_;
  }
  synth_cv_.notify_one();
  trimmer_->NoteRelease();  // the synthesis's tables
}

HttpResponse Service::Synthesize(const HttpRequest& req) {
  const api::Limits& lim = options_.limits;
  api::SynthesizeLimits limits;
  limits.deadline_cap_ms = lim.deadline_cap_ms;
  limits.max_expansions_cap = lim.max_expansions_cap;
  limits.max_fps = lim.max_output_fps;
  limits.max_path_points = lim.max_path_points;
  limits.max_constraints = lim.max_constraints;
  limits.json = api::JsonShapeLimits{lim.json_max_depth, lim.json_max_elements};
  auto call = api::ParseSynthesizeRequest(req.body, limits);
  if (!call.ok()) return ErrorResponse(api::ToApiError(call.error()));
  GraphSnapshot g;
  api::ApiError error;
  if (!ReadyGraph(req.params.at(0), &g, &error)) return ErrorResponse(error);
  if (stopping_.load())
    return ErrorResponse(api::MakeApiError(503, "cancelled", "synthesis cancelled: the server is shutting down"));
  // fps 0 is the graph's own rate; above --max-output-fps it is rendered at the cap.
  const double graph_fps = 1.0 / g.serving->graph().database().frame_time;
  const bool fps_lowered = call->request.fps == 0 && graph_fps > lim.max_output_fps + 1e-9;
  if (fps_lowered) call->request.fps = lim.max_output_fps;
  if (auto refused = AcquireSynthesisSlot(call->request.deadline_ms)) return std::move(*refused);
  struct SlotRelease {
    Service* s;
    ~SlotRelease() { s->ReleaseSynthesisSlot(); }
  } release{this};
  graph::SynthesisOptions so;
  so.max_seconds = lim.max_synth_seconds;
  so.max_joint_frames = lim.max_synth_joint_frames;
  // Every stage polls the ticket: the watchdog cancels it on shutdown, or when the
  // synthesis runs past twice its deadline plus a second (the search itself stops at
  // the deadline with the best walk so far; this bounds everything after it).
  RequestWatchdog::Ticket ticket;
  const int deadline_ms = call->request.deadline_ms;
  ticket.deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(2LL * deadline_ms + 1000);
  watchdog_->Add(&ticket);
  // The ticket stays registered until the text is written: formatting a long walk
  // takes seconds and is inside the same bound (FormatBvh polls the flag per frame).
  struct TicketRemove {
    RequestWatchdog* w;
    RequestWatchdog::Ticket* t;
    ~TicketRemove() { w->Remove(t); }
  } remove{watchdog_.get(), &ticket};
  const auto cancelled = [&] {
    if (ticket.expired.load())
      return ErrorResponse(api::MakeApiError(
          503, "deadline_exceeded",
          "synthesis stopped: not finished within twice its deadline_ms of " + std::to_string(deadline_ms) +
              " ms plus 1 s; ask for a shorter walk or a longer deadline_ms (capped by --deadline-cap-ms)"));
    return ErrorResponse(api::MakeApiError(503, "cancelled", "synthesis cancelled: the server is shutting down"));
  };
  auto result = graph::Synthesize(*g.serving, call->request, so, &ticket.cancel);
  if (!result.ok()) {
    if (result.error().code == ErrorCode::kCancelled) return cancelled();
    return ErrorResponse(api::ToApiError(result.error()));
  }
  core::BvhWriteOptions write;
  write.precision = call->precision;
  write.cancel = &ticket.cancel;
  std::string bvh = core::FormatBvh(result->motion, write);
  if (ticket.cancel.load()) return cancelled();
  if (fps_lowered)
    result->report.warnings.push_back("fps 0 (the graph's " + Hz(graph_fps) + ") lowered to the server's --max-output-fps of " +
                                      Hz(lim.max_output_fps));
  if (call->deadline_capped)
    result->report.warnings.push_back("deadline_ms lowered to the server's cap of " + std::to_string(deadline_ms) + " ms");
  if (call->format == api::OutputFormat::kJson) {
    Json report = api::SynthesisResponseReport(result->report, deadline_ms);
    return JsonResponse(200, {{"bvh", std::move(bvh)}, {"report", std::move(report)}});
  }
  HttpResponse r;
  r.content_type = "text/plain; charset=utf-8";
  r.body = std::move(bvh);
  r.headers = api::ReportHeaders(result->report);
  r.headers.emplace_back("X-Mograph-Deadline-Ms", std::to_string(deadline_ms));
  r.headers.emplace_back("Content-Disposition", "attachment; filename=\"walk.bvh\"");
  return r;
}

}  // namespace mg::server
