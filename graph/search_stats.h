// What a walk search did: its effort and why it stopped. Filled by the path search
// (path_search.h) and the constraint search (constraint_search.h), reported in
// SynthesisReport::search (synthesis_request.h).
#pragma once

namespace mg::graph {

struct SearchStats {
  long long expanded = 0;     // best-first search nodes expanded (all rounds); never over max_expansions
  long long greedy_steps = 0; // greedy descent steps (round incumbents, rounds after the budget): not budgeted
  double seconds = 0;         // wall-clock search time
  bool deadline_hit = false;  // stopped by deadline_ms: the walk is the best found so far
  bool budget_hit = false;    // stopped by max_expansions: the walk is the best found so far
  int rounds = 0;             // horizon rounds (path following) / search passes (constraints)
  // Path following's stall recovery (path_search.h): plain rounds whose plan stood
  // still and were searched again with the long horizon, and the times the walk went
  // back to search a stretch again (a stall found or walked). Each costs a few rounds
  // more: the slowest requests are those with backtracks. 0 for the constraint search.
  int replans = 0;
  int backtracks = 0;
};

}  // namespace mg::graph
