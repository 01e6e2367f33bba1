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
// (--verbose: where each output's acceleration peak is, and the walk around it, on stderr)
// Prints a Markdown table (the one in docs/quality.md) and exits 0 when every
// path was synthesized (targets are reported, not enforced).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

#include "graph/graph_builder.h"
#include "graph/graph_file.h"
#include "graph/motion_quality.h"
#include "graph/synthesis.h"
#include "graph/walk_renderer.h"

namespace mg {
namespace {

using Clock = std::chrono::steady_clock;
using Eigen::Vector2d;

double Seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

struct NamedPath {
  std::string name;
  std::vector<Vector2d> points;  // file units
};

// An arc of radius r starting at `from` with heading h (atan2(dx, dz)), turning
// by `turn` radians (positive: heading increases, towards +X), sampled every
// `step` units; appends the points after `from`.
void AppendArc(std::vector<Vector2d>* pts, double r, double heading, double turn, double step) {
  const Vector2d from = pts->back();
  const double sign = turn > 0 ? 1.0 : -1.0;
  // Centre: to the side the path turns to. Heading h has direction (sin h, cos h);
  // turning towards +X from +Z means the centre lies at +X: normal (cos h, -sin h).
  const Vector2d normal(std::cos(heading), -std::sin(heading));
  const Vector2d centre = from + sign * r * normal;
  const int n = std::max(2, static_cast<int>(std::ceil(std::abs(turn) * r / step)));
  for (int i = 1; i <= n; ++i) {
    const double h = heading + turn * i / n;
    const Vector2d nh(std::cos(h), -std::sin(h));
    pts->push_back(centre - sign * r * nh);
  }
}

std::vector<NamedPath> Paths(double upm) {
  std::vector<NamedPath> out;
  const double step = 0.1 * upm;  // polyline samples every 10 cm on curves
  out.push_back({"straight 10 m", {{0, 0}, {0, 10 * upm}}});
  out.push_back({"90-degree turn (5 m + 5 m)", {{0, 0}, {0, 5 * upm}, {5 * upm, 5 * upm}}});
  {
    std::vector<Vector2d> s{{0, 0}};
    AppendArc(&s, 3 * upm, 0.0, std::numbers::pi / 2, step);
    AppendArc(&s, 3 * upm, std::numbers::pi / 2, -std::numbers::pi / 2, step);
    out.push_back({"S curve (2 x 90 deg, r = 3 m)", s});
  }
  {
    std::vector<Vector2d> c{{0, 0}};
    AppendArc(&c, 3 * upm, 0.0, 2 * std::numbers::pi, step);
    out.push_back({"circle r = 3 m", c});
  }
  return out;
}

double PolylineLength(const std::vector<Vector2d>& p) {
  double l = 0;
  for (size_t i = 1; i < p.size(); ++i) l += (p[i] - p[i - 1]).norm();
  return l;
}

const char* Check(bool ok) { return ok ? "yes" : "**no**"; }

int Run(int argc, char** argv) {
  std::string graph_file, save_file, set = "cmu";
  std::filesystem::path data;
  int deadline_ms = -1;
  double upm = 17.73;
  bool verbose = false;
  if (const char* env = std::getenv("MOGRAPH_GRAPH"); env && *env) graph_file = env;
  if (const char* env = std::getenv("MOGRAPH_DATA"); env && *env) data = env;
  else data = MOGRAPH_DEFAULT_DATA;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "synth_quality_bench: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--graph") graph_file = next();
    else if (a == "--data") data = next();
    else if (a == "--set") set = next();
    else if (a == "--save") save_file = next();
    else if (a == "--deadline-ms") deadline_ms = std::atoi(next().c_str());
    else if (a == "--units-per-metre") upm = std::atof(next().c_str());
    else if (a == "--verbose") verbose = true;
    else {
      std::fprintf(stderr,
                   "usage: synth_quality_bench [--graph FILE] [--data DIR] [--set SUBDIR] [--deadline-ms N] "
                   "[--units-per-metre U] [--save FILE] [--verbose]\n");
      return 2;
    }
  }
  if (!(upm > 0)) {
    std::fprintf(stderr, "synth_quality_bench: --units-per-metre must be > 0\n");
    return 2;
  }

  // Graph.
  graph::MotionGraphPtr g;
  const auto t0 = Clock::now();
  std::string graph_origin;
  if (!graph_file.empty()) {
    auto loaded = graph::LoadGraph(graph_file);
    if (!loaded.ok()) {
      std::fprintf(stderr, "synth_quality_bench: %s\n", loaded.error().message.c_str());
      return 1;
    }
    g = loaded->graph;
    graph_origin = "loaded from " + graph_file;
  } else {
    graph::BuildParams params;
    auto built = graph::BuildGraphFromFiles({data / set}, params);
    if (!built.ok()) {
      std::fprintf(stderr, "synth_quality_bench: %s (set MOGRAPH_DATA or --graph)\n", built.error().message.c_str());
      return 1;
    }
    g = built->graph;
    graph_origin = "built from " + (data / set).string() + " with default BuildParams";
    if (!save_file.empty()) {
      Status s = graph::SaveGraph(*g, params, built->report, save_file);
      if (!s.ok()) std::fprintf(stderr, "synth_quality_bench: --save: %s\n", s.error().message.c_str());
    }
  }
  const double graph_s = Seconds(t0, Clock::now());
  const graph::MotionDatabase& db = g->database();
  const double bl = db.skeleton->CharacteristicLength();

