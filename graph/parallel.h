// Parallel loops over independent items, on oneTBB (one arena per loop, so a
// thread-count option is a hard cap). Every loop of the library that splits work over
// threads goes through here; results that must not depend on the thread count are
// stored by item or combined order-free (min, sums, sorted afterwards) by the caller.
#pragma once

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <map>
#include <memory>
#include <cstddef>
#include <thread>

namespace mg::graph {

// One piece of a ParallelFor: items [begin, end), run by the thread in `slot`.
struct ParallelChunk {
  size_t begin = 0, end = 0;
  // The running thread's index in the loop's arena, in [0, max_threads): two chunks
  // running at the same time never share it, so per-slot scratch and partial results
  // (arrays of max_threads entries) need no lock.
  int slot = 0;
  // The thread that called ParallelFor runs this chunk (progress callbacks that are
  // only safe on the caller's thread).
  bool on_caller = false;
};

namespace detail {
// How many chunks of ParallelFor loops this thread is running (nested ones count).
inline int& ChunksRunning() {
  thread_local int running = 0;
  return running;
}

// The chunks of [0, n) on the current arena's threads (ParallelFor, NestedParallelFor);
// `caller`: the thread that called them (ParallelChunk::on_caller).
template <class Body>
void RunChunks(size_t n, size_t grain, std::thread::id caller, const Body& body) {
  tbb::parallel_for(
      tbb::blocked_range<size_t>(0, n, std::max<size_t>(grain, 1)),
      [&](const tbb::blocked_range<size_t>& r) {
        struct Running {
          Running() { ++ChunksRunning(); }
          ~Running() { --ChunksRunning(); }
        } running;
        body(ParallelChunk{r.begin(), r.end(), tbb::this_task_arena::current_thread_index(),
                           std::this_thread::get_id() == caller});
      },
      tbb::simple_partitioner());
}

// The calling thread's arena of `threads` threads, kept from loop to loop: TBB's
// workers join an arena they have just worked in within ~0.05 ms, a fresh one often
// only after milliseconds (so a loop of a few milliseconds ran on its caller alone).
// Per calling thread, so that loops called at the same time from different threads
// keep their own caps.
inline tbb::task_arena& KeptArena(int threads) {
  thread_local std::map<int, std::unique_ptr<tbb::task_arena>> arenas;
  std::unique_ptr<tbb::task_arena>& a = arenas[threads];
  if (!a) a = std::make_unique<tbb::task_arena>(threads);
  return *a;
}
}  // namespace detail

// Calls body(chunk) for chunks covering [0, n) exactly once each, on at most
// max_threads threads (the caller's among them; < 1 counts as 1). Chunks hold at most
// `grain` items (>= 1); they are handed out as threads free up, so which thread runs
// which item varies from run to run. Returns when every chunk has run; a body that
// wants to stop early (cancellation) returns at once from the chunks left.
template <class Body>
void ParallelFor(int max_threads, size_t n, size_t grain, const Body& body) {
  if (n == 0) return;
  const std::thread::id caller = std::this_thread::get_id();
  const int threads = std::max(1, max_threads);
  if (detail::ChunksRunning() == 0) {  // a loop of its own: the caller's kept arena
    detail::KeptArena(threads).execute([&] { detail::RunChunks(n, grain, caller, body); });
    return;
  }
  // Inside a chunk of another loop: a fresh arena, so that this thread, while it waits
  // for the inner chunks, cannot take up chunks of the outer loop (which would share
  // its slot).
  tbb::task_arena arena(threads);
  arena.execute([&] { detail::RunChunks(n, grain, caller, body); });
}

// ParallelFor for a loop inside the body of another: called on a thread of a loop's
// arena, its chunks go to that arena (the enclosing loop's threads and cap), so a thread
// that has finished the outer items helps with the inner ones (a fresh arena would
// leave the inner loop to its caller: the other threads wait in the outer one). Called
// outside any loop it is ParallelFor(max_threads, ...). slot: the thread's index in the
// enclosing arena.
template <class Body>
void NestedParallelFor(int max_threads, size_t n, size_t grain, const Body& body) {
  if (tbb::this_task_arena::current_thread_index() == tbb::task_arena::not_initialized) {
    ParallelFor(max_threads, n, grain, body);
    return;
  }
  if (n == 0) return;
  detail::RunChunks(n, grain, std::this_thread::get_id(), body);
}

}  // namespace mg::graph
