// FLANN candidate mode vs dense all-pairs on a whole clip folder (issue 3's
// "recall of the dense mode's transitions on the full shared set"): the dense
// search with the automatic threshold (both stages, as BuildGraph runs it), then
// the candidate search at that same fixed threshold; recall = share of the dense
// transitions the candidate mode finds (exactly, and within +-1 frame), precision,
// pairs evaluated and wall time of each, and whether two candidate runs agree.
// Both searches run with the same take budget (TransitionFinderParams::takes_per_family,
// --takes; 0: none in either), so that they compare like with like.
//
// Run:  build/bench/candidate_recall_bench [--data DIR] [--set cmu] [--knn K] [--threshold T]
//                                          [--takes T] [--dense-cache FILE] [--no-repeat]
// (defaults: $MOGRAPH_DATA or the shared data folder, cmu, BuildParams{}.knn, auto,
// kDefaultTakesPerFamily).
// --dense-cache FILE: the dense result (threshold and transitions) is read from FILE when
// it exists and was made from a database of the same frame count and take budget, else computed and
// written there, so that candidate-mode variants on a large set are compared against one
// dense run (at 1 h it takes minutes). --no-repeat skips the second candidate run (the
// determinism check), for timing the candidate search alone.
// A plain program (no Google Benchmark loop): each search runs once, it takes seconds.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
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

// What the recall is measured against: the dense search's threshold and transitions.
struct DenseResult {
  int num_frames = 0;
  int takes_per_family = 0;
  double threshold = 0;
  std::string threshold_mode;
  long long pairs_evaluated = 0;
  double seconds = 0;
  std::vector<graph::Transition> transitions;  // from/to clip and frame, cost
  bool from_cache = false;
};

// The cache file: a header line "mograph-dense-cache 3 FRAMES TAKES THRESHOLD PAIRS SECONDS",
// the threshold mode on the next line, then "from_clip from_frame to_clip to_frame cost" lines.
bool ReadDense(const std::filesystem::path& path, int num_frames, int takes, DenseResult* out) {
  std::ifstream in(path);
  std::string magic;
  int version = 0;
  if (!(in >> magic >> version >> out->num_frames >> out->takes_per_family >> out->threshold >>
        out->pairs_evaluated >> out->seconds) ||
      magic != "mograph-dense-cache" || version != 3 || out->num_frames != num_frames ||
      out->takes_per_family != takes)
    return false;
  in >> std::ws;
  std::getline(in, out->threshold_mode);
  graph::Transition t;
  while (in >> t.from_clip >> t.from_frame >> t.to_clip >> t.to_frame >> t.cost) out->transitions.push_back(t);
  return in.eof();
}

bool WriteDense(const std::filesystem::path& path, const DenseResult& d) {
  std::ofstream out(path);
  out.precision(17);
  out << "mograph-dense-cache 3 " << d.num_frames << ' ' << d.takes_per_family << ' ' << d.threshold << ' '
      << d.pairs_evaluated << ' ' << d.seconds << '\n'
      << d.threshold_mode << '\n';
  for (const auto& t : d.transitions)
    out << t.from_clip << ' ' << t.from_frame << ' ' << t.to_clip << ' ' << t.to_frame << ' ' << t.cost << '\n';
  return static_cast<bool>(out);
}

// The dense search with the automatic threshold (both stages, as the builder's), or
// its cached result (see --dense-cache). False (message printed) on an error.
bool DenseOf(const std::shared_ptr<const graph::MotionDatabase>& db, graph::TransitionFinderParams p,
             const std::filesystem::path& cache, DenseResult* dense) {
  if (!cache.empty() && ReadDense(cache, db->num_frames(), p.takes_per_family, dense)) {
    dense->from_cache = true;
    return true;
  }
  *dense = {};
  p.mode = graph::TransitionFinderParams::Mode::kDense;
  auto found = graph::FindTransitions(*db, p);
  if (!found.ok()) {
    std::fprintf(stderr, "candidate_recall_bench: dense: %s\n", found.error().message.c_str());
    return false;
  }
  if (found->below_cap) {
    const graph::BelowCapTransitions& pool = *found->below_cap;
    const Status st = graph::ApplySecondThreshold(
        &found.value(), graph::ConnectivityThreshold(db, pool.transitions, pool.minimum_cost, found->threshold_used,
                                                     p.window_frames, graph::kAutoSccShare, pool.cap));
    if (!st.ok()) {
      std::fprintf(stderr, "candidate_recall_bench: dense: %s\n", st.error().message.c_str());
      return false;
    }
  }
  *dense = {db->num_frames(), p.takes_per_family, found->threshold_used, found->threshold_mode,
            found->pairs_evaluated, found->seconds, std::move(found->candidates), false};
  if (!cache.empty() && !WriteDense(cache, *dense))
    std::fprintf(stderr, "candidate_recall_bench: could not write %s\n", cache.c_str());
  return true;
}

using Key = std::tuple<int, int, int, int>;  // from clip, from frame, to clip, to frame

// How many dense transitions the candidates hold: exactly, within +-1 frame at both
// ends, by cost (quarters of the threshold) and within one clip.
struct RecallCounts {
  int exact = 0, near = 0;
  int band_all[4] = {0, 0, 0, 0}, band_hit[4] = {0, 0, 0, 0};
  int same_all = 0, same_hit = 0;
};

