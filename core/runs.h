// Maximal runs of set flags in a per-frame flag array (contact phases, frozen or
// zeroed frames): the one scan that hygiene and foot cleanup share.
#pragma once

#include <vector>

namespace mg::core {

// Frames [begin, end) whose flags are all set; begin < end.
struct Run {
  int begin = 0;
  int end = 0;
};

// The maximal runs of set (non-zero) entries of `flags`, in frame order. `Flags` is any
// sized, indexable container of integers or bools (std::vector<char>, std::vector<uint8_t>).
// No set entries gives no runs; two runs are separated by at least one unset entry.
template <class Flags>
std::vector<Run> RunsOfSet(const Flags& flags) {
  std::vector<Run> runs;
  const int n = static_cast<int>(flags.size());
  for (int f = 0; f < n;) {
    if (!flags[f]) {
      ++f;
      continue;
    }
    int e = f;
    while (e < n && flags[e]) ++e;
    runs.push_back({f, e});
    f = e;
  }
  return runs;
}

}  // namespace mg::core
