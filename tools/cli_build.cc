// mograph build --bvh DIR_OR_FILES... --out GRAPH [--fps 30] [--window-s S]
//   [--threshold T|auto] [--connectivity S] [--max-blend-scale X] [--no-contacts] [--mirror] [--mode auto|dense|candidates] [--image FILE.png] [--json]
// Builds a motion graph (graph/graph_builder.h) and saves it (graph/graph_file.h).
// Without --bvh it builds from the built-in generated locomotion set.
// Sharded (graph/sharded_build.h, tools/cli_build_shard.h):
//   mograph build --bvh ... [params] --shard I/N|env [--shard-count N] --out PART.mgpart
//   mograph build --merge PART_OR_DIR... --out GRAPH   (params and inputs from the parts)
// Also registers `mograph info GRAPH` for graph files (".graph", ".mgg").
#include <fmt/format.h>
#include <unistd.h>
#if defined(__GLIBC__)
#include <malloc.h>
#include <sys/mman.h>
#endif

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "core/locomotion_generator.h"
#include "api/build_params_json.h"
#include "api/report_json.h"
#include "core/up_axis.h"
#include "graph/build_stages.h"
#include "graph/distance_image.h"
#include "graph/graph_builder.h"
#include "graph/graph_file.h"
#include "graph/relative_threshold.h"
#include "tools/cli.h"
#include "tools/cli_build_shard.h"
#include "tools/cli_util.h"

namespace mg::cli {
namespace {

using nlohmann::json;

struct BuildArgs {
  std::vector<std::string> bvh;
  std::string out;
  double fps = graph::BuildParams{}.fps;
  double window_s = graph::BuildParams{}.window_s;
  std::string threshold = "auto";
  bool no_contacts = false;
  bool mirror = false;
  double connectivity = graph::kDefaultConnectivity;
  double max_blend_scale = graph::kDefaultMaxBlendScale;
  std::string mode = "auto";
  std::string up = "auto";
  std::string image;
  bool json = false;
  std::optional<std::string> shard;   // --shard I/N | env (tools/cli_build_shard.h)
  std::optional<int> shard_count;
  std::vector<std::string> merge;     // --merge PART_OR_DIR...
};

// The report and params with the API's names (graph "stats" and "params" of
// GET /v1/graphs/{id}): both are written from their one field list
// (graph::VisitBuildReport, graph::VisitBuildParams).
json ReportJson(const graph::BuildReport& r, const graph::BuildParams& p) {
  json j = api::BuildReportToJson(r);
  j["params"] = api::BuildParamsToJson(p);
  return j;
}

// The report as text: one row per VisitBuildReport field, named as in the JSON; lists
// show their length and first lines (--json has all of them).
void PrintReportTable(const graph::BuildReport& r) {
  constexpr size_t kListLines = 5;
  auto row = [](const char* key, const std::string& value) { std::cout << fmt::format("  {:<22} {}\n", key, value); };
  graph::VisitBuildReport(r, [&row](const char* name, const auto& value, const char*) {
    using T = std::decay_t<decltype(value)>;
    if constexpr (std::is_same_v<T, std::vector<graph::StageTime>>) {
      std::string times;
      for (const auto& s : value) times += fmt::format("{}{} {:.2f}", times.empty() ? "" : ", ", s.stage, s.seconds);
      row(name, times.empty() ? "-" : times);
    } else if constexpr (std::is_same_v<T, std::vector<std::string>>) {
      row(name, std::to_string(value.size()));
      for (size_t i = 0; i < value.size() && i < kListLines; ++i) std::cout << "      " << value[i] << "\n";
      if (value.size() > kListLines) std::cout << fmt::format("      ... {} more (--json lists all)\n", value.size() - kListLines);
    } else if constexpr (std::is_same_v<T, std::string>) {
      row(name, value.empty() ? "-" : value);
    } else if constexpr (std::is_integral_v<T>) {
      row(name, std::to_string(value));
    } else {
      row(name, fmt::format("{:.6g}", value));
    }
  });
}

// Progress: a redrawn bar (stage, percent, ETA of the stage) on a terminal, plain lines
// per stage (start, quarters of long stages, end) in a pipe or when `plain` (--json).
class ProgressReporter {
 public:
  explicit ProgressReporter(bool plain = false) : tty_(!plain && ::isatty(STDERR_FILENO) == 1) {}
  ~ProgressReporter() { Finish(); }
  void operator()(std::string_view stage, double fraction) {
    const auto now = std::chrono::steady_clock::now();
    if (stage != stage_) {
      if (tty_) {
        Draw(1.0);
        std::fputc('\n', stderr);
      } else if (!stage_.empty()) {
        Progress(fmt::format("{} done", stage_));
      }
      stage_ = std::string(stage);
      drawn_ = -1;
      next_quarter_ = 1;
      stage_start_ = now;
      if (!tty_) Progress(fmt::format("{} ...", stage_));
    }
    if (tty_) {
      const int pct = static_cast<int>(std::floor(100 * fraction));
      if (pct != drawn_ && (now - last_ > std::chrono::milliseconds(50) || pct == 100)) {
        Draw(fraction);
        drawn_ = pct;
        last_ = now;
      }
    } else if (fraction < 1 && fraction >= 0.25 * next_quarter_ && now - stage_start_ > std::chrono::seconds(1)) {
      // Plain lines: quarters, and only for stages that take a while.
      const int q = static_cast<int>(fraction * 4);
      Progress(fmt::format("{} {}%", stage_, 25 * q));
      next_quarter_ = q + 1;
    }
  }
  void Finish() {
    if (stage_.empty()) return;
    if (tty_) {
      Draw(1.0);
      std::fputc('\n', stderr);
    } else {
      Progress(fmt::format("{} done", stage_));
    }
    stage_.clear();
  }

