// Issue 10's acceptance on a whole folder of real clips: the same motion in another BVH
// layout must give the same facts, the same graph and the same walks.
//
// For each relayout kind (core/relayout.h) and the combination of all of them, every
// clip of the folder is re-expressed, written as BVH text and read back (our writer and
// reader), then:
//   identity  world joint positions against the original (core::MaxRelayoutError), in
//             body lengths;
//   info      per clip (core::AnalyzeBody on the variant vs on the original): the
//             counterpart travel joint, the same two feet with the same left/right, the
//             body length within 1 %, units per metre within 10 % of --units-per-metre
//             (the truth; cmu/: 17.73), the right up axis;
//   build     BuildGraph with default params on the variant set vs the original set:
//             transitions, nodes, edges, SCC share;
//   walks     the four quality paths and the first --random N (default all 40) paths of
//             the random path suite (tests/path_suite.h, seed 11, as synth_quality_bench
//             runs it), each given in the variant's own floor
//             coordinates: mean path deviation (bl) and progress against the original.
// Prints one Markdown table row per kind and exits 1 when a figure is off target.
//
// Run: build/bench/layout_bench [--data DIR] [--set cmu] [--kinds K1;K2;...] [--random 40]
//                               [--units-per-metre 17.73] [--max-clips N]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "core/body_analysis.h"
#include "core/bvh_reader.h"
#include "core/bvh_writer.h"
#include "core/relayout.h"
#include "graph/build_stages.h"
#include "graph/graph_builder.h"
#include "graph/synthesis.h"
#include "path_suite.h"

namespace mg {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

struct Options {
  std::filesystem::path data = std::getenv("MOGRAPH_DATA") ? std::getenv("MOGRAPH_DATA") : MOGRAPH_DEFAULT_DATA;
  std::string set = "cmu";
  std::vector<std::string> kinds = {"static-root", "all-channels", "bone-x", "z-up", "scale=2.54", "orders=random",
                                    "rename", "static-root,all-channels,bone-x,z-up,scale=0.1,orders=random,rename",
                                    "standard", "static-root,all-channels,bone-x,z-up,scale=0.1,orders=random,rename,standard"};
  int random_paths = 40;
  double upm = 17.73;
  int max_clips = 0;
};

// The four quality paths and the first `suite_paths` of the random path suite
// (tests/path_suite.h, seed 11, the same as synth_quality_bench's), canonical floor
// (x, z) of the original, file units.
std::vector<std::vector<Vector2d>> Paths(double upm, int suite_paths) {
  std::vector<std::vector<Vector2d>> out;
  for (const bench::NamedPath& p : bench::NamedPaths(upm)) out.push_back(p.points);
  const std::vector<bench::SuitePath> suite = bench::Suite(upm, 11);
  for (int i = 0; i < suite_paths && i < static_cast<int>(suite.size()); ++i) out.push_back(suite[i].points);
  return out;
}

// A floor point of the original (canonical x, z; the original is Y up) in the variant's
// source floor coordinates (core/source_layout.h): the point mapped by the relayout's
// known world change, then its two non-up axes in X, Y, Z order.
Vector2d ToVariantFloor(const core::RelayoutResult& r, int up_axis, const Vector2d& xz) {
  const Vector3d w = r.world_scale * (r.world_rotation * Vector3d(xz.x(), 0, xz.y()));
  const int a = up_axis == 0 ? 1 : 0, b = up_axis == 2 ? 1 : 2;
  return {w[a], w[b]};
}

int UpAxisOf(const core::RelayoutResult& r) {
  const Vector3d up = r.world_rotation * Vector3d::UnitY();
  int axis = 0;
  up.cwiseAbs().maxCoeff(&axis);
  return axis;
}

struct Walks {
  std::vector<double> mean_bl, progress;
  std::vector<int> frames;
};

Walks Synthesize(const graph::MotionGraphPtr& g, const std::vector<std::vector<Vector2d>>& paths) {
  const graph::ServingGraphPtr serving = graph::ServingGraph::ForSearch(g);  // the tables, once for all paths
  Walks w;
  for (const auto& p : paths) {
    graph::SynthesisRequest q;
    q.path = p;
    q.deadline_ms = 60000;
    auto r = graph::Synthesize(*serving, q);
    w.mean_bl.push_back(r.ok() ? r->report.path_error_mean_bl : NAN);
    w.progress.push_back(r.ok() ? r->report.progress : NAN);
    w.frames.push_back(r.ok() ? r->motion.num_frames() : -1);
    if (!r.ok()) std::fprintf(stderr, "synthesis failed: %s\n", r.error().message.c_str());
  }
  return w;
}

// The command line into `o`; false (after a message) on an unknown option.
bool ParseOptions(int argc, char** argv, Options* o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--data") o->data = next();
    else if (a == "--set") o->set = next();
    else if (a == "--random") o->random_paths = std::stoi(next());
    else if (a == "--units-per-metre") o->upm = std::stod(next());
    else if (a == "--max-clips") o->max_clips = std::stoi(next());
    else if (a == "--kinds") {
      o->kinds.clear();
      std::string s = next();
      for (size_t p = 0; p <= s.size();) {
        const size_t e = std::min(s.find(';', p), s.size());
        if (e > p) o->kinds.push_back(s.substr(p, e - p));
        p = e + 1;
      }
    } else {
      std::fprintf(stderr, "layout_bench: unknown option %s\n", a.c_str());
      return false;
    }
  }
  return true;
}

