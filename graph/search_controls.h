// The path search's per-request controls: how far each round looks and how much
// of it is kept, how long and how much the whole search may work, and the seed
// of its tie-breaks. One definition for the search's options (PathSearchOptions,
// path_search.h) and the synthesis request (SynthesisRequest, which Synthesize
// passes on to the search).
#pragma once

#include <cstdint>

namespace mg::graph {

struct SearchControls {
  // Optimisation horizon, seconds: each round scores walk extensions over the
  // next H = round(horizon_s / frame time) output frames (at least 1). Requests:
  // (0, kMaxHorizonS].
  double horizon_s = 3.0;
  // Seconds of each round's best extension kept before the next round starts
  // (C = round(commit_s / frame time) frames, clamped to 1..H). Requests:
  // (0, horizon_s].
  double commit_s = 1.0;
  // Wall-clock deadline of the whole search, milliseconds, shared out over the
  // rounds; a round it stops keeps its best so far. <= 0: none (the search);
  // requests must give > 0 (the server caps it; Synthesize deducts the time
  // spent before the search).
  int deadline_ms = 2000;
  // Node expansions the whole search may make (best-first or exhaustive; greedy
  // descents are counted apart). <= 0: none (the search); requests must give > 0.
  long long max_expansions = 2'000'000;
  // Seeds the tie-break between equally scored edges: the same seed, graph and
  // problem give the same walk (unless the deadline stops a round).
  uint64_t seed = 0;
};

}  // namespace mg::graph
