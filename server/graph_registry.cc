#include "server/graph_registry.h"

#include <algorithm>
#include <fstream>

#include "api/names.h"
#include "core/file_io.h"
#include "graph/feature_search.h"
#include "graph/graph_file.h"
#include "server/id_generator.h"

namespace mg::server {

namespace fs = std::filesystem;

namespace {

bool IsOurTempFile(const fs::path& p) {
  // core::WriteFileAtomic writes "<name>.tmp.<pid>.<n>" next to the target.
  const std::string name = p.filename().string();
  const size_t tmp = name.find(".tmp.");
  return tmp != std::string::npos && api::IsValidId(name.substr(0, std::min(tmp, api::kIdLength)));
}

// The format version field of a graph file (0 when it cannot be read or is not one).
uint32_t FileVersion(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  char head[12] = {};
  if (!in.read(head, sizeof head) || std::string_view(head, 8) != std::string_view("MOGRAPH\0", 8)) return 0;
  const auto* b = reinterpret_cast<const unsigned char*>(head);
  return static_cast<uint32_t>(b[8]) | (static_cast<uint32_t>(b[9]) << 8) | (static_cast<uint32_t>(b[10]) << 16) |
         (static_cast<uint32_t>(b[11]) << 24);
}

}  // namespace

Result<std::unique_ptr<GraphRegistry>> GraphRegistry::Open(const fs::path& dir, LogSink log) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return MakeError(ErrorCode::kIo, "store: cannot create " + dir.string() + ": " + ec.message());
  std::unique_ptr<GraphRegistry> reg(new GraphRegistry(dir, std::move(log)));
  std::vector<fs::path> metadata, data_files;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (IsOurTempFile(e.path())) {
      std::error_code rm;
      fs::remove(e.path(), rm);  // left by a crash mid-write
      reg->log_("store: removed graphs/" + e.path().filename().string() + " (left by an interrupted write)");
      continue;
    }
    const std::string ext = e.path().extension().string();
    if (!api::IsValidId(e.path().stem().string())) continue;
    if (ext == ".json") metadata.push_back(e.path());
    if (ext == ".graph" || ext == ".png") data_files.push_back(e.path());
  }
  // A graph file or picture without its metadata (deleted while a save was under
  // way, or the metadata write never happened): nothing refers to it.
  for (const fs::path& p : data_files) {
    std::error_code ex;
    if (fs::exists(reg->PathFor(p.stem().string(), ".json"), ex)) continue;
    std::error_code rm;
    fs::remove(p, rm);
    reg->log_("store: removed graphs/" + p.filename().string() + " (no metadata refers to it)");
  }
  if (ec) return MakeError(ErrorCode::kIo, "store: cannot list " + dir.string() + ": " + ec.message());
  std::sort(metadata.begin(), metadata.end());
  for (const fs::path& p : metadata) {
    const std::string id = p.stem().string();
    const std::string what = "graphs/" + id + ".json";
    auto text = core::ReadFileToString(p, size_t{64} << 20);
    if (!text.ok()) {
      reg->log_("store: skipping graph " + id + ": " + text.error().message);
      continue;
    }
    auto json = api::ParseJson(text.value(), what);
    if (!json.ok()) {
      reg->log_("store: skipping graph " + id + ": " + json.error().message);
      continue;
    }
    auto info_or = api::GraphInfoFromJson(json.value(), what);
    if (!info_or.ok()) {
      reg->log_("store: skipping graph " + id + ": " + info_or.error().message);
      continue;
    }
    api::GraphInfo info = std::move(info_or.value());
    if (info.id != id) {
      reg->log_("store: skipping graph " + id + ": its metadata names id " + info.id);
      continue;
    }
    auto entry = std::make_shared<GraphEntry>();
    if (info.status == api::GraphStatus::kBuilding) {
      info.status = api::GraphStatus::kFailed;
      info.error = "interrupted by restart";
      info.stage.clear();
      info.finished_at = NowIso8601();
      reg->log_("store: graph " + id + " ('" + info.name + "') was building when the server stopped: marked failed");
      Status st = reg->WriteInfo(info);
      if (!st.ok()) reg->log_("store: " + st.error().message);
    } else if (info.status == api::GraphStatus::kReady) {
      auto loaded = graph::LoadGraph(reg->PathFor(id, ".graph"));
      if (!loaded.ok()) {
        info.status = api::GraphStatus::kFailed;
        info.error = loaded.error().message;
        info.progress = 0;
        // A file another version of mograph wrote: say so, and how to get it back.
        // Service::Create rebuilds it from its stored clips when they are all there.
        const uint32_t version = FileVersion(reg->PathFor(id, ".graph"));
        if (version != 0 && version != graph::kGraphFileVersion) {
          entry->older_format = true;
          info.error = "graph file format version " + std::to_string(version) + ", this server reads version " +
                       std::to_string(graph::kGraphFileVersion) +
                       ": build it again from its clips (POST /v1/graphs with the same clips and params), or "
                       "DELETE it";
        }
        reg->log_("store: refusing graph " + id + " ('" + info.name + "'): " + info.error);
      } else {
        entry->serving = graph::ServingGraph::Make(loaded->graph, loaded->matching);
        info.params = loaded->params;
        info.report = loaded->report;
        info.progress = 1;
        auto png = core::ReadFileToString(reg->PathFor(id, ".png"), size_t{256} << 20);
        if (png.ok()) entry->png = std::make_shared<const std::string>(std::move(png.value()));
      }
    }
    entry->id = info.id;
    entry->name = info.name;
    entry->info = std::move(info);
    reg->graphs_.emplace(id, std::move(entry));
  }
  return reg;
}

