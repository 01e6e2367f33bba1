#include "server/clip_store.h"

#include <algorithm>
#include <cstdio>
#include <fmt/format.h>

#include "api/names.h"
#include "core/bvh_reader.h"
#include "core/file_io.h"
#include "core/hygiene.h"
#include "graph/graph_file.h"
#include "server/id_generator.h"

namespace mg::server {

namespace fs = std::filesystem;

Result<std::unique_ptr<ClipStore>> ClipStore::Open(const fs::path& dir, LogSink log) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return MakeError(ErrorCode::kIo, "store: cannot create " + dir.string() + ": " + ec.message());
  std::unique_ptr<ClipStore> store(new ClipStore(dir, std::move(log)));
  // Hygiene first: temp files of writes a crash interrupted ("<id>.<ext>.tmp.<pid>.<n>",
  // core::WriteFileAtomic) and .bvh files without their .json (an upload that never
  // completed: the .json is written last) are removed.
  std::vector<fs::path> bvh_files;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    const size_t tmp = name.find(".tmp.");
    if (tmp != std::string::npos && api::IsValidId(name.substr(0, std::min(tmp, api::kIdLength)))) {
      std::error_code rm;
      fs::remove(e.path(), rm);
      store->log_("store: removed clips/" + name + " (left by an interrupted write)");
    } else if (e.path().extension() == ".bvh" && api::IsValidId(e.path().stem().string())) {
      bvh_files.push_back(e.path());
    }
  }
  for (const fs::path& p : bvh_files) {
    std::error_code ex;
    if (fs::exists(store->JsonPath(p.stem().string()), ex)) continue;
    std::error_code rm;
    fs::remove(p, rm);
    store->log_("store: removed clips/" + p.filename().string() + " (an upload that never completed)");
  }
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const fs::path& p = e.path();
    if (p.extension() != ".json") continue;
    const std::string id = p.stem().string();
    if (!api::IsValidId(id)) continue;  // not ours
    auto text = core::ReadFileToString(p, size_t{16} << 20);
    if (!text.ok()) {
      store->log_("store: skipping clip " + id + ": " + text.error().message);
      continue;
    }
    auto json = api::ParseJson(text.value(), "clips/" + id + ".json");
    if (!json.ok()) {
      store->log_("store: skipping clip " + id + ": " + json.error().message);
      continue;
    }
    auto info = api::ClipInfoFromJson(json.value(), "clips/" + id + ".json");
    if (!info.ok()) {
      store->log_("store: skipping clip " + id + ": " + info.error().message);
      continue;
    }
    if (info->id != id) {
      store->log_("store: skipping clip " + id + ": its metadata names id " + info->id);
      continue;
    }
    if (!fs::exists(store->BvhPath(id), ec)) {
      store->log_("store: skipping clip " + id + ": clips/" + id + ".bvh is missing");
      continue;
    }
    store->clips_.emplace(id, std::move(info.value()));
  }
  if (ec) return MakeError(ErrorCode::kIo, "store: cannot list " + dir.string() + ": " + ec.message());
  return store;
}

Result<api::ClipInfo> ClipStore::Add(std::string_view name, std::string_view bvh_text, const UploadLimits& limits) {
  if (!name.empty()) MG_RETURN_IF_ERROR(api::ValidateNewName(name, "name"));
  // Parse outside any lock: it is the expensive part.
  const std::string source = name.empty() ? std::string("upload") : std::string(name);
  // An upload's frames may take at most 4x its bytes (plus 1 MiB for tiny clips).
  core::BvhReadOptions read;
  read.memory_floor_bytes = size_t{1} << 20;
  auto motion = core::ParseBvh(bvh_text, source, read);
  if (!motion.ok()) return motion.error();
  const double ft = motion->frame_time();
  if (!(ft >= limits.min_frame_time_s && ft <= limits.max_frame_time_s)) {
    return MakeError(ErrorCode::kInvalidArgument,
                     fmt::format("bvh: {}: Frame Time {:g} s is outside the accepted {:g}..{:g} s "
                                 "(--min-frame-time-s / --max-frame-time-s)",
                                 api::Printable(source), ft, limits.min_frame_time_s, limits.max_frame_time_s));
  }
  const core::HygieneReport hygiene = core::AnalyzeClip(motion.value());

  std::lock_guard<std::mutex> write_lock(write_mu_);
  std::string id;
  {
    std::shared_lock<std::shared_mutex> lock(map_mu_);
    if (!name.empty()) {
      for (const auto& [other_id, other] : clips_)
        if (other.name == name)
          return MakeError(ErrorCode::kFailedPrecondition,
                           "name: clip name '" + std::string(name) + "' is already used by clip " + other_id);
    }
    do id = NewId();
    while (clips_.count(id) > 0);
  }
  api::ClipInfo info;
  info.id = id;
  info.name = name.empty() ? id : std::string(name);
  api::DescribeMotion(motion.value(), hygiene, &info);
  info.checksum = graph::Fnv1a64(bvh_text);
  info.bytes = bvh_text.size();
  info.created_at = NowIso8601();
  MG_RETURN_IF_ERROR(core::WriteFileAtomic(BvhPath(id), bvh_text));
  Status meta = core::WriteFileAtomic(JsonPath(id), api::DumpJson(api::ClipInfoToJson(info), 2) + "\n");
  if (!meta.ok()) {
    std::error_code ec;
    fs::remove(BvhPath(id), ec);
    return meta.error();
  }
  {
    std::unique_lock<std::shared_mutex> lock(map_mu_);
    clips_.emplace(id, info);
  }
  return info;
}

