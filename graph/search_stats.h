// What a walk search did: its effort and why it stopped. Filled by the path search
// (path_search.h) and the constraint search (constraint_search.h), reported in
// SynthesisReport::search (synthesis_request.h).
#pragma once

namespace mg::graph {

struct SearchStats {
  long long expanded = 0;     // best-first search nodes expanded (all rounds); never over max_expansions
  long long greedy_steps = 0; // greedy descent steps (round incumbents, rounds after the budget): not budgeted
  double seconds = 0;         // wall-clock search time
  // A round stopped, or searched at a narrower beam (narrowed_rounds), by deadline_ms /
  // max_expansions: the walk is the best found within them.
  bool deadline_hit = false;
  bool budget_hit = false;
  int rounds = 0;             // horizon rounds (path following) / search passes (constraints)
  // Path following's stall recovery (path_search.h): plain rounds whose plan stood
  // still and were searched again with the long horizon, and the times the walk went
  // back to search a stretch again (a stall found or walked). Each costs a few rounds
  // more: the slowest requests are those with backtracks. 0 for the constraint search.
  int replans = 0;
  int backtracks = 0;
  // Path following: rounds searched at a narrower beam than beam_width because the
  // limits left less than a full round takes (path_search.h; docs/path_search.md,
  // "Short limits"). 0 for the constraint search.
  int narrowed_rounds = 0;
};

}  // namespace mg::graph