Status GraphRegistry::WriteInfo(const api::GraphInfo& info) const {
  return core::WriteFileAtomic(PathFor(info.id, ".json"), api::DumpJson(api::GraphInfoToJson(info), 2) + "\n");
}

Result<std::shared_ptr<GraphEntry>> GraphRegistry::Create(api::GraphInfo info, long long joint_frames) {
  std::unique_lock<std::shared_mutex> lock(mu_);
  for (const auto& [id, e] : graphs_)
    if (e->name == info.name)
      return MakeError(ErrorCode::kFailedPrecondition, "name: graph name '" + info.name +
                                                           "' is already used by graph " + id +
                                                           "; delete it first or pick another name");
  do info.id = NewId();
  while (graphs_.count(info.id) > 0);
  if (info.name.empty()) info.name = info.id;
  info.status = api::GraphStatus::kBuilding;
  info.stage = "queued";
  info.progress = 0;
  info.error.clear();
  info.report.reset();
  if (info.created_at.empty()) info.created_at = NowIso8601();
  MG_RETURN_IF_ERROR(WriteInfo(info));
  auto entry = std::make_shared<GraphEntry>();
  entry->id = info.id;
  entry->name = info.name;
  entry->info = std::move(info);
  entry->build_joint_frames = joint_frames;
  graphs_.emplace(entry->id, entry);
  return entry;
}

std::shared_ptr<GraphEntry> GraphRegistry::Find(std::string_view id_or_name) const {
  std::shared_lock<std::shared_mutex> lock(mu_);
  if (api::IsValidId(id_or_name)) {
    const auto it = graphs_.find(std::string(id_or_name));
    if (it != graphs_.end()) return it->second;
  }
  for (const auto& [id, e] : graphs_)
    if (e->name == id_or_name) return e;
  return nullptr;
}

GraphSnapshot GraphRegistry::Snapshot(const GraphEntry& entry) {
  std::lock_guard<std::mutex> lock(entry.mu);
  return GraphSnapshot{entry.info, entry.serving, entry.png};
}

std::vector<GraphSnapshot> GraphRegistry::List() const {
  std::vector<GraphSnapshot> out;
  {
    std::shared_lock<std::shared_mutex> lock(mu_);
    for (const auto& [id, e] : graphs_) out.push_back(Snapshot(*e));
  }
  std::stable_sort(out.begin(), out.end(), [](const GraphSnapshot& a, const GraphSnapshot& b) {
    return a.info.created_at != b.info.created_at ? a.info.created_at < b.info.created_at : a.info.id < b.info.id;
  });
  return out;
}