// The original clip set, its per-clip facts, its graph and its walks: what every
// variant is compared with.
struct Baseline {
  graph::ClipSet clips;
  std::vector<core::BodyAnalysis> facts;  // per clip
  graph::BuildReport report;
  std::vector<std::vector<Vector2d>> paths;  // the original's floor (x, z), file units
  Walks walks;
};

// Per-clip facts of one variant against the original's (the info and identity columns).
struct VariantFacts {
  graph::ClipSet variant;
  double identity = 0;   // largest world joint position error, body lengths
  double body_diff = 0;  // largest relative body length difference
  double upm_lo = INFINITY, upm_hi = 0;  // units per metre, in the original's units
  int travel_ok = 0, feet_ok = 0, lr_ok = 0, up_ok = 0;  // clips with the same fact
  core::RelayoutResult first;  // the first clip's relayout (its world change maps the paths)
};

// Every clip relaid out by `steps`, written and read back, and its facts compared;
// false (after a message) when a file does not read back.
bool RelayoutClips(const Baseline& base, const std::vector<core::RelayoutStep>& steps, VariantFacts* out) {
  VariantFacts& vf = *out;
  vf.variant.sources = base.clips.sources;
  for (size_t c = 0; c < base.clips.clips.size(); ++c) {
    const core::Motion& m = base.clips.clips[c];
    core::RelayoutResult r = core::Relayout(m, steps).value();
    core::BvhWriteOptions write;
    write.precision = 8;  // as `mograph convert --relayout` writes (6 digits alone err ~1.3e-5 bl)
    auto back = core::ParseBvh(core::FormatBvh(r.motion, write), m.name());
    if (!back.ok()) {
      std::fprintf(stderr, "layout_bench: %s: re-read: %s\n", m.name().c_str(), back.error().message.c_str());
      return false;
    }
    core::Motion v = std::move(back).value();
    v.set_name(m.name());
    const core::BodyAnalysis& fo = base.facts[c];
    vf.identity = std::max(vf.identity, core::MaxRelayoutError(m, r, v).value() / fo.body.body_length);
    const core::BodyAnalysis fa = core::AnalyzeBody({&v}).value();
    auto counterpart = [&](int j) { return j >= 0 && j < static_cast<int>(r.source_joint.size()) ? r.source_joint[j] : -1; };
    vf.travel_ok += counterpart(fa.body.travel_joint) == fo.body.travel_joint;
    bool same_feet = fa.body.feet.has_value() == fo.body.feet.has_value(), same_lr = same_feet;
    if (same_feet && fo.body.feet) {
      for (int k = 0; k < 2; ++k) {
        const int ankle = counterpart(fa.body.feet->feet[k].ankle());
        const bool here = ankle == fo.body.feet->feet[k].ankle();
        const bool swapped = ankle == fo.body.feet->feet[1 - k].ankle();
        same_lr = same_lr && here;
        same_feet = same_feet && (here || swapped);
      }
    }
    vf.feet_ok += same_feet;
    vf.lr_ok += same_lr;
    const int up = UpAxisOf(r);
    vf.up_ok += fa.body.up_axis == std::string("+") + static_cast<char>('X' + up);
    const double bl = fa.body.body_length / r.world_scale;
    vf.body_diff = std::max(vf.body_diff, std::abs(bl - fo.body.body_length) / fo.body.body_length);
    const double upm = fa.body.units_per_metre / r.world_scale;
    vf.upm_lo = std::min(vf.upm_lo, upm);
    vf.upm_hi = std::max(vf.upm_hi, upm);
    if (c == 0) vf.first = r;
    vf.variant.clips.push_back(std::move(v));
  }
  return true;
}

