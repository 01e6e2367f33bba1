#include "graph/strong_components.h"

#include <limits>
#include <utility>

namespace mg::graph {

int StrongComponents(int n, const std::vector<int>& offsets, const std::vector<int>& targets, std::vector<int>* comp_out) {
  constexpr int kUnset = std::numeric_limits<int>::max();  // not yet in a component
  std::vector<int>& comp = *comp_out;
  comp.assign(n, kUnset);
  std::vector<int> discovered(n, -1), root(n, 0);
  std::vector<int> open;                    // discovered, not yet in a component
  std::vector<std::pair<int, int>> path;    // depth-first path: (vertex, its next out-edge)
  path.reserve(64);
  int time = 0, count = 0;
  auto discover = [&](int v) {
    root[v] = v;
    discovered[v] = time++;
    open.push_back(v);
    path.emplace_back(v, offsets[v]);
  };
  for (int s = 0; s < n; ++s) {
    if (discovered[s] >= 0) continue;
    discover(s);
    while (!path.empty()) {
      const int v = path.back().first;
      const int e = path.back().second;
      if (e < offsets[v + 1]) {
        ++path.back().second;
        if (discovered[targets[e]] < 0) discover(targets[e]);
        continue;
      }
      // v finishes: its root is the least discovered root among its unfinished targets.
      int r = root[v];
      for (int q = offsets[v]; q < offsets[v + 1]; ++q) {
        const int w = targets[q];
        if (comp[w] == kUnset && !(discovered[r] < discovered[root[w]])) r = root[w];
      }
      root[v] = r;
      if (r == v) {
        int w;
        do {
          w = open.back();
          open.pop_back();
          comp[w] = count;
          root[w] = v;
        } while (w != v);
        ++count;
      }
      path.pop_back();
    }
  }
  return count;
}

}  // namespace mg::graph