 private:
  void Draw(double f) const {
    constexpr int kWidth = 30;
    const int n = static_cast<int>(std::lround(std::clamp(f, 0.0, 1.0) * kWidth));
    // ETA of the stage from its own rate so far, once there is something to go on.
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - stage_start_).count();
    std::string eta = "          ";
    if (f >= 1) eta = fmt::format("{:7.1f} s ", elapsed);
    else if (f > 0.02 && elapsed > 0.5) eta = fmt::format("ETA {:4.0f} s", elapsed * (1 - f) / f);
    std::fprintf(stderr, "\rmograph: %-12s [%s%s] %3d%% %s", stage_.c_str(), std::string(n, '#').c_str(),
                 std::string(kWidth - n, ' ').c_str(), static_cast<int>(std::lround(100 * std::clamp(f, 0.0, 1.0))),
                 eta.c_str());
    std::fflush(stderr);
  }
  bool tty_;
  std::string stage_;
  int drawn_ = -1;
  int next_quarter_ = 1;
  std::chrono::steady_clock::time_point last_{};
  std::chrono::steady_clock::time_point stage_start_{};
};

// A build is one short process that allocates and frees large buffers stage after stage
// (BVH text, clips, the kernel's matrices and tiles, the graph file image), and where a
// page fault is dear (~10 us each on this development VM: 17,280 faults were ~40 % of
// the 6-clip build's CPU) that is where its time goes. glibc's defaults give every
// buffer over 128 KB fresh pages from the system (mmap, unmapped on free, the heap top
// trimmed) and every contending thread an arena of its own, so the same memory is
// faulted in again and again. So, before any thread starts: buffers up to 32 MB
// (mallopt's limit) from the heap, freed memory kept for reuse (never trimmed), one
// arena; and the heap grown once by kHeapReserve of address space and marked for
// transparent huge pages (MADV_HUGEPAGE: used where the system's THP mode is madvise
// or always; a fault then brings in 2 MB instead of 4 KB). Pages are only taken as
// they are touched. The process ends after the save, which gives everything back.
// Nothing else changes: the same graph, byte for byte. Elsewhere than glibc: nothing.
void KeepHeapForTheBuild() {
#if defined(__GLIBC__)
  constexpr size_t kHeapReserve = size_t{512} << 20;
  constexpr size_t kHugePage = size_t{2} << 20;
  if (mallopt(M_MMAP_THRESHOLD, 32 << 20) != 1) return;  // not glibc's malloc (a sanitizer's)
  mallopt(M_TRIM_THRESHOLD, std::numeric_limits<int>::max());
  mallopt(M_ARENA_MAX, 1);
  mallopt(M_TOP_PAD, static_cast<int>(kHeapReserve));
  const uintptr_t before = reinterpret_cast<uintptr_t>(sbrk(0));
  void* volatile grow = std::malloc(1 << 20);  // grows the heap by the pad (address space only)
  std::free(grow);
  const uintptr_t after = reinterpret_cast<uintptr_t>(sbrk(0));
  mallopt(M_TOP_PAD, 64 << 20);
  const uintptr_t lo = (before + kHugePage - 1) / kHugePage * kHugePage, hi = after / kHugePage * kHugePage;
  if (hi > lo) madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
#endif
}

graph::BuildParams ParamsFrom(const BuildArgs& a) {
  graph::BuildParams p;
  p.fps = a.fps;
  p.window_s = a.window_s;
  if (a.threshold != "auto") {
    p.threshold = ParseWhole<double>(a.threshold);
    if (!p.threshold)
      Fail("build: --threshold: expected a relative distance (e.g. 0.04) or 'auto', got '" + a.threshold + "'");
    if (Status st = graph::CheckRelativeThreshold(*p.threshold, "--threshold"); !st.ok())
      Fail("build: " + st.error().message);
  }
  p.contacts = !a.no_contacts;
  p.mirror = a.mirror;
  p.connectivity = a.connectivity;
  p.max_blend_scale = a.max_blend_scale;
  auto mode = graph::ParseBuildMode(a.mode);
  if (!mode) Fail("build: --mode: expected auto, dense or candidates, got '" + a.mode + "'");
  p.mode = *mode;
  auto up = core::ParseUpAxis(a.up);
  if (!up) Fail("build: --up: expected y, z or auto, got '" + a.up + "'");
  p.up_axis = *up;
  Check(graph::ValidateBuildParams(p));
  return p;
}

void BuildMain(const BuildArgs& a) {
  KeepHeapForTheBuild();
  ProgressReporter progress(a.json);
  auto on_progress = [&progress](std::string_view stage, double f) { progress(stage, f); };
  if (a.shard || a.shard_count) {
    if (!a.merge.empty()) Fail("build: --shard and --merge do not go together");
    if (!a.image.empty()) Fail("build --shard: --image is not available (parts do not carry the distance picture)");
    BuildShardPart(std::vector<std::filesystem::path>(a.bvh.begin(), a.bvh.end()), ParamsFrom(a), a.shard,
                   a.shard_count, a.out, a.json, on_progress);
    return;
  }
  if (!a.merge.empty() && !a.bvh.empty()) Fail("build --merge: the parts name their input files; drop --bvh");
  if (!a.merge.empty() && !a.image.empty())
    Fail("build --merge: --image is not available (parts do not carry the distance picture)");
  graph::BuildParams params;
  // The distance picture only when it is written (it costs a pass over every pair).
  graph::BuildOutputOptions outputs;
  outputs.distance_image = !a.image.empty();
  Result<graph::BuildOutput> built = [&]() -> Result<graph::BuildOutput> {
    if (!a.merge.empty()) return MergeBuildParts(a.merge, &params, on_progress);
    params = ParamsFrom(a);
    if (a.bvh.empty()) {
      Progress("no --bvh given: building from the built-in generated locomotion set");
      std::vector<core::Motion> clips = core::GenerateLocomotionSet();
      std::vector<graph::ClipSource> sources;
      for (const core::Motion& m : clips) sources.push_back({m.name(), "generated:" + m.name(), 0, 0, m.fps()});
      return graph::BuildGraph(std::move(clips), std::move(sources), params, on_progress, nullptr, outputs);
    }
    std::vector<std::filesystem::path> paths(a.bvh.begin(), a.bvh.end());
    return graph::BuildGraphFromFiles(paths, params, on_progress, nullptr, outputs);
  }();
  progress.Finish();
  graph::BuildOutput out = Unwrap(std::move(built));
  const auto t_save = std::chrono::steady_clock::now();
  Check(graph::SaveGraph(*out.graph, params, out.report, a.out));
  const double save_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_save).count();
  Progress(fmt::format("wrote {} ({:.2f} s)", a.out, save_s));
  if (!a.image.empty()) {
    Check(graph::WriteDistancePng(out.image, out.graph.get(), out.graph->database(), a.image));
    Progress(fmt::format("wrote {} ({} x {} pixels, {:.3g} frames per pixel)", a.image, out.image.width,
                    out.image.height, out.image.frames_per_pixel));
  }
  if (a.json) {
    json j = ReportJson(out.report, params);
    j["graph_file"] = a.out;
    j["stages"].push_back({{"stage", graph::BuildStageName(graph::BuildStage::kSave)}, {"seconds", save_s}});
    if (!a.image.empty()) j["image_file"] = a.image;
    PrintJson(j);
  } else {
    std::cout << a.out << "\n";
    PrintReportTable(out.report);
  }
}

