// Synthesis quality on the real clips (docs/quality.md): for a fixed set of floor
// paths, synthesize a walk (graph/synthesis.h Synthesize, default request
// settings) and measure the output with graph/motion_quality.h against the
// graph's own source clips (the database, at the same working frame rate).
//
// Paths, in metres converted to file units (--units-per-metre, default 17.73 for
// the CMU skeleton units: 1 unit ~ 0.0564 m, data README), all starting at the
// origin heading +Z:
//   straight  10 m along +Z
//   turn90    5 m along +Z, a sharp 90-degree corner, 5 m along +X
//   s_curve   a 90-degree arc of radius 3 m turning towards +X, then one turning back
//   circle    a full circle of radius 3 m (closed: it ends where it starts)
//
// Figures per path: frames, duration, transitions used, search statistics and
// wall time (search + render), path deviation (graph::MeasurePathDeviation: mean
// and max distance to the tracked projection on the polyline, in body lengths =
// Skeleton::CharacteristicLength; progress), foot skate (graph::MeasureFootSkate,
// mean and p95 in file units per second) with and without foot cleanup, the
// largest joint acceleration (file units / s^2) and the largest floor step of the
// travel joint. Source figures: the same metrics pooled over every database clip.
//
// Graph: $MOGRAPH_GRAPH or --graph FILE (a saved graph, graph_file.h), else
// built from $MOGRAPH_DATA/cmu (--data DIR; --set SUBDIR for another folder, e.g.
// cmu_daz with --units-per-metre 100) with default BuildParams (timed).
//
// Run:  build/bench/synth_quality_bench [--graph FILE] [--data DIR] [--set SUBDIR] [--deadline-ms N]
//                                       [--units-per-metre U] [--save FILE] [--verbose]
//                                       [--horizon-s S] [--commit-s S] [--blends] [--stroke SPACING:JITTER]
//                                       [--cleanup-share]
// (--horizon-s / --commit-s: the request's search horizon and commit, to compare settings;
// --verbose: where each output's acceleration peak is, and the walk around it, on stderr;
// --stroke 4:1: the suite's paths resampled every 4 cm with 1 cm of jitter, as a hand draws them;
// --blends: every kept transition's blend against its sources, PrintBlendVisibility;
// --cleanup-share: each suite request also without the foot cleanup (twice the time), PrintCleanupShare)
// Prints a Markdown table (the one in docs/quality.md) and exits 0 when every
// path was synthesized (targets are reported, not enforced).
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "graph/graph_builder.h"
#include "graph/graph_file.h"
#include "core/floor_transform.h"
#include "graph/motion_quality.h"
#include "graph/path_fitting.h"
#include "graph/search_tables.h"
#include "graph/synthesis.h"
#include "graph/walk.h"
#include "graph/walk_renderer.h"
#include "path_suite.h"

