// Step latency of interactive motion-matching sessions (server/session_store.h):
// S sessions (default 8) on the cmu/ graph, each stepped by its own thread for
// N steps (default 200) of F frames (default 1, a 30 Hz client asking for the
// next frame; --frames 3 for 10 Hz), the desired velocity turning slowly
// (1.2 m/s, heading changing by 45 deg/s, a different start per session).
// Prints the latency percentiles of one step (the SessionStore::Step call: the
// matcher's frames, not the HTTP and JSON around them) over all sessions.
//
// Graph: --graph FILE or $MOGRAPH_GRAPH, else built from $MOGRAPH_DATA/cmu.
// Run:  build/bench/session_bench --graph cmu.graph [--sessions 8] [--steps 200] [--frames 1]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "bench_graph.h"
#include "server/session_store.h"

namespace mg {
namespace {

int Run(int argc, char** argv) {
  std::string graph_file;
  int sessions = 8, steps = 200, frames = 1;
  double upm = 17.73;
  for (int i = 1; i < argc; ++i) {
    auto next = [&] { return i + 1 < argc ? argv[++i] : (char*)"0"; };
    if (std::strcmp(argv[i], "--graph") == 0) graph_file = next();
    else if (std::strcmp(argv[i], "--sessions") == 0) sessions = std::atoi(next());
    else if (std::strcmp(argv[i], "--steps") == 0) steps = std::atoi(next());
    else if (std::strcmp(argv[i], "--frames") == 0) frames = std::atoi(next());
    else if (std::strcmp(argv[i], "--units-per-metre") == 0) upm = std::atof(next());
    else {
      std::fprintf(stderr, "usage: session_bench [--graph FILE] [--sessions S] [--steps N] [--frames F]\n");
      return 2;
    }
  }
  auto loaded = bench::LoadOrBuildBenchGraph(graph_file);
  if (!loaded.ok()) {
    std::fprintf(stderr, "session_bench: %s\n", loaded.error().message.c_str());
    return 1;
  }
  const graph::ServingGraphPtr serving = loaded.value();
  const graph::MotionGraph* g = &serving->graph();
  if (!serving->matching()) {
    std::fprintf(stderr, "session_bench: the graph cannot be matched\n");
    return 1;
  }
  server::SessionStore store;
  std::vector<std::string> ids;
  for (int s = 0; s < sessions; ++s) {
    const int node = (s * 7919) % g->num_nodes();
    auto id = store.Create("g", serving, g->node(node).clip, g->node(node).frame, {}, {});
    if (!id.ok()) {
      std::fprintf(stderr, "session_bench: %s\n", id.error().message.c_str());
      return 1;
    }
    ids.push_back(*id);
  }
  std::vector<std::vector<double>> lat(sessions);
  const double dt = g->database().frame_time;
  std::vector<std::thread> threads;
  const auto t0 = std::chrono::steady_clock::now();
  for (int s = 0; s < sessions; ++s)
    threads.emplace_back([&, s] {
      for (int k = 0; k < steps; ++k) {
        const double h = s + 0.785 * k * frames * dt;
        server::StepInput in;
        in.velocity = 1.2 * upm * Eigen::Vector2d(std::sin(h), std::cos(h));
        in.frames = frames;
        const auto a = std::chrono::steady_clock::now();
        auto r = store.Step("g", ids[s], in);
        const auto b = std::chrono::steady_clock::now();
        if (!r.ok()) std::fprintf(stderr, "step failed: %s\n", r.error().message.c_str());
        lat[s].push_back(std::chrono::duration<double, std::milli>(b - a).count());
      }
    });
  for (auto& t : threads) t.join();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::vector<double> all;
  for (auto& v : lat) all.insert(all.end(), v.begin(), v.end());
  std::sort(all.begin(), all.end());
  auto pct = [&](double p) { return all[std::min(all.size() - 1, static_cast<size_t>(p * all.size()))]; };
  std::printf("%d sessions x %d steps of %d frame(s) on %u hardware threads, %.2f s wall: step latency ms p50 %.3f p90 %.3f "
              "p99 %.3f max %.3f\n",
              sessions, steps, frames, std::thread::hardware_concurrency(), wall, pct(0.5), pct(0.9), pct(0.99), all.back());
  return 0;
}

}  // namespace
}  // namespace mg

int main(int argc, char** argv) { return mg::Run(argc, argv); }