int GraphInfo(const std::string& path, bool as_json) {
  const graph::LoadedGraph g = Unwrap(graph::LoadGraph(path));
  const graph::MotionGraph& mg = *g.graph;
  if (as_json) {
    json j = ReportJson(g.report, g.params);
    j["file"] = path;
    j["format"] = "mograph graph";
    j["format_version"] = graph::kGraphFileVersion;
    j["loaded"] = {{"clips", mg.database().num_clips()},
                   {"frames", mg.database().num_frames()},
                   {"nodes", mg.num_nodes()},
                   {"edges", mg.num_edges()},
                   {"transitions", static_cast<int>(mg.transitions().size())},
                   {"window_frames", mg.window_frames()},
                   {"travel_joint", mg.database().skeleton->joint(mg.database().travel.joint).name}};
    PrintJson(j);
  } else {
    std::cout << path << "  (mograph graph, format version " << graph::kGraphFileVersion << ")\n";
    PrintReportTable(g.report);
    std::cout << fmt::format("  {:<22} {} clips, {} frames, {} joints, travel joint {}\n", "loaded",
                        mg.database().num_clips(), mg.database().num_frames(), mg.database().skeleton->num_joints(),
                        mg.database().skeleton->joint(mg.database().travel.joint).name);
  }
  return 0;
}

}  // namespace

void AddBuildCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "build", "Build a motion graph from BVH clips (or the built-in generated set) and save it as a graph file");
  auto a = std::make_shared<BuildArgs>();
  cmd->add_option("--bvh", a->bvh, "BVH files and/or directories (all *.bvh in each); default: built-in set")
      ->expected(1, -1);
  cmd->add_option("--out", a->out, "Graph file to write (e.g. walks.graph)")->required();
  cmd->add_option("--fps", a->fps, "Working frame rate (Hz), 1..240")->capture_default_str();
  cmd->add_option("--window-s", a->window_s, "Window / blend length (seconds)")->capture_default_str();
  cmd->add_option("--threshold", a->threshold,
                  "Transition threshold: RMS point distance in body lengths (bl), (0, 0.5], e.g. 0.04; or 'auto'")
      ->capture_default_str();
  cmd->add_flag("--no-contacts", a->no_contacts, "Do not require matching foot contacts at transitions");
  cmd->add_option("--connectivity", a->connectivity,
                  "Automatic threshold: raise it until the largest strongly connected component holds this share of "
                  "the frames, (0, 1]")
      ->capture_default_str();
  cmd->add_option("--max-blend-scale", a->max_blend_scale,
                  "Longest blend as a multiple of --window-s, [1, 4]: transitions costlier than 0.06 bl are blended "
                  "over proportionally longer windows, so the automatic threshold may rise to 0.06 x this; 1 = every "
                  "blend --window-s long")
      ->capture_default_str();
  cmd->add_flag("--mirror", a->mirror,
                "Add a left-right mirrored copy of every clip (joints paired by the skeleton's geometry): turns to "
                "either side find data");
  cmd->add_option("--mode", a->mode, "Transition search: auto, dense or candidates (k-NN)")->capture_default_str();
  cmd->add_option("--up", a->up, "Up axis of the clips: y, z, or auto (read from the animated frames)")
      ->check(CLI::IsMember({"y", "z", "auto"}))
      ->capture_default_str();
  cmd->add_option("--image", a->image, "Also write the distance matrix picture (PNG)");
  cmd->add_flag("--json", a->json, "Print the stats as one JSON object");
  cmd->add_option("--shard", a->shard,
                  "Compute block I of N of the transition search and write it as a part to --out (I/N, or env: "
                  "from SLURM_ARRAY_TASK_ID / JOB_COMPLETION_INDEX); join the parts with --merge");
  cmd->add_option("--shard-count", a->shard_count, "N for --shard env with JOB_COMPLETION_INDEX (Kubernetes)");
  cmd->add_option("--merge", a->merge,
                  "Join the parts of a sharded build (.mgpart files or folders of them) into the graph --out; "
                  "inputs and params come from the parts")
      ->expected(1, -1);
  cmd->callback([a] {
    BuildMain(*a);
    SetExitCode(0);
  });
  RegisterInfoHandler("mograph graph", graph::LooksLikeGraphFile, GraphInfo);
}

}  // namespace mg::cli