namespace mg {
namespace {

using Clock = std::chrono::steady_clock;
using Eigen::Vector2d;
using bench::NamedPath;
using bench::NamedPaths;
using bench::Suite;
using bench::SuitePath;

double Seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double x = q * (v.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(x));
  const size_t j = std::min(v.size() - 1, i + 1);
  return v[i] + (x - i) * (v[j] - v[i]);
}

double PolylineLength(const std::vector<Vector2d>& p) {
  double l = 0;
  for (size_t i = 1; i < p.size(); ++i) l += (p[i] - p[i - 1]).norm();
  return l;
}

const char* Check(bool ok) { return ok ? "yes" : "**no**"; }

// CPU time of the calling thread, seconds (on a loaded machine it counts the
// synthesis's own work, not the time it waited for a core).
double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

// One synthesis of a suite path: the figures the suite reports.
struct SuiteResult {
  bool ok = false;
  std::string error;
  int frames = 0;
  double seconds = 0, wall_s = 0, search_s = 0;
  double cpu_s = 0;            // this thread's CPU time for the Synthesize call (less load-dependent than wall_s)
  long long expanded = 0;      // search expansions (load-independent work)
  int replans = 0, backtracks = 0;  // the search's stall recovery (SearchStats)
  bool deadline_hit = false;
  int transitions = 0;
  graph::PathFittingReport fitting;
  graph::MotionQuality q;
  graph::MotionQuality q_unfitted;  // the same walk rendered without path fitting (foot cleanup on)
  bool has_uncleaned = false;       // --cleanup-share: q_uncleaned holds
  graph::MotionQuality q_uncleaned; // the same request with foot_cleanup = false (the same walk, fitted, not cleaned)
  // --cleanup-share, the stages' shares: the same walk not cleaned, rendered without fitting
  // (raw), and fitted without the fitting's acceleration guard: with only its translation d
  // (heading offsets 0), only its heading offsets phi (turned about the travel joint, d = 0)
  // and both; largest joint acceleration u/s^2, and
  // whether the peak of raw / of the fitted walk is on a transition's blended frame.
  double acc_raw = 0, acc_d_only = 0, acc_phi_only = 0, acc_fit_check = 0;
  bool raw_peak_blend = false, fit_peak_blend = false;
};

// The largest floor step inside the graph's clip edges (as graph/synthesis.cc gives the
// fitting's max_step), file units.
double LargestClipStep(const graph::MotionGraph& g) {
  double m = 0;
  for (int e = 0; e < g.num_edges(); ++e) {
    const graph::Edge& ed = g.edge(e);
    if (ed.kind != graph::EdgeKind::kClip) continue;
    const auto s = g.samples(ed);
    for (size_t i = 1; i < s.size(); ++i) m = std::max(m, (s[i].position - s[i - 1].position).norm());
  }
  return m;
}

// SuiteResult's stage shares (acc_raw ... fit_peak_blend) for the walk of `res`.
void StageShares(const graph::MotionGraph& g, const graph::SynthesisRequest& req, const graph::SynthesisResult& res,
                 SuiteResult* r) {
  const graph::MotionDatabase& db = g.database();
  graph::RenderOptions ro;
  ro.foot_cleanup = false;
  ro.max_frames = res.report.frames;
  auto render = [&](const std::vector<core::FloorTransform>* c, bool* blend) {
    ro.corrections = c;
    auto out = graph::RenderWalkDetailed(g, res.walk, ro);
    if (!out.ok()) return -1.0;
    const graph::Acceleration a = graph::MeasureJointAcceleration(out->motion);
    if (blend && a.max_frame >= 0 && a.max_frame < static_cast<int>(out->origins.size()))
      *blend = out->origins[a.max_frame].weight_b > 0;
    return a.max;
  };
  r->acc_raw = render(nullptr, &r->raw_peak_blend);
  std::vector<graph::FloorSample> samples = graph::WalkFloorSamples(g, res.walk);
  if (static_cast<int>(samples.size()) > res.report.frames) samples.resize(res.report.frames);
  graph::PathFittingOptions fo = graph::SynthesisOptions{}.fitting;
  fo.limit_acceleration = false;  // the fitting's own share, before its acceleration guard
  if (fo.max_step <= 0) fo.max_step = LargestClipStep(g) * (1 - 1e-6);
  auto fit = graph::FitPath(samples, req.path, db.frame_time, db.skeleton->CharacteristicLength(), fo);
  if (!fit.ok()) return;
  r->acc_fit_check = render(&fit->corrections, &r->fit_peak_blend);
  std::vector<core::FloorTransform> d_only = fit->corrections, phi_only = fit->corrections;
  for (size_t f = 0; f < samples.size() && f < d_only.size(); ++f) {
    const Vector2d x = samples[f].position, y = core::Apply(fit->corrections[f], x);
    d_only[f] = core::FloorTransform{0, y.x() - x.x(), y.y() - x.y()};
    const Vector2d rx = core::Apply(core::FloorTransform{phi_only[f].theta, 0, 0}, x);
    phi_only[f] = core::FloorTransform{phi_only[f].theta, x.x() - rx.x(), x.y() - rx.y()};
  }
  r->acc_d_only = render(&d_only, nullptr);
  r->acc_phi_only = render(&phi_only, nullptr);
}

SuiteResult RunOne(const graph::ServingGraph& serving, const graph::SynthesisRequest& req, bool cleanup_share) {
  const graph::MotionGraph& g = serving.graph();
  SuiteResult r;
  const auto s0 = Clock::now();
  const double c0 = ThreadCpuSeconds();
  auto res = graph::Synthesize(serving, req, graph::SynthesisOptions{});
  r.cpu_s = ThreadCpuSeconds() - c0;
  r.wall_s = Seconds(s0, Clock::now());  // server-side: validation, search, render, foot cleanup, report
  if (!res.ok()) {
    r.error = res.error().message;
    return r;
  }
  r.ok = true;
  r.frames = res->motion.num_frames();
  r.seconds = res->motion.duration();
  r.search_s = res->report.search.seconds;
  r.expanded = res->report.search.expanded;
  r.replans = res->report.search.replans;
  r.backtracks = res->report.search.backtracks;
  r.deadline_hit = res->report.search.deadline_hit;
  r.transitions = res->report.transitions_used;
  r.fitting = res->report.fitting;
  r.q = graph::MeasureQuality(res->motion, g.database().travel, req.path);
  graph::RenderOptions ro;
  ro.foot_cleanup = req.foot_cleanup;
  ro.max_frames = res->report.frames;
  ro.fps = req.fps;
  auto plain = graph::RenderWalk(g, res->walk, ro);
  if (plain.ok()) r.q_unfitted = graph::MeasureQuality(*plain, g.database().travel, req.path);
  if (cleanup_share && req.foot_cleanup) {
    // The cleanup runs after the search and the fitting: the same request without it is the
    // same walk, fitted and not cleaned (unless a search deadline cuts it differently).
    graph::SynthesisRequest raw = req;
    raw.foot_cleanup = false;
    auto un = graph::Synthesize(serving, raw, graph::SynthesisOptions{});
    if (un.ok() && un->motion.num_frames() == r.frames) {
      r.has_uncleaned = true;
      r.q_uncleaned = graph::MeasureQuality(un->motion, g.database().travel, req.path);
    }
    StageShares(g, req, *res, &r);
  }
  return r;
}

// --cleanup-share: per suite path, the walk with the foot cleanup against the same walk
// without it: largest joint acceleration (u/s^2) and skate mean (u/s).
struct CleanupShare {
  std::vector<size_t> path;
  std::vector<double> acc, acc0, skate, skate0;
  std::vector<SuiteResult> stages;  // the stage shares (SuiteResult::acc_raw ...)
};

void PrintCleanupShare(const CleanupShare& c, const graph::Acceleration& src_acc) {
  if (c.path.empty()) return;
  std::printf("\n### The foot cleanup's share (--cleanup-share)\n\n");
  std::printf("| # | max accel u/s^2 cleaned (not) | ratio | skate mean u/s cleaned (not) | not cleaned: no fitting / unguarded "
              "fitting d only / phi only / both (peak on a blend: raw, unguarded fitted) |\n|---|---|---|---|---|\n");
  int over2 = 0, raised = 0, over_src = 0, over_src0 = 0;
  double worst = 0, skate_sum = 0, skate0_sum = 0;
  for (size_t i = 0; i < c.path.size(); ++i) {
    const double ratio = c.acc[i] / std::max(c.acc0[i], 1e-9);
    const SuiteResult& st = c.stages[i];
    std::printf("| %zu | %.1f (%.1f) | %.2f | %.2f (%.2f) | %.1f / %.0f / %.0f / %.0f (%s, %s) |\n", c.path[i], c.acc[i],
                c.acc0[i], ratio, c.skate[i], c.skate0[i], st.acc_raw, st.acc_d_only, st.acc_phi_only, st.acc_fit_check,
                st.raw_peak_blend ? "blend" : "clip", st.fit_peak_blend ? "blend" : "clip");
    over2 += ratio > 2;
    raised += ratio > 1 + 1e-9;
    over_src += c.acc[i] > src_acc.max;
    over_src0 += c.acc0[i] > src_acc.max;
    worst = std::max(worst, ratio);
    skate_sum += c.skate[i];
    skate0_sum += c.skate0[i];
  }
  double raw = 0, d_only = 0, phi_only = 0, both = 0;
  int raw_blend = 0, fit_blend = 0, fit_raised = 0;
  for (const SuiteResult& st : c.stages) {
    raw = std::max(raw, st.acc_raw);
    d_only = std::max(d_only, st.acc_d_only);
    phi_only = std::max(phi_only, st.acc_phi_only);
    both = std::max(both, st.acc_fit_check);
    raw_blend += st.raw_peak_blend;
    fit_blend += st.fit_peak_blend;
    fit_raised += st.acc_fit_check > st.acc_raw * (1 + 1e-9);
  }
  std::printf("\nStages, not cleaned, largest over the walks (u/s^2): no fitting %.0f; the fitting without its "
              "acceleration guard: d only %.0f, phi only %.0f, both %.0f (sources' %.0f; it raised the peak on %d of %zu "
              "walks); peak on a blended frame: %d unfitted, %d unguarded fitted\n",
              raw, d_only, phi_only, both, src_acc.max, fit_raised, c.stages.size(), raw_blend, fit_blend);
  const double n = static_cast<double>(c.path.size());
  std::printf("\nCleanup share over %zu walks: cleaned peak > 2x the uncleaned walk's on %d, above it on %d (largest "
              "ratio %.2f); above the sources' largest (%.0f u/s^2) on %d cleaned, %d uncleaned; skate mean over the walks "
              "%.3f u/s cleaned, %.3f not\n",
              c.path.size(), over2, raised, worst, src_acc.max, over_src, over_src0, skate_sum / n, skate0_sum / n);
}

// The suite's per-path figures, in path order (failed paths left out), with path
// fitting and (the *0 lists) without it.
struct SuiteTotals {
  std::vector<double> means, maxes, progress, skate, accel, rt, rt_cpu;
  std::vector<double> means0, maxes0, progress0, skate0, accel0;
  std::vector<std::string> kinds;  // per path: its kind
  long long expanded = 0;
  double output_s = 0;
  int deadline_hits = 0;

