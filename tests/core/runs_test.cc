#include "core/runs.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

namespace mg::core {
namespace {

std::vector<std::pair<int, int>> Pairs(const std::vector<Run>& runs) {
  std::vector<std::pair<int, int>> out;
  for (const Run& r : runs) out.emplace_back(r.begin, r.end);
  return out;
}

TEST(RunsTest, EmptyAndAllClearGiveNoRuns) {
  EXPECT_TRUE(RunsOfSet(std::vector<char>{}).empty());
  EXPECT_TRUE(RunsOfSet(std::vector<char>(7, 0)).empty());
}

TEST(RunsTest, AllSetIsOneRunOverEveryFrame) {
  EXPECT_EQ(Pairs(RunsOfSet(std::vector<uint8_t>(5, 1))), (std::vector<std::pair<int, int>>{{0, 5}}));
}

TEST(RunsTest, RunsAreMaximalHalfOpenAndInOrder) {
  //                              0  1  2  3  4  5  6  7  8  9
  const std::vector<char> flags{1, 0, 0, 1, 1, 1, 0, 1, 0, 1};
  EXPECT_EQ(Pairs(RunsOfSet(flags)), (std::vector<std::pair<int, int>>{{0, 1}, {3, 6}, {7, 8}, {9, 10}}));
}

TEST(RunsTest, AnyNonZeroValueCountsAsSet) {
  const std::vector<uint8_t> flags{0, 2, 255, 0, 7};
  EXPECT_EQ(Pairs(RunsOfSet(flags)), (std::vector<std::pair<int, int>>{{1, 3}, {4, 5}}));
}

}  // namespace
}  // namespace mg::core