  // Source figures, pooled over every database clip (working rate).
  std::vector<const core::Motion*> sources;
  double source_seconds = 0;
  for (const core::Motion& c : db.clips) {
    sources.push_back(&c);
    source_seconds += c.duration();
  }
  const graph::FootSkate src_skate = graph::MeasureFootSkate(sources);
  const graph::Acceleration src_acc = graph::MeasureJointAcceleration(sources);
  const graph::FloorJump src_jump = graph::MeasureFloorJump(sources, db.travel);

  std::printf("## Graph\n\n");
  std::printf("%s in %.1f s: %d clips, %d frames at %.0f fps (%.1f s of motion), %d nodes, %d edges, "
              "%d transitions, window %d frames; body length (CharacteristicLength) %.2f units = %.2f m\n\n",
              graph_origin.c_str(), graph_s, db.num_clips(), db.num_frames(), 1.0 / db.frame_time, source_seconds,
              g->num_nodes(), g->num_edges(), g->stats().transitions, g->window_frames(), bl, bl / upm);
  std::printf("Source clips (all %d database clips): foot skate mean %.2f u/s (p95 %.2f, contact share %.2f), "
              "largest joint acceleration %.0f u/s^2 (p99.9 %.0f; clip %s frame %d joint %s), "
              "largest floor step %.3f u (clip %s frame %d)\n\n",
              db.num_clips(), src_skate.mean, src_skate.p95, src_skate.contact_share, src_acc.max, src_acc.p999,
              src_acc.max_clip >= 0 ? db.sources[src_acc.max_clip].name.c_str() : "-", src_acc.max_frame,
              src_acc.max_joint >= 0 ? db.skeleton->joint(src_acc.max_joint).name.c_str() : "-", src_jump.max,
              src_jump.max_clip >= 0 ? db.sources[src_jump.max_clip].name.c_str() : "-", src_jump.max_frame);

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
  for (const NamedPath& p : Paths(upm)) {
    graph::SynthesisRequest req;
    req.path = p.points;
    if (deadline_ms >= 0) req.deadline_ms = deadline_ms;
    const auto s0 = Clock::now();
    auto res = graph::Synthesize(*g, req, graph::SynthesisOptions{});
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
    auto plain = graph::RenderWalk(*g, res->walk, raw);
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
    if (verbose) {
      const core::FloorTrajectory tr = core::ComputeFloorTrajectory(out, db.travel);
      if (!tr.position.empty())
        std::fprintf(stderr, "%s: floor start (%.2f, %.2f) heading %.2f, end (%.2f, %.2f); report: progress %.3f, "
                     "arc error mean %.3f bl (here: progress %.3f, arc mean %.3f bl), %zu warnings%s%s\n",
                     p.name.c_str(), tr.position.front().x(), tr.position.front().y(), tr.heading.front(),
                     tr.position.back().x(), tr.position.back().y(), res->report.progress, res->report.path_error_mean_bh, q.path.progress, q.path.arc_mean / bl,
                     res->report.warnings.size(), res->report.warnings.empty() ? "" : ": ",
                     res->report.warnings.empty() ? "" : res->report.warnings.front().c_str());
      const graph::Acceleration& a = q.acceleration;
      std::fprintf(stderr, "%s: max accel %.0f at frame %d joint %s; without cleanup %.0f at frame %d joint %s\n",
                   p.name.c_str(), a.max, a.max_frame, a.max_joint >= 0 ? db.skeleton->joint(a.max_joint).name.c_str() : "-",
                   plain_acc.max, plain_acc.max_frame,
                   plain_acc.max_joint >= 0 ? db.skeleton->joint(plain_acc.max_joint).name.c_str() : "-");
      int f = 0;
      for (int e : res->walk.edges) {
        const graph::Edge& ed = g->edge(e);
        if (f + ed.num_frames > a.max_frame - 15 && f < a.max_frame + 15)
          std::fprintf(stderr, "  frames %d..%d: %s %s [%d, %d)\n", f, f + ed.num_frames,
                       ed.kind == graph::EdgeKind::kTransition ? "transition from" : "clip",
                       db.sources[ed.clip].name.c_str(), ed.begin, ed.end);
        f += ed.num_frames;
      }
    }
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
  return failures == 0 ? 0 : 1;
}

}  // namespace
}  // namespace mg

int main(int argc, char** argv) { return mg::Run(argc, argv); }