  void Add(const std::string& kind, const SuiteResult& r, double realtime) {
    const graph::MotionQuality& q0 = r.q_unfitted;
    kinds.push_back(kind);
    means0.push_back(q0.path.mean_bl);
    maxes0.push_back(q0.path.max_bl);
    progress0.push_back(q0.path.progress);
    skate0.push_back(q0.skate.mean);
    accel0.push_back(q0.acceleration.max);
    means.push_back(r.q.path.mean_bl);
    maxes.push_back(r.q.path.max_bl);
    progress.push_back(r.q.path.progress);
    skate.push_back(r.q.skate.mean);
    accel.push_back(r.q.acceleration.max);
    rt.push_back(realtime);
    rt_cpu.push_back(r.seconds / std::max(r.cpu_s, 1e-9));
    expanded += r.expanded;
    output_s += r.seconds;
    deadline_hits += r.deadline_hit;
  }
};

double Average(const std::vector<double>& v) {
  double t = 0;
  for (double x : v) t += x;
  return t / v.size();
}

// Without path fitting: the summary line, and per kind with fitting (without).
void PrintUnfittedAndKinds(const SuiteTotals& t, const std::vector<SuitePath>& paths) {
  int over0 = 0;
  for (double v : t.means0) over0 += v > 0.1;
  std::printf("\nWithout path fitting: per-path mean deviation mean %.3f bl, p90 %.3f bl, max %.3f bl (%d paths over "
              "0.1 bl); largest per-frame deviation %.3f bl; min progress %.3f; skate mean largest %.2f u/s (median "
              "%.2f); largest acceleration %.0f u/s^2\n",
              Average(t.means0), Quantile(t.means0, 0.9), Quantile(t.means0, 1.0), over0, Quantile(t.maxes0, 1.0),
              Quantile(t.progress0, 0.0), Quantile(t.skate0, 1.0), Quantile(t.skate0, 0.5), Quantile(t.accel0, 1.0));
  std::vector<std::string> kinds;
  for (const SuitePath& p : paths)
    if (std::find(kinds.begin(), kinds.end(), p.kind) == kinds.end()) kinds.push_back(p.kind);
  std::printf("\n| kind | paths | mean dev bl | max of mean dev bl | min progress |\n|---|---|---|---|---|\n");
  for (const std::string& k : kinds) {
    std::vector<double> m, m0, pr, pr0;
    for (size_t j = 0; j < t.means.size(); ++j) {
      if (t.kinds[j] != k) continue;
      m.push_back(t.means[j]);
      m0.push_back(t.means0[j]);
      pr.push_back(t.progress[j]);
      pr0.push_back(t.progress0[j]);
    }
    if (m.empty()) continue;
    std::printf("| %s | %zu | %.3f (%.3f) | %.3f (%.3f) | %.3f (%.3f) |\n", k.c_str(), m.size(), Average(m), Average(m0),
                Quantile(m, 1.0), Quantile(m0, 1.0), Quantile(pr, 0.0), Quantile(pr0, 0.0));
  }
}

// With path fitting: the summary, the search work and the targets.
void PrintSuiteSummary(const SuiteTotals& t, const graph::FootSkate& src_skate, const graph::Acceleration& src_acc) {
  const double mean_of_means = Average(t.means);
  const double p90 = Quantile(t.means, 0.9), worst = Quantile(t.means, 1.0);
  const double min_progress = Quantile(t.progress, 0.0), max_skate = Quantile(t.skate, 1.0), max_acc = Quantile(t.accel, 1.0);
  const double min_rt = Quantile(t.rt, 0.0);
  int over = 0;
  for (double v : t.means) over += v > 0.1;
  std::printf("\nWith path fitting: summary over %zu paths (per-path mean deviation): mean %.3f bl, p90 %.3f bl, max %.3f bl "
              "(%d paths over 0.1 bl); largest per-frame deviation %.3f bl; min progress %.3f; "
              "skate mean largest %.2f u/s (median %.2f); largest acceleration %.0f u/s^2; realtime x min %.0f "
              "(median %.0f); %d deadline hits\n\n",
              t.means.size(), mean_of_means, p90, worst, over, Quantile(t.maxes, 1.0), min_progress, max_skate,
              Quantile(t.skate, 0.5), max_acc, min_rt, Quantile(t.rt, 0.5), t.deadline_hits);
  std::printf("Search work (load-independent): %lld expansions over %.1f s of output (%.0f per output second); "
              "realtime x by the thread's CPU time: min %.0f (median %.0f)\n\n",
              t.expanded, t.output_s, t.expanded / std::max(t.output_s, 1e-9), Quantile(t.rt_cpu, 0.0),
              Quantile(t.rt_cpu, 0.5));
  std::printf("| target | value | met |\n|---|---|---|\n");
  std::printf("| mean deviation <= 0.05 bl | %.3f | %s |\n", mean_of_means, Check(mean_of_means <= 0.05));
  std::printf("| p90 deviation <= 0.08 bl | %.3f | %s |\n", p90, Check(p90 <= 0.08));
  std::printf("| max deviation <= 0.15 bl | %.3f | %s |\n", worst, Check(worst <= 0.15));
  std::printf("| progress >= 0.98 on every path | min %.3f | %s |\n", min_progress, Check(min_progress >= 0.98));
  std::printf("| skate <= sources' mean (%.2f u/s) on every path | max %.2f | %s |\n", src_skate.mean, max_skate,
              Check(max_skate <= src_skate.mean));
  std::printf("| acceleration <= sources' max (%.0f u/s^2) | max %.0f | %s |\n", src_acc.max, max_acc,
              Check(max_acc <= src_acc.max));
  std::printf("| synthesis >= 100x real time on every path | min %.0f | %s |\n", min_rt, Check(min_rt >= 100));
}

// Runs the suite; prints the per-path table, the summary and the targets.
// Returns the number of failed syntheses.
int RunSuite(const graph::ServingGraph& serving, const graph::SynthesisRequest& base, const std::vector<SuitePath>& paths,
             uint64_t seed, double upm, int deadline_ms, bool cleanup_share,
             const graph::FootSkate& src_skate, const graph::Acceleration& src_acc) {
  std::printf("\n## Random path suite (seed %llu, %zu paths)\n\n", static_cast<unsigned long long>(seed), paths.size());
  std::printf("Deadline %d ms. Path fitting on (the default); in parentheses the same walk rendered without it "
              "(path_fitting = false gives that walk: fitting runs after the search). synth ms: the whole "
              "Synthesize call (validation, search, fitting, render with foot cleanup, report).\n\n",
              deadline_ms);
  std::printf("| # | kind | path | length m | frames | s | transitions | deadline hit | synth ms | realtime x | "
              "cpu ms | expanded | mean dev bl | max dev bl | progress | skate mean u/s | max accel u/s^2 | fit offset bl | fit speed change | stall replans / backtracks |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  SuiteTotals totals;
  CleanupShare share;
  int failures = 0;
  for (size_t i = 0; i < paths.size(); ++i) {
    const SuitePath& p = paths[i];
    graph::SynthesisRequest req = base;
    req.path = p.points;
    req.deadline_ms = deadline_ms;
    const SuiteResult r = RunOne(serving, req, cleanup_share);
    if (!r.ok) {
      std::printf("| %zu | %s | %s | %.1f | failed: %s |\n", i, p.kind.c_str(), p.what.c_str(),
                  PolylineLength(p.points) / upm, r.error.c_str());
      ++failures;
      continue;
    }
    const double realtime = r.seconds / std::max(r.wall_s, 1e-9);
    const graph::MotionQuality& q0 = r.q_unfitted;
    std::printf("| %zu | %s | %s | %.1f | %d | %.1f | %d | %s | %.0f | %.0f | %.0f | %lld | %.3f (%.3f) | %.3f (%.3f) | "
                "%.3f (%.3f) | %.2f (%.2f) | %.0f (%.0f) | %.3f | %.3f | %d / %d |\n",
                i, p.kind.c_str(), p.what.c_str(), PolylineLength(p.points) / upm, r.frames, r.seconds, r.transitions,
                r.deadline_hit ? "**yes**" : "no", 1000 * r.wall_s, realtime, 1000 * r.cpu_s, r.expanded, r.q.path.mean_bl,
                q0.path.mean_bl, r.q.path.max_bl, q0.path.max_bl, r.q.path.progress, q0.path.progress, r.q.skate.mean,
                q0.skate.mean, r.q.acceleration.max, q0.acceleration.max, r.fitting.max_offset_bl,
                r.fitting.max_speed_change, r.replans, r.backtracks);
    std::fflush(stdout);
    totals.Add(p.kind, r, realtime);
    if (r.has_uncleaned) {
      share.path.push_back(i);
      share.acc.push_back(r.q.acceleration.max);
      share.acc0.push_back(r.q_uncleaned.acceleration.max);
      share.skate.push_back(r.q.skate.mean);
      share.skate0.push_back(r.q_uncleaned.skate.mean);
      share.stages.push_back(r);
    }
  }
  if (totals.means.empty()) return failures;
  PrintUnfittedAndKinds(totals, paths);
  PrintSuiteSummary(totals, src_skate, src_acc);
  PrintCleanupShare(share, src_acc);
  return failures;
}

// Per kept transition, whether its blend shows: the largest joint acceleration of the
// rendered blend (Kovar's blend over the transition's window, no foot cleanup; from the
// frame before it to the frame after) against the largest of the source frames it
// blends (A's and B's windows, one frame of context each side), as a ratio. A ratio
// near 1 is a blend no rougher than its sources. By cost band (bl), with the windows'
// lengths (blend_window.h: longer for costlier transitions).
void PrintBlendVisibility(const graph::MotionGraph& g) {
  const graph::MotionDatabase& db = g.database();
  struct Row {
    double cost, ratio, blend;
    int window;
  };
  std::vector<Row> rows;
  int skipped = 0;
  for (int e = 0; e < g.num_edges(); ++e) {
    const graph::Edge& te = g.edge(e);
    if (te.kind != graph::EdgeKind::kTransition) continue;
    int in = -1, out = -1;
    for (int id : g.in_edges(te.source))
      if (g.edge(id).kind == graph::EdgeKind::kClip) in = id;
    for (int id : g.out_edges(te.target))
      if (g.edge(id).kind == graph::EdgeKind::kClip) out = id;
    if (in < 0 || out < 0) {
      ++skipped;
      continue;
    }
    graph::Walk w;
    w.start_node = g.edge(in).source;
    w.edges = {in, e, out};
    graph::RenderOptions ro;
    ro.foot_cleanup = false;
    auto r = graph::RenderWalkDetailed(g, w, ro);
    if (!r.ok()) {
      ++skipped;
      continue;
    }
    const graph::Transition& t = g.transitions()[te.transition];
    const int L = t.window, n_in = g.edge(in).num_frames;
    const core::Motion& A = db.clips[t.from_clip];
    const core::Motion& B = db.clips[t.to_clip];
    const double blend = graph::MeasureJointAcceleration(r->motion.Slice(n_in - 1, n_in + L + 1)).max;
    const double src = std::max(
        graph::MeasureJointAcceleration(A.Slice(std::max(0, t.from_frame - 1), std::min(A.num_frames(), t.from_frame + L + 1))).max,
        graph::MeasureJointAcceleration(B.Slice(std::max(0, t.to_frame - L), std::min(B.num_frames(), t.to_frame + 2))).max);
    rows.push_back({t.cost, src > 0 ? blend / src : 0.0, blend, L});
  }
  std::printf("Blend visibility (every kept transition, rendered alone: largest joint acceleration of the blend "
              "/ largest of the source frames it blends; %zu transitions, %d without a clip edge on both sides)\n\n",
              rows.size(), skipped);
  std::printf("| cost bl | transitions | window frames (min-max) | ratio median | ratio p90 | ratio p99 | ratio max | blend accel p90 u/s^2 |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  const double edges[] = {0, 0.03, 0.045, 0.06, 0.075, 0.09, 1e9};
  for (size_t b = 0; b + 1 < std::size(edges); ++b) {
    std::vector<double> ratio, blend;
    int wmin = 1 << 30, wmax = 0;
    for (const Row& row : rows)
      if (row.cost > edges[b] && row.cost <= edges[b + 1]) {
        ratio.push_back(row.ratio);
        blend.push_back(row.blend);
        wmin = std::min(wmin, row.window);
        wmax = std::max(wmax, row.window);
      }
    if (ratio.empty()) continue;
    std::sort(ratio.begin(), ratio.end());
    std::sort(blend.begin(), blend.end());
    auto q = [](const std::vector<double>& v, double p) { return v[static_cast<size_t>(p * (v.size() - 1))]; };
    if (edges[b + 1] > 1) std::printf("| over %.3f ", edges[b]);
    else std::printf("| %.3f-%.3f ", edges[b], edges[b + 1]);
    std::printf("| %zu | %d-%d | %.2f | %.2f | %.2f | %.2f | %.0f |\n", ratio.size(), wmin, wmax, q(ratio, 0.5),
                q(ratio, 0.9), q(ratio, 0.99), ratio.back(), q(blend, 0.9));
  }
  std::printf("\n");
}

// The command line (usage in the header comment).
struct BenchArgs {
  std::string graph_file, save_file, set = "cmu";
  std::filesystem::path data;
  int deadline_ms = -1;
  double upm = 17.73;
  bool verbose = false, named = true, suite = true, blends = false;
  bool cleanup_share = false;  // --cleanup-share: each suite request again without the foot cleanup
  uint64_t suite_seed = 11;
  double stroke_spacing_cm = 0, stroke_jitter_cm = 0;  // --stroke SPACING:JITTER (cm): the suite drawn as a hand would
  graph::SynthesisRequest base;  // the request's search settings (defaults unless given)
};

// Parses argv into *out; false (after printing why) on a bad command line.
bool ParseArgs(int argc, char** argv, BenchArgs* out) {
  BenchArgs& b = *out;
  if (const char* env = std::getenv("MOGRAPH_GRAPH"); env && *env) b.graph_file = env;
  if (const char* env = std::getenv("MOGRAPH_DATA"); env && *env) b.data = env;
  else b.data = MOGRAPH_DEFAULT_DATA;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "synth_quality_bench: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--graph") b.graph_file = next();
    else if (a == "--data") b.data = next();
    else if (a == "--set") b.set = next();
    else if (a == "--save") b.save_file = next();
    else if (a == "--deadline-ms") b.deadline_ms = std::atoi(next().c_str());
    else if (a == "--units-per-metre") b.upm = std::atof(next().c_str());
    else if (a == "--verbose") b.verbose = true;
    else if (a == "--no-named") b.named = false;
    else if (a == "--no-suite") b.suite = false;
    else if (a == "--blends") b.blends = true;
    else if (a == "--cleanup-share") b.cleanup_share = true;
    else if (a == "--suite-seed") b.suite_seed = std::strtoull(next().c_str(), nullptr, 10);
    else if (a == "--stroke") {
      const std::string v = next();
      if (std::sscanf(v.c_str(), "%lf:%lf", &b.stroke_spacing_cm, &b.stroke_jitter_cm) != 2 || !(b.stroke_spacing_cm > 0) ||
          !(b.stroke_jitter_cm >= 0)) {
        std::fprintf(stderr, "synth_quality_bench: --stroke expects SPACING:JITTER in cm (spacing > 0, jitter >= 0), got '%s'\n", v.c_str());
        return false;
      }
    }
    else if (a == "--horizon-s") b.base.horizon_s = std::atof(next().c_str());
    else if (a == "--commit-s") b.base.commit_s = std::atof(next().c_str());
    else {
      std::fprintf(stderr,
                   "usage: synth_quality_bench [--graph FILE] [--data DIR] [--set SUBDIR] [--deadline-ms N] "
                   "[--units-per-metre U] [--save FILE] [--verbose] [--no-named] [--no-suite] [--blends] [--cleanup-share] [--suite-seed S] [--horizon-s S] [--commit-s S]\n");
      return false;
    }
  }
  if (!(b.upm > 0)) {
    std::fprintf(stderr, "synth_quality_bench: --units-per-metre must be > 0\n");
    return false;
  }
  return true;
}

// The graph: loaded from --graph, else built from the data set with default
// BuildParams (saved with --save). *origin says which.
graph::MotionGraphPtr LoadOrBuildGraph(const BenchArgs& b, std::string* origin) {
  graph::MotionGraphPtr g;
  if (!b.graph_file.empty()) {
    auto loaded = graph::LoadGraph(b.graph_file);
    if (!loaded.ok()) {
      std::fprintf(stderr, "synth_quality_bench: %s\n", loaded.error().message.c_str());
      return nullptr;
    }
    g = loaded->graph;
    *origin = "loaded from " + b.graph_file;
  } else {
    graph::BuildParams params;
    auto built = graph::BuildGraphFromFiles({b.data / b.set}, params);
    if (!built.ok()) {
      std::fprintf(stderr, "synth_quality_bench: %s (set MOGRAPH_DATA or --graph)\n", built.error().message.c_str());
      return nullptr;
    }
    g = built->graph;
    *origin = "built from " + (b.data / b.set).string() + " with default BuildParams";
    if (!b.save_file.empty()) {
      Status s = graph::SaveGraph(*g, params, built->report, b.save_file);
      if (!s.ok()) std::fprintf(stderr, "synth_quality_bench: --save: %s\n", s.error().message.c_str());
    }
  }
  return g;
}

// The source figures, pooled over every database clip (working rate).
struct SourceFigures {
  graph::FootSkate skate;
  graph::Acceleration acc;
  graph::FloorJump jump;
  double seconds = 0;
};

SourceFigures MeasureSources(const graph::MotionDatabase& db) {
  SourceFigures f;
  std::vector<const core::Motion*> sources;
  for (const core::Motion& c : db.clips) {
    sources.push_back(&c);
    f.seconds += c.duration();
  }
  f.skate = graph::MeasureFootSkate(sources);
  f.acc = graph::MeasureJointAcceleration(sources);
  f.jump = graph::MeasureFloorJump(sources, db.travel);
  return f;
}

// "## Graph": what the graph holds, its kept transitions' costs and the source figures.
void PrintGraphSection(const graph::MotionGraph& g, const std::string& graph_origin, double graph_s, double upm,
                       const SourceFigures& src, bool blends) {
  const graph::MotionDatabase& db = g.database();
  const double bl = db.skeleton->CharacteristicLength();
  std::printf("## Graph\n\n");
  std::printf("%s in %.1f s: %d clips, %d frames at %.0f fps (%.1f s of motion), %d nodes, %d edges, "
              "%d transitions, window %d frames; body length (CharacteristicLength) %.2f units = %.2f m\n\n",
              graph_origin.c_str(), graph_s, db.num_clips(), db.num_frames(), 1.0 / db.frame_time, src.seconds,
              g.num_nodes(), g.num_edges(), g.stats().transitions, g.window_frames(), bl, bl / upm);
  {
    // Kept transitions' costs (RMS aligned window distance / body length): how close
    // to invisible the connectivity is bought.
    std::vector<double> cost;
    for (const graph::Transition& t : g.transitions()) cost.push_back(t.cost);
    std::sort(cost.begin(), cost.end());
    auto q = [&](double p) { return cost.empty() ? 0.0 : cost[static_cast<size_t>(p * (cost.size() - 1))]; };
    std::printf("Kept transitions: %zu, cost (bl) p10 %.4f, median %.4f, p90 %.4f, max %.4f; SCC share %.4f\n\n",
                cost.size(), q(0.1), q(0.5), q(0.9), q(1.0), g.stats().scc_share);
  }
  if (blends) PrintBlendVisibility(g);
  const graph::FootSkate& src_skate = src.skate;
  const graph::Acceleration& src_acc = src.acc;
  const graph::FloorJump& src_jump = src.jump;
  std::printf("Source clips (all %d database clips): foot skate mean %.2f u/s (p95 %.2f, contact share %.2f), "
              "largest joint acceleration %.0f u/s^2 (p99.9 %.0f; clip %s frame %d joint %s), "
              "largest floor step %.3f u (clip %s frame %d)\n\n",
              db.num_clips(), src_skate.mean, src_skate.p95, src_skate.contact_share, src_acc.max, src_acc.p999,
              src_acc.max_clip >= 0 ? db.sources[src_acc.max_clip].name.c_str() : "-", src_acc.max_frame,
              src_acc.max_joint >= 0 ? db.skeleton->joint(src_acc.max_joint).name.c_str() : "-", src_jump.max,
              src_jump.max_clip >= 0 ? db.sources[src_jump.max_clip].name.c_str() : "-", src_jump.max_frame);
}

// --verbose: where a named path's acceleration peak is, and the walk around it (stderr).
void PrintPeak(const graph::MotionGraph& g, const NamedPath& p, const graph::SynthesisResult& res,
               const graph::MotionQuality& q, const graph::Acceleration& plain_acc) {
  const graph::MotionDatabase& db = g.database();
  const double bl = db.skeleton->CharacteristicLength();
  const core::Motion& out = res.motion;
  const core::FloorTrajectory tr = core::ComputeFloorTrajectory(out, db.travel);
  if (!tr.position.empty())
    std::fprintf(stderr, "%s: floor start (%.2f, %.2f) heading %.2f, end (%.2f, %.2f); report: progress %.3f, "
                 "arc error mean %.3f bl (here: progress %.3f, arc mean %.3f bl), %zu warnings%s%s\n",
                 p.name.c_str(), tr.position.front().x(), tr.position.front().y(), tr.heading.front(),
                 tr.position.back().x(), tr.position.back().y(), res.report.progress, res.report.path_error_mean_bl, q.path.progress, q.path.arc_mean / bl,
                 res.report.warnings.size(), res.report.warnings.empty() ? "" : ": ",
                 res.report.warnings.empty() ? "" : res.report.warnings.front().c_str());
  const graph::Acceleration& a = q.acceleration;
  std::fprintf(stderr, "%s: max accel %.0f at frame %d joint %s; without cleanup %.0f at frame %d joint %s\n",
               p.name.c_str(), a.max, a.max_frame, a.max_joint >= 0 ? db.skeleton->joint(a.max_joint).name.c_str() : "-",
               plain_acc.max, plain_acc.max_frame,
               plain_acc.max_joint >= 0 ? db.skeleton->joint(plain_acc.max_joint).name.c_str() : "-");
  int f = 0;
  for (int e : res.walk.edges) {
    const graph::Edge& ed = g.edge(e);
    if (f + ed.num_frames > a.max_frame - 15 && f < a.max_frame + 15)
      std::fprintf(stderr, "  frames %d..%d: %s %s [%d, %d)\n", f, f + ed.num_frames,
                   ed.kind == graph::EdgeKind::kTransition ? "transition from" : "clip",
                   db.sources[ed.clip].name.c_str(), ed.begin, ed.end);
    f += ed.num_frames;
  }
}

// The four named paths: "## Paths" and "## Targets". Returns the failed syntheses.
int RunNamedPaths(const graph::ServingGraph& serving, const BenchArgs& b, const SourceFigures& src) {
  const graph::MotionGraph& g = serving.graph();
  const graph::MotionDatabase& db = g.database();
  const double bl = db.skeleton->CharacteristicLength();
  const double upm = b.upm;
  const graph::FootSkate& src_skate = src.skate;
  const graph::Acceleration& src_acc = src.acc;
  std::printf("## Paths\n\n");
  std::printf("| path | length m | frames | s | transitions | expanded | deadline hit | search s | total s | "
              "mean dev bl | max dev bl | progress | final dist bl | skate mean u/s (no cleanup) | skate p95 u/s | "
              "max accel u/s^2 (no cleanup) | max floor step u |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  struct Verdict {
    std::string name;
    bool dev, progress, skate, accel;
  };
  std::vector<Verdict> verdicts;
  int failures = 0;
  for (const NamedPath& p : b.named ? NamedPaths(upm) : std::vector<NamedPath>{}) {
    graph::SynthesisRequest req = b.base;
    req.path = p.points;
    if (b.deadline_ms >= 0) req.deadline_ms = b.deadline_ms;
    const auto s0 = Clock::now();
    auto res = graph::Synthesize(serving, req, graph::SynthesisOptions{});
    const double total_s = Seconds(s0, Clock::now());
    if (!res.ok()) {
      std::printf("| %s | %.1f | failed: %s |\n", p.name.c_str(), PolylineLength(p.points) / upm,
                  res.error().message.c_str());
      ++failures;
      continue;
    }
    const core::Motion& out = res->motion;
    const graph::MotionQuality q = graph::MeasureQuality(out, db.travel, p.points);
    // The same walk without foot cleanup, for comparison.
    graph::RenderOptions raw;
    raw.foot_cleanup = false;
    raw.max_frames = res->report.frames;
    auto plain = graph::RenderWalk(g, res->walk, raw);
    graph::FootSkate plain_skate;
    graph::Acceleration plain_acc;
    if (plain.ok()) {
      plain_skate = graph::MeasureFootSkate(*plain);
      plain_acc = graph::MeasureJointAcceleration(*plain);
    }
    std::printf("| %s | %.1f | %d | %.1f | %d | %lld | %s | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.2f (%.2f) | "
                "%.2f | %.0f (%.0f) | %.3f |\n",
                p.name.c_str(), PolylineLength(p.points) / upm, out.num_frames(), out.duration(),
                res->report.transitions_used, res->report.search.expanded, res->report.search.deadline_hit ? "yes" : "no",
                res->report.search.seconds, total_s, q.path.mean_bl, q.path.max_bl, q.path.progress,
                q.path.final_distance / bl, q.skate.mean, plain_skate.mean, q.skate.p95, q.acceleration.max,
                plain_acc.max, q.floor_jump.max);
    if (b.verbose) PrintPeak(g, p, *res, q, plain_acc);
    verdicts.push_back({p.name, q.path.mean_bl <= 0.1, q.path.progress >= 0.98, q.skate.mean <= src_skate.mean,
                        q.acceleration.max <= src_acc.max});
  }
  std::printf("\n## Targets\n\n");
  std::printf("| path | mean dev <= 0.1 bl | progress >= 0.98 | skate <= source mean (%.2f u/s) | "
              "max accel <= source max (%.0f u/s^2) |\n|---|---|---|---|---|\n",
              src_skate.mean, src_acc.max);
  for (const Verdict& v : verdicts)
    std::printf("| %s | %s | %s | %s | %s |\n", v.name.c_str(), Check(v.dev), Check(v.progress), Check(v.skate),
                Check(v.accel));
  return failures;
}

int Run(int argc, char** argv) {
  BenchArgs b;
  if (!ParseArgs(argc, argv, &b)) return 2;
  const auto t0 = Clock::now();
  std::string graph_origin;
  const graph::MotionGraphPtr g = LoadOrBuildGraph(b, &graph_origin);
  if (!g) return 1;
  const double graph_s = Seconds(t0, Clock::now());
  const SourceFigures src = MeasureSources(g->database());
  PrintGraphSection(*g, graph_origin, graph_s, b.upm, src, b.blends);
  // The graph's search tables are built once per graph, when a server loads it (about
  // 190 M instructions on cmu/): built here, before any path, so that no path's time
  // includes them.
  const auto t1 = Clock::now();
  const graph::ServingGraphPtr serving = graph::ServingGraph::ForSearch(g);
  std::printf("Search tables (once per graph, not counted in any path's time): %.0f ms\n\n", 1000 * Seconds(t1, Clock::now()));
  {
    // What the search reads from the graph beside its edges: the reference speed v_ref (the
    // objective's, search_tables.h) and the turning radius corners are rounded to.
    const graph::MotionDatabase& db = g->database();
    const double bl = db.skeleton->CharacteristicLength();
    std::printf("Reference speed v_ref %.3f units per frame = %.2f m/s; turning radius (EstimateTurnRadius) %.2f units = "
                "%.3f bl = %.2f m\n\n",
                serving->search_tables().v_ref, serving->search_tables().v_ref / db.frame_time / b.upm,
                serving->turn_radius(), serving->turn_radius() / bl, serving->turn_radius() / b.upm);
  }
  int failures = RunNamedPaths(*serving, b, src);
  // The suite's walks do not depend on the machine's load unless a search hits its deadline; by default it
  // gets 60 s (never reached on these paths; the synthesis time is reported against the 100x target).
  std::vector<SuitePath> suite = b.suite ? Suite(b.upm, b.suite_seed) : std::vector<SuitePath>{};
  if (b.stroke_spacing_cm > 0) {
    suite = Stroked(std::move(suite), b.stroke_spacing_cm / 100 * b.upm, b.stroke_jitter_cm / 100 * b.upm, b.suite_seed);
    std::printf("Suite paths as strokes: resampled every %g cm, jitter %g cm (sd per axis)\n\n", b.stroke_spacing_cm, b.stroke_jitter_cm);
  }
  if (b.suite)
    failures += RunSuite(*serving, b.base, suite, b.suite_seed, b.upm,
                         b.deadline_ms >= 0 ? b.deadline_ms : 60000, b.cleanup_share, src.skate, src.acc);
  return failures == 0 ? 0 : 1;
}

}  // namespace
}  // namespace mg

int main(int argc, char** argv) { return mg::Run(argc, argv); }
