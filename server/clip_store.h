// Uploaded clips on disk: <dir>/<id>.bvh (the BVH text exactly as uploaded) and
// <dir>/<id>.json (api::ClipInfo). The .json is written last and removed first, so
// it marks a complete clip; a .bvh without its .json is an interrupted upload and
// is removed at Open, as are temp files of interrupted writes. The stored text is
// checked against the checksum and size recorded at upload whenever it is read
// (ReadBvh, LoadMotion: kFailedPrecondition, 409, otherwise). File names are built only from ids
// that pass api::IsValidId.
// Thread-safe: reads share a lock, writes are serialised.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <string>
#include <string_view>
#include <vector>

#include "api/clip_info.h"
#include "core/motion.h"
#include "core/result.h"
#include "server/log.h"

namespace mg::server {

class ClipStore {
 public:
  // Creates `dir` when missing and reads every valid <id>.json in it; unreadable
  // or inconsistent metadata is logged and skipped (never fatal).
  static Result<std::unique_ptr<ClipStore>> Open(const std::filesystem::path& dir, LogSink log);

  // Parses the BVH (errors: kParse "bvh: <name>: line N: ..."), runs the hygiene
  // analysis, stores both files. name: "" = the new id; otherwise api::ValidateName
  // rules, unique among clips (kFailedPrecondition "name: clip name 'x' is already
  // used by clip <id>").
  // The clip's Frame Time must lie in [min_frame_time_s, max_frame_time_s]
  // (kInvalidArgument otherwise: a 2-frame clip with a Frame Time of hours would
  // resample to millions of frames).
  struct UploadLimits {
    double min_frame_time_s = 0;
    double max_frame_time_s = 1e300;
  };
  Result<api::ClipInfo> Add(std::string_view name, std::string_view bvh_text, const UploadLimits& limits);
  Result<api::ClipInfo> Add(std::string_view name, std::string_view bvh_text) { return Add(name, bvh_text, {}); }

  std::vector<api::ClipInfo> List() const;                            // by creation time, then id
  std::optional<api::ClipInfo> Get(std::string_view id) const;        // by id only
  std::optional<api::ClipInfo> Resolve(std::string_view id_or_name) const;  // id first, then name
  // The stored BVH text (kNotFound for an unknown id).
  Result<std::string> ReadBvh(std::string_view id) const;
  // Reads and parses a stored clip; the motion is named after the clip.
  Result<core::Motion> LoadMotion(std::string_view id) const;
  // kNotFound for an unknown id.
  Status Remove(std::string_view id);
  size_t size() const;

 private:
  ClipStore(std::filesystem::path dir, LogSink log) : dir_(std::move(dir)), log_(std::move(log)) {}
  std::filesystem::path BvhPath(const std::string& id) const { return dir_ / (id + ".bvh"); }
  // kFailedPrecondition (and a log line) when `text` is not what was uploaded (FNV-1a 64 and size).
  Status VerifyChecksum(const api::ClipInfo& info, std::string_view text) const;
  std::filesystem::path JsonPath(const std::string& id) const { return dir_ / (id + ".json"); }

  std::filesystem::path dir_;
  LogSink log_;
  std::mutex write_mu_;               // serialises Add / Remove
  mutable std::shared_mutex map_mu_;  // guards clips_
  std::map<std::string, api::ClipInfo> clips_;  // by id
};

}  // namespace mg::server
