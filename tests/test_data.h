// Where tests find the real clips: $MOGRAPH_DATA, default ../shared/data/bvh next
// to the repository. Never copied into the repo.
//
// A test that needs real data and does not find it says so with MOGRAPH_DATA_MISSING()
// << "what is missing": it skips, or fails when $MOGRAPH_REQUIRE_DATA=1 (scripts/test.sh
// and CI set it, so a CI run without the data cannot pass by skipping). A test whose
// data is there but whose build on it fails must fail, not skip.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

namespace mg::test {

std::filesystem::path DataDir();
// Sorted *.bvh files in DataDir()/sub ("cmu", "cmu_daz", ...); empty when absent.
std::vector<std::filesystem::path> BvhFiles(const std::string& sub);
// $MOGRAPH_REQUIRE_DATA=1: missing real data fails the test instead of skipping it.
bool RequireData();
// A scratch directory unique to this test process, removed at exit.
std::filesystem::path TempDir();

}  // namespace mg::test

// Returns from the test (or SetUp) with a skip, or with a fatal failure under
// MOGRAPH_REQUIRE_DATA=1; stream the reason into it like GTEST_SKIP().
#define MOGRAPH_DATA_MISSING()                                                                             \
  return GTEST_MESSAGE_AT_(__FILE__, __LINE__,                                                             \
                           ::mg::test::RequireData() ? "MOGRAPH_REQUIRE_DATA=1 and real data is missing"  \
                                                     : "Skipped (real data missing)",                       \
                           ::mg::test::RequireData() ? ::testing::TestPartResult::kFatalFailure            \
                                                     : ::testing::TestPartResult::kSkip)
