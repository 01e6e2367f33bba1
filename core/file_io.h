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

}  // namespace mg::core
