#include "test_data.h"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <system_error>

namespace mg::test {

std::filesystem::path DataDir() {
  const char* env = std::getenv("MOGRAPH_DATA");
  if (env && *env) return env;
  return MOGRAPH_DEFAULT_DATA;
}

bool RequireData() {
  const char* env = std::getenv("MOGRAPH_REQUIRE_DATA");
  return env && std::string(env) == "1";
}

std::vector<std::filesystem::path> BvhFiles(const std::string& sub) {
  std::vector<std::filesystem::path> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(DataDir() / sub, ec))
    if (e.path().extension() == ".bvh") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

namespace {
struct TempDirHolder {
  std::filesystem::path path;
  TempDirHolder() {
    path = std::filesystem::temp_directory_path() / ("mograph_test_" + std::to_string(::getpid()));
    std::filesystem::create_directories(path);
  }
  ~TempDirHolder() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
};
}  // namespace

std::filesystem::path TempDir() {
  static TempDirHolder holder;
  return holder.path;
}

}  // namespace mg::test
