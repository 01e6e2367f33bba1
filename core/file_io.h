// File helpers for untrusted input and crash-safe output.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>

#include "core/result.h"

namespace mg::core {

// Reads a whole file; refuses files larger than max_bytes ("expected at most X bytes, got Y").
Result<std::string> ReadFileToString(const std::filesystem::path& path, size_t max_bytes = size_t{1} << 30);

// Writes to "<path>.tmp.<pid>.<n>" in the same folder, fsyncs, then renames over
// `path`, so a crash never leaves a half-written file behind.
Status WriteFileAtomic(const std::filesystem::path& path, std::string_view data);

// WriteFileAtomic in pieces: bytes written at any offsets (WriteAt: pwrite, so threads
// may write disjoint ranges at once) into "<path>.tmp.<pid>.<n>", then synced and
// renamed over `path` by Commit. Destroyed uncommitted (or after a failed write), it
// removes the temp file: `path` is then untouched.
class AtomicFile {
 public:
  static Result<AtomicFile> Create(const std::filesystem::path& path);
  AtomicFile(AtomicFile&& other) noexcept;
  AtomicFile& operator=(AtomicFile&&) = delete;
  ~AtomicFile();
  Status WriteAt(size_t offset, std::string_view data);
  // Starts the disk writeback of what is written so far (Linux; a hint elsewhere
  // ignored), so that Commit's fsync waits for less.
  void StartWriteback();
  // fsync, rename over the path, fsync of the folder. Once only.
  Status Commit();

 private:
  AtomicFile(std::filesystem::path path, std::filesystem::path tmp, int fd);
  void Drop();
  std::filesystem::path path_, tmp_;
  int fd_ = -1;
};

}  // namespace mg::core
