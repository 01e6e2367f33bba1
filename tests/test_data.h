// Where tests find the real clips: $MOGRAPH_DATA, default ../shared/data/bvh next
// to the repository. Never copied into the repo.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace mg::test {

std::filesystem::path DataDir();
// Sorted *.bvh files in DataDir()/sub ("cmu", "cmu_daz", ...); empty when absent.
std::vector<std::filesystem::path> BvhFiles(const std::string& sub);
// A scratch directory unique to this test process, removed at exit.
std::filesystem::path TempDir();

}  // namespace mg::test