// The walks' columns: largest |mean deviation| and |progress| differences, and
// whether every walk has the original's frame count (each difference is printed).
struct WalkDiff {
  double dev = 0, prog = 0;  // body lengths; progress share
  bool frames_equal = true;
};

WalkDiff CompareWalks(const std::string& spec, const Walks& wb, const Walks& wv) {
  WalkDiff d;
  for (size_t i = 0; i < wb.frames.size(); ++i) {
    if (wv.frames[i] != wb.frames[i] || std::abs(wv.mean_bl[i] - wb.mean_bl[i]) > 1e-6)
      std::fprintf(stderr, "%s: path %zu: mean deviation %.6f -> %.6f bl, progress %.6f -> %.6f, frames %d -> %d\n",
                   spec.c_str(), i, wb.mean_bl[i], wv.mean_bl[i], wb.progress[i], wv.progress[i], wb.frames[i],
                   wv.frames[i]);
    d.dev = std::max(d.dev, std::abs(wv.mean_bl[i] - wb.mean_bl[i]));
    d.prog = std::max(d.prog, std::abs(wv.progress[i] - wb.progress[i]));
    d.frames_equal = d.frames_equal && wv.frames[i] == wb.frames[i];
  }
  return d;
}

// One table row: the kinds `spec` against the baseline. 0 on target, 1 off target
// (or its build failed), 2 when it cannot run.
int RunKind(const Options& o, const Baseline& base, const std::string& spec) {
  auto steps = core::ParseRelayoutSpec(spec);
  if (!steps.ok()) {
    std::fprintf(stderr, "layout_bench: %s\n", steps.error().message.c_str());
    return 2;
  }
  VariantFacts vf;
  if (!RelayoutClips(base, steps.value(), &vf)) return 2;
  auto built = graph::BuildGraph(std::move(vf.variant.clips), vf.variant.sources, graph::BuildParams{});
  if (!built.ok()) {
    std::printf("| %s | build failed: %s |\n", spec.c_str(), built.error().message.c_str());
    return 1;
  }
  const graph::BuildReport& rb = base.report;
  const graph::BuildReport& rv = built->report;
  std::vector<std::vector<Vector2d>> vpaths;
  const int up = UpAxisOf(vf.first);
  for (const auto& p : base.paths) {
    std::vector<Vector2d> q;
    for (const Vector2d& x : p) q.push_back(ToVariantFloor(vf.first, up, x));
    vpaths.push_back(q);
  }
  const WalkDiff wd = CompareWalks(spec, base.walks, Synthesize(built->graph, vpaths));
  const int n = static_cast<int>(base.clips.clips.size());
  const bool upm_ok = vf.upm_lo >= 0.9 * o.upm && vf.upm_hi <= 1.1 * o.upm;
  const bool ok = vf.identity <= 1e-5 && vf.travel_ok == n && vf.feet_ok == n && vf.lr_ok == n && vf.up_ok == n &&
                  vf.body_diff <= 0.01 && upm_ok && std::abs(rv.transitions - rb.transitions) <= 0.01 * rb.transitions &&
                  std::abs(rv.nodes - rb.nodes) <= 0.01 * rb.nodes && std::abs(rv.edges - rb.edges) <= 0.01 * rb.edges &&
                  std::abs(rv.scc_share - rb.scc_share) <= 0.01 && wd.dev <= 0.005 && !std::isnan(wd.dev);
  std::printf("| %s | %.2e | %d / %d / %d / %d of %zu | %.2e | %.3g..%.3g | %d | %d | %d | %.4f | %.2e | %.2e | %s |%s\n",
              spec.c_str(), vf.identity, vf.travel_ok, vf.feet_ok, vf.lr_ok, vf.up_ok, base.clips.clips.size(),
              vf.body_diff, vf.upm_lo, vf.upm_hi, rv.transitions, rv.nodes, rv.edges, rv.scc_share, wd.dev, wd.prog,
              wd.frames_equal ? "yes" : "no", ok ? "" : " **off target**");
  std::fflush(stdout);
  return ok ? 0 : 1;
}