void GraphRegistry::RemoveFiles(const std::string& id, std::initializer_list<const char*> exts) const {
  for (const char* ext : exts) {
    std::error_code ec;
    fs::remove(PathFor(id, ext), ec);
    if (ec) log_("store: cannot remove graphs/" + id + ext + ": " + ec.message());
  }
}

Result<GraphSnapshot> GraphRegistry::Remove(std::string_view id_or_name) {
  std::shared_ptr<GraphEntry> entry;
  {
    std::unique_lock<std::shared_mutex> lock(mu_);
    auto it = graphs_.end();
    if (api::IsValidId(id_or_name)) it = graphs_.find(std::string(id_or_name));
    if (it == graphs_.end()) {
      for (auto i = graphs_.begin(); i != graphs_.end(); ++i) {
        if (i->second->name == id_or_name) {
          it = i;
          break;
        }
      }
    }
    if (it == graphs_.end())
      return MakeError(ErrorCode::kNotFound, "graph '" + api::Printable(id_or_name) + "' not found");
    entry = it->second;
    graphs_.erase(it);
  }
  entry->cancel.store(true);
  std::lock_guard<std::mutex> el(entry->mu);
  entry->deleted = true;
  const std::string& id = entry->id;
  RemoveFiles(id, {".json", ".graph", ".png"});
  return GraphSnapshot{entry->info, entry->serving, entry->png};
}

Result<GraphSnapshot> GraphRegistry::Unload(std::string_view id) {
  std::unique_lock<std::shared_mutex> lock(mu_);
  auto it = graphs_.find(std::string(id));
  if (it == graphs_.end()) return MakeError(ErrorCode::kNotFound, "graph '" + api::Printable(id) + "' not found");
  const GraphSnapshot snap = Snapshot(*it->second);
  if (snap.info.status == api::GraphStatus::kBuilding)
    return MakeError(ErrorCode::kFailedPrecondition, "graph " + snap.info.id + " is building");
  graphs_.erase(it);
  return snap;
}

Status GraphRegistry::Requeue(GraphEntry& entry) {
  std::lock_guard<std::mutex> lock(entry.mu);
  if (entry.deleted) return MakeError(ErrorCode::kNotFound, "graph " + entry.id + " was deleted");
  entry.info.status = api::GraphStatus::kBuilding;
  entry.info.stage = "queued";
  entry.info.progress = 0;
  entry.info.error.clear();
  entry.info.report.reset();
  entry.info.finished_at.clear();
  entry.serving.reset();
  entry.png.reset();
  entry.older_format = false;
  entry.cancel.store(false);
  return WriteInfo(entry.info);
}

void GraphRegistry::SetProgress(GraphEntry& entry, std::string_view stage, double progress) {
  std::lock_guard<std::mutex> lock(entry.mu);
  if (entry.deleted || entry.info.status != api::GraphStatus::kBuilding) return;
  entry.info.stage = std::string(stage);
  entry.info.progress = std::clamp(progress, entry.info.progress, 1.0);  // never goes backwards
}

