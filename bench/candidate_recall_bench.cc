// FLANN candidate mode vs dense all-pairs on a whole clip folder (issue 3's
// "recall of the dense mode's transitions on the full shared set"): the dense
// search with the automatic threshold (both stages, as BuildGraph runs it), then
// the candidate search at that same fixed threshold; recall = share of the dense
// transitions the candidate mode finds (exactly, and within +-1 frame), precision,
// pairs evaluated and wall time of each, and whether two candidate runs agree.
//
// Run:  build/bench/candidate_recall_bench [--data DIR] [--set cmu] [--knn K] [--threshold T]
// (defaults: $MOGRAPH_DATA or the shared data folder, cmu, BuildParams{}.knn, auto).
// A plain program (no Google Benchmark loop): each search runs once, it takes seconds.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "graph/build_params.h"
#include "graph/build_stages.h"
#include "graph/graph_builder.h"
#include "graph/transition_finder.h"

namespace mg {
namespace {

int Run(int argc, char** argv) {
  std::filesystem::path data = std::getenv("MOGRAPH_DATA") ? std::getenv("MOGRAPH_DATA") : MOGRAPH_DEFAULT_DATA;
  std::string set = "cmu";
  int knn = graph::BuildParams{}.knn;
  std::optional<double> threshold;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--data") data = next();
    else if (a == "--set") set = next();
    else if (a == "--knn") knn = std::atoi(next().c_str());
    else if (a == "--threshold") threshold = std::atof(next().c_str());
    else {
      std::fprintf(stderr, "usage: candidate_recall_bench [--data DIR] [--set SUBDIR] [--knn K] [--threshold T]\n");
      return 2;
    }
  }
  std::vector<std::filesystem::path> files;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(data / set, ec))
    if (e.path().extension() == ".bvh") files.push_back(e.path());
  if (ec || files.empty()) {
    std::fprintf(stderr, "candidate_recall_bench: no .bvh files in %s\n", (data / set).c_str());
    return 1;
  }
  std::sort(files.begin(), files.end());
  auto loaded = graph::DatabaseFromFiles(files, graph::BuildParams{});
  if (!loaded.ok()) {
    std::fprintf(stderr, "candidate_recall_bench: %s\n", loaded.error().message.c_str());
    return 1;
  }
  std::shared_ptr<const graph::MotionDatabase> db = std::move(loaded).value();
  auto mask = graph::ContactsStage(*db, graph::BuildParams{});
  if (!mask.ok()) {
    std::fprintf(stderr, "candidate_recall_bench: %s\n", mask.error().message.c_str());
    return 1;
  }
  graph::TransitionFinderParams p;
  p.window_frames = 10;
  p.contact_mask = mask.value();
  p.num_threads = 2;
  p.threshold = threshold;
  p.keep_below_cap = true;
  p.mode = graph::TransitionFinderParams::Mode::kDense;
  auto dense = graph::FindTransitions(*db, p);
  if (!dense.ok()) {
    std::fprintf(stderr, "candidate_recall_bench: dense: %s\n", dense.error().message.c_str());
    return 1;
  }
  if (dense->below_cap) {  // the automatic threshold's second stage, as the builder's
    const graph::BelowCapTransitions& pool = *dense->below_cap;
    graph::ApplySecondThreshold(&dense.value(), graph::ConnectivityThreshold(db, pool.transitions, pool.minimum_cost,
                                                                             dense->threshold_used, p.window_frames));
  }
  p.threshold = dense->threshold_used;
  p.mode = graph::TransitionFinderParams::Mode::kCandidates;
  p.knn = knn;
  auto cand = graph::FindTransitions(*db, p);
  auto again = graph::FindTransitions(*db, p);
  if (!cand.ok() || !again.ok()) {
    std::fprintf(stderr, "candidate_recall_bench: candidates: %s\n",
                 (!cand.ok() ? cand.error() : again.error()).message.c_str());
    return 1;
  }
  using Key = std::tuple<int, int, int, int>;
  auto keys = [](const std::vector<graph::Transition>& ts) {
    std::set<Key> s;
    for (const auto& t : ts) s.insert({t.from_clip, t.from_frame, t.to_clip, t.to_frame});
    return s;
  };
  const std::set<Key> found = keys(cand->candidates);
  int exact = 0, near = 0;
  for (const auto& t : dense->candidates) {
    exact += found.count({t.from_clip, t.from_frame, t.to_clip, t.to_frame}) > 0;
    bool hit = false;
    for (int a = -1; a <= 1 && !hit; ++a)
      for (int b = -1; b <= 1 && !hit; ++b) hit = found.count({t.from_clip, t.from_frame + a, t.to_clip, t.to_frame + b}) > 0;
    near += hit;
  }
  const double nd = std::max<size_t>(1, dense->candidates.size());
  std::printf("%s: %d frames at 30 fps, threshold %.4f (%s)\n", set.c_str(), db->num_frames(), *p.threshold,
              dense->threshold_mode.c_str());
  std::printf("| mode | transitions | pairs evaluated | share of dense pairs | wall s |\n|---|---|---|---|---|\n");
  std::printf("| dense | %zu | %lld | 100 %% | %.2f |\n", dense->candidates.size(), dense->pairs_evaluated, dense->seconds);
  std::printf("| candidates, knn %d | %zu | %lld | %.2f %% | %.2f |\n", knn, cand->candidates.size(), cand->pairs_evaluated,
              100.0 * cand->pairs_evaluated / std::max(1LL, dense->pairs_evaluated), cand->seconds);
  std::printf("recall %.4f (within +-1 frame %.4f), precision %.4f, two candidate runs identical: %s\n", exact / nd,
              near / nd, exact / std::max<double>(1, cand->candidates.size()),
              found == keys(again->candidates) ? "yes" : "no");
  return 0;
}

}  // namespace
}  // namespace mg

int main(int argc, char** argv) { return mg::Run(argc, argv); }