int Run(int argc, char** argv) {
  Options o;
  if (!ParseOptions(argc, argv, &o)) return 2;
  auto loaded = graph::LoadStage({o.data / o.set});
  if (!loaded.ok()) {
    std::fprintf(stderr, "layout_bench: %s\n", loaded.error().message.c_str());
    return 2;
  }
  Baseline base;
  base.clips = std::move(loaded).value();
  graph::ClipSet& original = base.clips;
  if (o.max_clips > 0 && static_cast<int>(original.clips.size()) > o.max_clips) {
    original.clips.resize(o.max_clips);
    original.sources.resize(o.max_clips);
  }
  const size_t n = original.clips.size();
  base.facts.resize(n);
  for (size_t c = 0; c < n; ++c) base.facts[c] = core::AnalyzeBody({&original.clips[c]}).value();
  auto built = graph::BuildGraph(original.clips, original.sources, graph::BuildParams{});
  if (!built.ok()) {
    std::fprintf(stderr, "layout_bench: original build: %s\n", built.error().message.c_str());
    return 2;
  }
  base.report = built->report;
  const graph::BuildReport& rb = base.report;
  base.paths = Paths(o.upm, o.random_paths);
  base.walks = Synthesize(built->graph, base.paths);
  int wrong_up = 0;
  for (size_t c = 0; c < n; ++c)
    if (base.facts[c].body.up_axis != "+Y") {
      ++wrong_up;
      std::fprintf(stderr, "original %s: up %s (%s)\n", original.clips[c].name().c_str(),
                   base.facts[c].body.up_axis.c_str(), base.facts[c].up_reason.c_str());
    }
  std::printf("original %s: %zu clips (%d with an up axis other than +Y), body length %.4g units (%.4g units/m), "
              "%d transitions, %d nodes, %d edges, SCC %.4f; %zu paths\n\n",
              o.set.c_str(), n, wrong_up, rb.body_length, rb.units_per_metre, rb.transitions, rb.nodes, rb.edges,
              rb.scc_share, base.paths.size());
  std::printf("| kind | identity max (bl) | info: travel / feet / L-R / up | body length max diff | units/m range | "
              "transitions | nodes | edges | SCC | walks: max |dev diff| (bl) | max |progress diff| | frames equal |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  bool all_ok = true;
  for (const std::string& spec : o.kinds) {
    const int status = RunKind(o, base, spec);
    if (status == 2) return 2;
    all_ok = all_ok && status == 0;
  }
  return all_ok ? 0 : 1;
}

}  // namespace
}  // namespace mg

int main(int argc, char** argv) { return mg::Run(argc, argv); }