Status GraphRegistry::Complete(GraphEntry& entry, graph::BuildOutput output, std::string png) {
  api::GraphInfo info;
  {
    std::lock_guard<std::mutex> lock(entry.mu);
    if (entry.deleted) return MakeError(ErrorCode::kCancelled, "cancelled");
    info = entry.info;
  }
  const std::string& id = info.id;
  // The graph file and picture outside the entry lock (a large graph takes a while);
  // without their metadata nothing refers to them (Open removes them).
  // The bundle first: its matching features are the ones the file stores.
  graph::ServingGraphPtr serving = graph::ServingGraph::Make(output.graph);
  const graph::MatchingTables* matching = serving->matching();
  Status saved = graph::SaveGraph(*output.graph, info.params, output.report, PathFor(id, ".graph"),
                                  matching ? &matching->features : nullptr);
  if (saved.ok() && !png.empty()) saved = core::WriteFileAtomic(PathFor(id, ".png"), png);
  if (saved.ok()) {
    std::error_code ec;
    const auto bytes = fs::file_size(PathFor(id, ".graph"), ec);
    log_("build '" + entry.name + "' (" + id + "): saving: graph file written (" +
         (ec ? std::string("size unknown") : std::to_string(bytes) + " bytes") + "), metadata next");
  }
  info.finished_at = NowIso8601();
  info.stage.clear();
  // The metadata (the store's record that the graph exists) under the entry lock, which
  // Remove takes to mark the entry deleted before it removes the files: a DELETE either
  // comes first, and no metadata is written, or after, and removes it. Written before
  // taking the lock, it could land after the DELETE had been answered, and a restart
  // before the cleanup brought the deleted graph back.
  std::lock_guard<std::mutex> lock(entry.mu);
  if (entry.deleted) {  // deleted while we were writing: do not leave files behind
    RemoveFiles(id, {".json", ".graph", ".png"});
    return MakeError(ErrorCode::kCancelled, "cancelled (deleted while saving)");
  }
  if (entry.info.status != api::GraphStatus::kBuilding) {  // failed meanwhile (its deadline): that stays
    RemoveFiles(id, {".graph", ".png"});
    return MakeError(ErrorCode::kCancelled, "cancelled (" + entry.info.error + ")");
  }
  if (saved.ok()) {
    info.status = api::GraphStatus::kReady;
    info.progress = 1;
    info.report = output.report;
    saved = WriteInfo(info);
    if (!saved.ok()) info.report.reset();
  }
  if (!saved.ok()) {
    info.status = api::GraphStatus::kFailed;
    info.error = "saving the graph failed: " + saved.error().message;
    Status st = WriteInfo(info);
    if (!st.ok()) log_("store: " + st.error().message);
  }
  entry.info = std::move(info);
  if (saved.ok()) {
    entry.serving = std::move(serving);
    if (!png.empty()) entry.png = std::make_shared<const std::string>(std::move(png));
  }
  return saved;
}

void GraphRegistry::Fail(GraphEntry& entry, std::string message) {
  std::lock_guard<std::mutex> lock(entry.mu);
  // Only a build in progress fails: the first reason given stays (a build past its
  // deadline is failed with that reason before it is cancelled, and its own
  // "cancelled" then changes nothing).
  if (entry.deleted || entry.info.status != api::GraphStatus::kBuilding) return;
  entry.info.status = api::GraphStatus::kFailed;
  entry.info.error = std::move(message);
  entry.info.stage.clear();
  entry.info.finished_at = NowIso8601();
  Status st = WriteInfo(entry.info);
  if (!st.ok()) log_("store: " + st.error().message);
}

size_t GraphRegistry::size() const {
  std::shared_lock<std::shared_mutex> lock(mu_);
  return graphs_.size();
}

long long GraphRegistry::StoredJointFrames() const {
  long long total = 0;
  std::shared_lock<std::shared_mutex> lock(mu_);
  for (const auto& [id, e] : graphs_) {
    std::lock_guard<std::mutex> el(e->mu);
    if (e->serving) {
      const graph::MotionDatabase& db = e->serving->graph().database();
      total += static_cast<long long>(db.num_frames()) * (db.skeleton ? db.skeleton->num_joints() : 0);
    } else if (e->info.status == api::GraphStatus::kBuilding) {
      total += e->build_joint_frames;
    }
  }
  return total;
}

GraphRegistry::Counts GraphRegistry::counts() const {
  Counts c;
  std::shared_lock<std::shared_mutex> lock(mu_);
  for (const auto& [id, e] : graphs_) {
    std::lock_guard<std::mutex> el(e->mu);
    switch (e->info.status) {
      case api::GraphStatus::kBuilding: ++c.building; break;
      case api::GraphStatus::kReady: ++c.ready; break;
      case api::GraphStatus::kFailed: ++c.failed; break;
    }
  }
  return c;
}

}  // namespace mg::server
