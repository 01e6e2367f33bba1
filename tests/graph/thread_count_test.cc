// Determinism across thread counts: FindTransitions (the only build step whose thread
// count is a parameter: TransitionFinderParams::num_threads) gives the same result with
// 1, 2, 3 and 7 threads, in dense and in candidate (FLANN) mode, with a fixed and with
// the automatic threshold: every transition (clips, frames, cost, alignment), the
// threshold, the counts, the distance image and the candidate features' normalisation.
// On the generated walking set always, on cmu/ walks when the data is there.
#include <gtest/gtest.h>

#include <string>
#include <tuple>
#include <vector>

#include "core/locomotion_generator.h"
#include "graph/build_stages.h"
#include "graph/graph_builder.h"
#include "graph/transition_finder.h"
#include "transition_result_compare.h"
#include "test_data.h"

namespace mg::graph {
namespace {

using Mode = TransitionFinderParams::Mode;

std::shared_ptr<const MotionDatabase> DatabaseOf(const MotionGraphPtr& g) {
  if (!g) return nullptr;
  return std::shared_ptr<const MotionDatabase>(g, &g->database());
}

std::shared_ptr<const MotionDatabase> Generated() {
  static const auto db = [] {
    auto out = BuildGraph(core::GenerateLocomotionSet(), {}, BuildParams{});
    EXPECT_TRUE(out.ok()) << out.error().message;
    return DatabaseOf(out.ok() ? out->graph : nullptr);
  }();
  return db;
}

std::shared_ptr<const MotionDatabase> CmuWalks() {
  static const auto db = [] {
    std::vector<std::filesystem::path> files;
    for (const char* n : {"07_01", "07_02", "07_03", "08_01", "09_01", "09_12"}) {
      const auto p = test::DataDir() / "cmu" / (std::string(n) + ".bvh");
      if (std::filesystem::exists(p)) files.push_back(p);
    }
    if (files.size() < 6) return std::shared_ptr<const MotionDatabase>();
    auto out = BuildGraphFromFiles(files, BuildParams{});
    EXPECT_TRUE(out.ok()) << out.error().message;
    return DatabaseOf(out.ok() ? out->graph : nullptr);
  }();
  return db;
}

void CheckThreadCounts(const MotionDatabase& db, Mode mode, const std::string& label) {
  for (const bool automatic : {false, true}) {
    TransitionFinderParams p;
    p.window_frames = 10;
    p.mode = mode;
    p.image_size = 64;
    p.knn = 32;
    if (!automatic) p.threshold = kDefaultRelativeThreshold;
    p.num_threads = 1;
    auto one = FindTransitions(db, p);
    ASSERT_TRUE(one.ok()) << one.error().message;
    EXPECT_EQ(one->mode_used, mode == Mode::kDense ? "dense" : "candidates");
    EXPECT_GT(one->candidates.size(), 10u) << label;  // a result worth comparing
    for (const int threads : {2, 3, 7}) {
      p.num_threads = threads;
      auto many = FindTransitions(db, p);
      ASSERT_TRUE(many.ok()) << many.error().message;
      ExpectSameTransitionResult(*one, *many,
                 label + (automatic ? " auto" : " fixed") + " threshold, 1 vs " + std::to_string(threads) + " threads");
    }
  }
}

TEST(ThreadCount, DenseTransitionsOnTheGeneratedSet) {
  ASSERT_TRUE(Generated());
  CheckThreadCounts(*Generated(), Mode::kDense, "generated, dense");
}

TEST(ThreadCount, CandidateTransitionsOnTheGeneratedSet) {
  ASSERT_TRUE(Generated());
  CheckThreadCounts(*Generated(), Mode::kCandidates, "generated, candidates");
}

TEST(ThreadCount, DenseAndCandidateTransitionsOnCmuWalks) {
  if (!CmuWalks()) MOGRAPH_DATA_MISSING() << "cmu/ walks not found under " << test::DataDir();
  CheckThreadCounts(*CmuWalks(), Mode::kDense, "cmu walks, dense");
  CheckThreadCounts(*CmuWalks(), Mode::kCandidates, "cmu walks, candidates");
}

}  // namespace
}  // namespace mg::graph