std::vector<api::ClipInfo> ClipStore::List() const {
  std::vector<api::ClipInfo> out;
  {
    std::shared_lock<std::shared_mutex> lock(map_mu_);
    for (const auto& [id, info] : clips_) out.push_back(info);
  }
  std::stable_sort(out.begin(), out.end(), [](const api::ClipInfo& a, const api::ClipInfo& b) {
    return a.created_at != b.created_at ? a.created_at < b.created_at : a.id < b.id;
  });
  return out;
}

std::optional<api::ClipInfo> ClipStore::Get(std::string_view id) const {
  if (!api::IsValidId(id)) return std::nullopt;
  std::shared_lock<std::shared_mutex> lock(map_mu_);
  const auto it = clips_.find(std::string(id));
  if (it == clips_.end()) return std::nullopt;
  return it->second;
}

std::optional<api::ClipInfo> ClipStore::Resolve(std::string_view id_or_name) const {
  if (auto by_id = Get(id_or_name)) return by_id;
  std::shared_lock<std::shared_mutex> lock(map_mu_);
  for (const auto& [id, info] : clips_)
    if (info.name == id_or_name) return info;
  return std::nullopt;
}

Result<std::string> ClipStore::ReadBvh(std::string_view id) const {
  const auto info = Get(id);
  if (!info) return MakeError(ErrorCode::kNotFound, "clip '" + api::Printable(id) + "' not found");
  auto text = core::ReadFileToString(BvhPath(info->id));
  if (!text.ok()) return text.error();
  MG_RETURN_IF_ERROR(VerifyChecksum(*info, text.value()));
  return text;
}

Status ClipStore::VerifyChecksum(const api::ClipInfo& info, std::string_view text) const {
  if (graph::Fnv1a64(text) == info.checksum && text.size() == info.bytes) return Status::Ok();
  log_("store: clip " + info.id + " ('" + info.name + "'): clips/" + info.id +
       ".bvh does not match its recorded checksum / size (changed or damaged on disk)");
  return MakeError(ErrorCode::kFailedPrecondition, "clip '" + info.name + "' (" + info.id +
                                            "): its stored BVH does not match the checksum recorded at upload "
                                            "(changed or damaged on disk); delete it and upload it again");
}

Result<core::Motion> ClipStore::LoadMotion(std::string_view id) const {
  const auto info = Get(id);
  if (!info) return MakeError(ErrorCode::kNotFound, "clip '" + api::Printable(id) + "' not found (deleted?)");
  auto text = core::ReadFileToString(BvhPath(info->id));
  if (!text.ok()) return text.error();
  MG_RETURN_IF_ERROR(VerifyChecksum(*info, text.value()));
  auto motion = core::ParseBvh(text.value(), info->name);
  if (!motion.ok()) return motion.error();
  motion->set_name(info->name);
  return std::move(motion.value());
}

Status ClipStore::Remove(std::string_view id) {
  std::lock_guard<std::mutex> write_lock(write_mu_);
  const auto info = Get(id);
  if (!info) return MakeError(ErrorCode::kNotFound, "clip '" + api::Printable(id) + "' not found");
  {
    std::unique_lock<std::shared_mutex> lock(map_mu_);
    clips_.erase(info->id);
  }
  std::error_code ec;
  fs::remove(JsonPath(info->id), ec);  // the marker first: a crash now leaves only an ignored .bvh
  if (ec) log_("store: cannot remove clips/" + info->id + ".json: " + ec.message());
  fs::remove(BvhPath(info->id), ec);
  if (ec) log_("store: cannot remove clips/" + info->id + ".bvh: " + ec.message());
  return Status::Ok();
}

size_t ClipStore::size() const {
  std::shared_lock<std::shared_mutex> lock(map_mu_);
  return clips_.size();
}

}  // namespace mg::server