RecallCounts CountRecall(const DenseResult& dense, const std::set<Key>& found) {
  RecallCounts rc;
  for (const auto& t : dense.transitions) {
    const bool hit_exact = found.count({t.from_clip, t.from_frame, t.to_clip, t.to_frame}) > 0;
    const int band = std::clamp(static_cast<int>(4 * t.cost / dense.threshold), 0, 3);
    ++rc.band_all[band];
    rc.band_hit[band] += hit_exact;
    rc.same_all += t.from_clip == t.to_clip;
    rc.same_hit += t.from_clip == t.to_clip && hit_exact;
    rc.exact += hit_exact;
    bool hit = false;
    for (int a = -1; a <= 1 && !hit; ++a)
      for (int b = -1; b <= 1 && !hit; ++b) hit = found.count({t.from_clip, t.from_frame + a, t.to_clip, t.to_frame + b}) > 0;
    rc.near += hit;
  }
  return rc;
}

int Run(int argc, char** argv) {
  std::filesystem::path data = std::getenv("MOGRAPH_DATA") ? std::getenv("MOGRAPH_DATA") : MOGRAPH_DEFAULT_DATA;
  std::string set = "cmu";
  int knn = graph::BuildParams{}.knn;
  int takes = graph::kDefaultTakesPerFamily;
  std::optional<double> threshold;
  std::filesystem::path cache;
  bool repeat = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--data") data = next();
    else if (a == "--set") set = next();
    else if (a == "--knn") knn = std::atoi(next().c_str());
    else if (a == "--threshold") threshold = std::atof(next().c_str());
    else if (a == "--takes") takes = std::atoi(next().c_str());
    else if (a == "--dense-cache") cache = next();
    else if (a == "--no-repeat") repeat = false;
    else {
      std::fprintf(stderr,
                   "usage: candidate_recall_bench [--data DIR] [--set SUBDIR] [--knn K] [--threshold T] [--takes T] "
                   "[--dense-cache FILE] [--no-repeat]\n");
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
  p.takes_per_family = std::max(0, takes);
  DenseResult dense;
  if (!DenseOf(db, p, cache, &dense)) return 1;
  p.threshold = dense.threshold;
  p.mode = graph::TransitionFinderParams::Mode::kCandidates;
  p.knn = knn;
  auto cand = graph::FindTransitions(*db, p);
  auto again = repeat ? graph::FindTransitions(*db, p) : cand;
  if (!cand.ok() || !again.ok()) {
    std::fprintf(stderr, "candidate_recall_bench: candidates: %s\n",
                 (!cand.ok() ? cand.error() : again.error()).message.c_str());
    return 1;
  }
  auto keys = [](const std::vector<graph::Transition>& ts) {
    std::set<Key> s;
    for (const auto& t : ts) s.insert({t.from_clip, t.from_frame, t.to_clip, t.to_frame});
    return s;
  };
  const std::set<Key> found = keys(cand->candidates);
  const RecallCounts rc = CountRecall(dense, found);
  const int exact = rc.exact, near = rc.near;
  const double nd = std::max<size_t>(1, dense.transitions.size());
  std::printf("%s: %d frames at 30 fps, threshold %.4f (%s), takes per family %d in both modes\n", set.c_str(),
              db->num_frames(), *p.threshold, dense.threshold_mode.c_str(), p.takes_per_family);
  std::printf("| mode | transitions | pairs evaluated | share of dense pairs | wall s |\n|---|---|---|---|---|\n");
  std::printf("| dense%s | %zu | %lld | 100 %% | %.2f |\n", dense.from_cache ? " (cache)" : "", dense.transitions.size(),
              dense.pairs_evaluated, dense.seconds);
  std::printf("| candidates, knn %d | %zu | %lld | %.2f %% | %.2f |\n", knn, cand->candidates.size(), cand->pairs_evaluated,
              100.0 * cand->pairs_evaluated / std::max(1LL, dense.pairs_evaluated), cand->seconds);
  std::printf("recall by cost (quarters of the threshold): %.3f %.3f %.3f %.3f (of %d %d %d %d); within one clip "
              "%.3f (of %d)\n",
              rc.band_hit[0] / std::max(1.0, 1.0 * rc.band_all[0]), rc.band_hit[1] / std::max(1.0, 1.0 * rc.band_all[1]),
              rc.band_hit[2] / std::max(1.0, 1.0 * rc.band_all[2]), rc.band_hit[3] / std::max(1.0, 1.0 * rc.band_all[3]),
              rc.band_all[0], rc.band_all[1], rc.band_all[2], rc.band_all[3],
              rc.same_hit / std::max(1.0, 1.0 * rc.same_all), rc.same_all);
  std::printf("recall %.4f (within +-1 frame %.4f), precision %.4f, two candidate runs identical: %s\n", exact / nd,
              near / nd, exact / std::max<double>(1, cand->candidates.size()),
              !repeat ? "not run" : found == keys(again->candidates) ? "yes" : "no");
  return 0;
}

}  // namespace
}  // namespace mg

int main(int argc, char** argv) { return mg::Run(argc, argv); }
