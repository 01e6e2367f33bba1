// Relayout identity over a whole clip set (issue 10): for every kind of core/relayout.h
// and for all kinds combined, every clip is re-expressed, written as BVH text
// (core/bvh_writer.h) and read back, and the world position of every joint and End Site
// at every frame, as a reader shows it, is compared with the original clip's after the
// known world change (z-up, scale) through the relayout's joint map. Readers:
//   fk       our reader + forward kinematics (core/bvh_reader.h, core/kinematics.h);
//   blender  Blender's BVH importer (tests/interop/blender_import.py --batch: pose bone
//            heads and tails after frame_set, every frame), with --tools blender;
//   three    three.js's BVHLoader + AnimationMixer (tests/interop/threejs_load.mjs
//            --batch, every frame), with --tools three.
// Each file is written twice when the two differ: with the layout's own OFFSETs (`keep`,
// what `mograph convert --relayout` writes; all-channels puts the first frame's
// positions there) and with OFFSET 0 on the axes that have a position channel (`zero`,
// the writer's default, which every loader reads alike). Our FK and Blender read a
// position channel as the joint's whole translation; three.js adds OFFSET to it
// (docs/interop.md, "The OFFSET convention"), so three.js reads only the files without
// OFFSETs on position axes (`zero`, and `keep` where it has none).
// Errors are in body lengths: the original clip's core::AnalyzeBody body length (median
// standing height), times world_scale for the scaled files. Prints, per kinds, reader and
// OFFSET variant, the largest error and where (clip, joint or End Site, frame) and how
// many files exceed 1e-5, then a Markdown table of the same. Exit status 1 when any
// error exceeds 1e-5 body lengths or a reader shows another frame count or frame time,
// 2 when something cannot run.
//
//   relayout_bench [--set cmu] [--precision 8] [--seed 1] [--tools blender,three]
//                  [--clips N] [--clip NAME]... [--kinds SPEC]... [--work DIR] [--keep]
//                  [--blender-rotate-mode NATIVE|QUATERNION] [--benchmark_...]
// The set is $MOGRAPH_DATA/<set> (default ../shared/data/bvh/cmu); --clips N takes the
// first N clips (sorted by name), --clip NAME (file stem, repeatable) only those, --kinds
// SPEC (repeatable) only those kinds instead of the ten above. --blender-rotate-mode
// QUATERNION imports quaternion keys into Blender instead of its default native Euler
// orders (which it re-derives in single precision in each bone's rest frame, losing up to
// ~1e-3 rad near that Euler's gimbal lock): to tell that loss from a file's error. Files and the tools' dumps go to DIR (default: a new
// directory under $TMPDIR or /tmp), one kinds at a time, removed after it unless --keep.
// Tools are found as the interop tests find them (tests/interop/interop_tools.h). Google
// Benchmark then times Relayout + FormatBvh of one clip (run with --benchmark_filter=. ;
// skipped by default).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "core/body_analysis.h"
#include "core/bvh_reader.h"
#include "core/bvh_writer.h"
#include "core/kinematics.h"
#include "core/relayout.h"
#include "interop/interop_tools.h"

namespace {

namespace fs = std::filesystem;
using namespace mg;

constexpr double kTolerance = 1e-5;  // body lengths

fs::path DataDir() {
  const char* env = std::getenv("MOGRAPH_DATA");
  return env && *env ? fs::path(env) : fs::path(MOGRAPH_DEFAULT_DATA);
}

std::vector<fs::path> Clips(const std::string& set) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(DataDir() / set, ec))
    if (e.path().extension() == ".bvh") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

const std::vector<std::string>& Specs() {
  static const std::vector<std::string> specs = {
      "static-root", "all-channels", "bone-x", "z-up", "scale=2.54", "orders=random", "rename",
      "static-root,all-channels,bone-x,z-up,scale=2.54,orders=random,rename",
      "standard",
      "static-root,all-channels,bone-x,z-up,scale=2.54,orders=random,rename,standard",
  };
  return specs;
}

void BM_RelayoutAndFormat(benchmark::State& state, const fs::path& clip) {
  auto m = core::ReadBvhFile(clip);
  auto steps = core::ParseRelayoutSpec(Specs()[7]);  // every kind but standard
  if (!m.ok() || !steps.ok()) {
    state.SkipWithError("cannot read the clip");
    return;
  }
  for (auto _ : state) {
    auto r = core::Relayout(*m, *steps);
    std::string text = core::FormatBvh(r->motion, {8, true});
    benchmark::DoNotOptimize(text.data());
  }
  state.counters["frames"] = m->num_frames();
}

struct Original {
  std::string name;
  core::Motion motion;
  double body_length = 1;  // file units
};

// One written file: the relayouted clip as our reader reads it back, with what the
// relayout promised about it.
struct Written {
  int clip = 0;
  std::string variant;  // "keep" or "zero"
  fs::path bvh;
  core::Motion read;           // our reader's reading of the file
  std::vector<int> source;     // per joint of `read`: the original's joint, -1 for an added one
  Eigen::Matrix3d A = Eigen::Matrix3d::Identity();  // world_scale * world_rotation
  double scale = 1;
  bool position_offsets = false;  // a non-zero OFFSET on an axis with a position channel
};

// The largest error of one reader over one kinds and OFFSET variant, and where.
struct Worst {
  double error = 0;  // body lengths
  std::string clip, joint;
  int frame = -1;
  int files = 0;
  int over = 0;  // files with an error above kTolerance
  long frames = 0;
  std::vector<std::string> failures;  // frame count / frame time / reading errors
};

bool HasOffsetsOnPositionAxes(const core::Skeleton& sk) {
  for (const core::Joint& jt : sk.joints())
    for (core::Channel c : jt.channels)
      if (!core::IsRotation(c) && jt.offset[core::ChannelAxis(c)] != 0) return true;
  return false;
}

// Our reader + FK of the file, as a Reading (joints and every End Site, every frame).
interop::Reading OurReading(const core::Motion& m) {
  interop::Reading r;
  r.version = "mograph";
  r.frames = m.num_frames();
  r.frame_time = m.frame_time();
  const core::Skeleton& sk = m.skeleton();
  for (int f = 0; f < m.num_frames(); ++f) {
    const core::GlobalPose g = core::ForwardKinematics(m, f);
    std::vector<std::optional<Eigen::Vector3d>> ends(sk.num_joints());
    for (int k = 0; k < sk.num_joints(); ++k)
      if (sk.joint(k).end_site) ends[k] = core::EndSitePosition(sk, k, g);
    r.joints.push_back(g.positions);
    r.end_sites.push_back(std::move(ends));
  }
  return r;
}

// What `r` shows for the file `w` against the original's world positions.
void Compare(const interop::Reading& r, const Written& w, const Original& o, Worst* worst) {
  ++worst->files;
  const core::Motion& m = w.read;
  if (r.frames != m.num_frames() || static_cast<int>(r.joints.size()) != m.num_frames()) {
    worst->failures.push_back(o.name + " (" + w.variant + "): " + std::to_string(r.frames) + " frames (" +
                              std::to_string(r.joints.size()) + " rows), the file has " +
                              std::to_string(m.num_frames()));
    return;
  }
  if (m.num_frames() > 1 && std::abs(r.frame_time - m.frame_time()) > 1e-6 * m.frame_time())
    worst->failures.push_back(o.name + " (" + w.variant + "): frame time " + std::to_string(r.frame_time) +
                              ", the file has " + std::to_string(m.frame_time()));
  worst->frames += m.num_frames();
  const core::Skeleton& sk = m.skeleton();
  const core::Skeleton& os = o.motion.skeleton();
  const double unit = w.scale * o.body_length;
  double file_max = 0;
  for (int f = 0; f < m.num_frames(); ++f) {
    const core::GlobalPose g = core::ForwardKinematics(o.motion, f);
    for (int k = 0; k < sk.num_joints(); ++k) {
      const int s = w.source[k];
      if (s < 0) continue;
      auto note = [&](double e, bool end_site) {
        file_max = std::max(file_max, e / unit);
        if (e / unit <= worst->error) return;
        worst->error = e / unit;
        worst->clip = o.name;
        worst->joint = os.joint(s).name + (end_site ? " End Site" : "");
        worst->frame = f;
      };
      note((r.joints[f][k] - w.A * g.positions[s]).norm(), false);
      if (r.end_sites[f][k] && os.joint(s).end_site)
        note((*r.end_sites[f][k] - w.A * core::EndSitePosition(os, s, g)).norm(), true);
    }
  }
  worst->over += file_max > kTolerance;
}

std::string Where(const Worst& w) {
  if (w.frame < 0) return "-";
  return w.clip + ", " + w.joint + ", frame " + std::to_string(w.frame);
}

struct Row {
  std::string spec, reader, variant;
  Worst worst;
};

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct Options {
  std::string set = "cmu";
  core::BvhWriteOptions write{8, false};
  core::RelayoutOptions relayout;
  bool timing = false, keep_files = false;
  size_t max_clips = 0;
  std::vector<std::string> tool_names, only_clips, specs;
  std::string blender_mode = "NATIVE";
  fs::path work;
  std::vector<char*> rest;  // argv[0] and the options left for Google Benchmark
};

// The command line into `o`; 0, or 2 (after a message) on a bad value.
int ParseOptions(int argc, char** argv, Options* o) {
  o->rest = {argv[0]};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--set" && i + 1 < argc) {
      o->set = argv[++i];
    } else if (a == "--precision" && i + 1 < argc) {
      o->write.precision = std::atoi(argv[++i]);
    } else if (a == "--seed" && i + 1 < argc) {
      o->relayout.seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (a == "--clips" && i + 1 < argc) {
      o->max_clips = std::strtoul(argv[++i], nullptr, 10);
    } else if (a == "--work" && i + 1 < argc) {
      o->work = argv[++i];
    } else if (a == "--clip" && i + 1 < argc) {
      o->only_clips.push_back(argv[++i]);
    } else if (a == "--kinds" && i + 1 < argc) {
      o->specs.push_back(argv[++i]);
    } else if (a == "--blender-rotate-mode" && i + 1 < argc) {
      o->blender_mode = argv[++i];
      if (o->blender_mode != "NATIVE" && o->blender_mode != "QUATERNION")
        return std::fprintf(stderr, "relayout_bench: --blender-rotate-mode NATIVE or QUATERNION\n"), 2;
    } else if (a == "--keep") {
      o->keep_files = true;
    } else if (a == "--tools" && i + 1 < argc) {
      std::stringstream list(argv[++i]);
      std::string t;
      while (std::getline(list, t, ','))
        if (!t.empty()) o->tool_names.push_back(t);
    } else {
      if (a.rfind("--benchmark_filter", 0) == 0) o->timing = true;
      o->rest.push_back(argv[i]);
    }
  }
  if (o->specs.empty()) o->specs = Specs();
  return 0;
}

// The clips of the set after --clip / --clips, sorted by name; empty (after a message)
// when none is left.
std::vector<fs::path> SelectClips(const Options& o) {
  std::vector<fs::path> clips = Clips(o.set);
  if (clips.empty()) {
    std::fprintf(stderr, "relayout_bench: no .bvh files in %s (set MOGRAPH_DATA)\n", (DataDir() / o.set).c_str());
    return clips;
  }
  if (!o.only_clips.empty())
    std::erase_if(clips, [&](const fs::path& p) {
      return std::find(o.only_clips.begin(), o.only_clips.end(), p.stem().string()) == o.only_clips.end();
    });
  if (o.max_clips > 0 && clips.size() > o.max_clips) clips.resize(o.max_clips);
  if (clips.empty()) std::fprintf(stderr, "relayout_bench: no clip left after --clip / --clips\n");
  return clips;
}

// The --tools readers, found as the interop tests find them; 2 (after a message) when one is missing.
int LocateTools(const Options& o, std::vector<interop::ToolCommand>* tools) {
  for (const std::string& t : o.tool_names) {
    tools->push_back(interop::LocateTool(t, MOGRAPH_INTEROP_SCRIPTS));
    if (!tools->back().missing.empty())
      return std::fprintf(stderr, "relayout_bench: %s\n", tools->back().missing.c_str()), 2;
    if (t == "blender" && o.blender_mode != "NATIVE")
      tools->back().prefix = "env MOGRAPH_BLENDER_ROTATE_MODE=" + o.blender_mode + " " + tools->back().prefix;
  }
  return 0;
}

std::string ReaderName(const Options& o, const interop::ToolCommand& t) {
  return t.name == "blender" && o.blender_mode != "NATIVE" ? "blender-" + o.blender_mode : t.name;
}

// The written files of one kinds (both OFFSET variants where they differ) under `dir`,
// each read back by our reader + FK into fk_keep / fk_zero; 2 (after a message) when a
// clip cannot be relaid out, written or read back.
int WriteAndReadBack(const Options& o, const std::vector<Original>& originals, const std::vector<core::RelayoutStep>& steps,
                     const fs::path& dir, std::vector<Written>* written, Worst* fk_keep, Worst* fk_zero) {
  for (size_t c = 0; c < originals.size(); ++c) {
    const Original& og = originals[c];
    auto r = core::Relayout(og.motion, steps, o.relayout);
    if (!r.ok()) return std::fprintf(stderr, "%s: %s\n", og.name.c_str(), r.error().message.c_str()), 2;
    std::string previous;
    for (const bool keep : {true, false}) {
      core::BvhWriteOptions wo = o.write;
      wo.keep_position_offsets = keep;
      const std::string text = core::FormatBvh(r->motion, wo);
      if (text == previous) {  // no OFFSET on a position axis: one file for both
        written->back().variant = "keep=zero";
        continue;
      }
      previous = text;
      const std::string variant = keep ? "keep" : "zero";
      Written w;
      w.clip = static_cast<int>(c);
      w.variant = variant;
      w.bvh = dir / (og.name + "." + variant + ".bvh");
      std::ofstream(w.bvh, std::ios::binary) << text;
      auto back = core::ParseBvh(text, w.bvh.filename().string());
      if (!back.ok()) return std::fprintf(stderr, "%s\n", back.error().message.c_str()), 2;
      w.read = std::move(back).value();
      const core::Skeleton& sk = w.read.skeleton();
      const core::Skeleton& rs = r->motion.skeleton();
      w.source.assign(sk.num_joints(), -1);
      for (int k = 0; k < sk.num_joints(); ++k) {
        const int j = rs.Find(sk.joint(k).name);
        if (j < 0)
          return std::fprintf(stderr, "%s: joint '%s' not in the relayout\n", og.name.c_str(), sk.joint(k).name.c_str()), 2;
        w.source[k] = r->source_joint[j];
      }
      w.A = r->world_scale * r->world_rotation;
      w.scale = r->world_scale;
      w.position_offsets = HasOffsetsOnPositionAxes(sk);
      Compare(OurReading(w.read), w, og, keep ? fk_keep : fk_zero);
      written->push_back(std::move(w));
    }
  }
  return 0;
}

// One tool's reading of the written files (three.js only those without OFFSETs on
// position axes) into keep / zero; `seconds` += the tool's wall time. 2 (after a
// message) when the tool cannot run.
int ReadWithTool(const interop::ToolCommand& tool, const std::string& spec, const std::vector<Original>& originals,
                 const std::vector<Written>& written, const fs::path& dir, Worst* keep, Worst* zero, double* seconds) {
  std::vector<const Written*> batch;
  for (const Written& w : written)
    if (tool.name != "three" || !w.position_offsets) batch.push_back(&w);
  const fs::path list = dir / (tool.name + ".list");
  {
    std::ofstream out(list);
    for (const Written* w : batch) out << w->bvh.string() << "\t" << w->bvh.string() << "." << tool.name << ".json\n";
  }
  const auto t0 = std::chrono::steady_clock::now();
  const std::string err =
      interop::Run(tool.prefix + " --batch " + interop::Quote(list), dir / (tool.name + ".log"), 4 * 3600);
  *seconds += Seconds(t0);
  if (!err.empty()) return std::fprintf(stderr, "relayout_bench: %s: %s\n", spec.c_str(), err.c_str()), 2;
  for (const Written* w : batch) {
    Worst* into = w->variant == "zero" ? zero : keep;
    auto reading = interop::ReadTool(tool.name, w->bvh.string() + "." + tool.name + ".json", w->read.skeleton());
    if (!reading.ok()) {
      ++into->files;
      into->failures.push_back(originals[w->clip].name + " (" + w->variant + "): " + reading.error().message);
      continue;
    }
    Compare(*reading, *w, originals[w->clip], into);
  }
  return 0;
}

// The rows, printed as they come and kept for the closing table.
struct Rows {
  std::vector<Row> rows;
  bool ok = true;  // every row within kTolerance and without failures

  void Emit(Row row) {
    const bool pass = row.worst.error <= kTolerance && row.worst.failures.empty();
    ok = ok && pass;
    std::printf("%-76s %-18s %-9s %5d %5d %7ld %10.3g  %s%s\n", row.spec.c_str(), row.reader.c_str(),
                row.variant.c_str(), row.worst.files, row.worst.over, row.worst.frames, row.worst.error,
                Where(row.worst).c_str(), pass ? "" : "  FAIL");
    for (const std::string& f : row.worst.failures) std::printf("    %s\n", f.c_str());
    std::fflush(stdout);
    rows.push_back(std::move(row));
  }
};

// Every reader on the kinds specs[si]: its rows into `rows`; 2 when something cannot run.
int RunKinds(const Options& o, const std::vector<Original>& originals, const std::vector<interop::ToolCommand>& tools,
             size_t si, Rows* rows, std::map<std::string, double>* tool_seconds) {
  const std::string& spec = o.specs[si];
  auto steps = core::ParseRelayoutSpec(spec);
  if (!steps.ok()) return std::fprintf(stderr, "%s\n", steps.error().message.c_str()), 2;
  std::error_code ec;
  const fs::path dir = o.work / ("kinds" + std::to_string(si));
  fs::create_directories(dir, ec);
  std::vector<Written> written;
  Worst fk_keep, fk_zero;  // keep: every clip's first file (keep or keep=zero)
  if (WriteAndReadBack(o, originals, *steps, dir, &written, &fk_keep, &fk_zero) != 0) return 2;
  // One label per row: "keep=zero" when no clip of these kinds has OFFSETs on position axes.
  auto label = [&](bool keep) {
    for (const Written& w : written)
      if (w.variant != "keep=zero") return std::string(keep ? "keep" : "zero");
    return std::string("keep=zero");
  };
  rows->Emit({spec, "fk", label(true), fk_keep});
  if (fk_zero.files > 0) rows->Emit({spec, "fk", label(false), fk_zero});
  for (const interop::ToolCommand& tool : tools) {
    Worst keep, zero;
    if (ReadWithTool(tool, spec, originals, written, dir, &keep, &zero, &(*tool_seconds)[tool.name]) != 0) return 2;
    if (keep.files > 0) rows->Emit({spec, ReaderName(o, tool), label(true), keep});
    if (zero.files > 0) rows->Emit({spec, ReaderName(o, tool), label(false), zero});
  }
  if (!o.keep_files) fs::remove_all(dir, ec);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (ParseOptions(argc, argv, &o) != 0) return 2;
  const std::vector<fs::path> clips = SelectClips(o);
  if (clips.empty()) return 2;
  std::vector<interop::ToolCommand> tools;
  if (LocateTools(o, &tools) != 0) return 2;
  if (o.work.empty()) {
    const std::string tmp = interop::Env("TMPDIR");
    std::string templ = (fs::path(tmp.empty() ? "/tmp" : tmp) / "relayout_bench.XXXXXX").string();
    if (!::mkdtemp(templ.data())) return std::fprintf(stderr, "relayout_bench: cannot make %s\n", templ.c_str()), 2;
    o.work = templ;
  }
  std::error_code ec;
  fs::create_directories(o.work, ec);

  const auto t_start = std::chrono::steady_clock::now();
  std::vector<Original> originals;
  long total_frames = 0;
  for (const fs::path& clip : clips) {
    auto m = core::ReadBvhFile(clip);
    if (!m.ok()) return std::fprintf(stderr, "%s\n", m.error().message.c_str()), 2;
    auto body = core::AnalyzeBody({&*m});
    if (!body.ok()) return std::fprintf(stderr, "%s: %s\n", clip.c_str(), body.error().message.c_str()), 2;
    total_frames += m->num_frames();
    originals.push_back({clip.stem().string(), std::move(m).value(), body->body.body_length});
  }
  std::printf("relayout identity: %zu clips of %s (%ld frames), written with %d significant digits, seed %llu; "
              "readers: fk",
              clips.size(), (DataDir() / o.set).c_str(), total_frames, o.write.precision,
              static_cast<unsigned long long>(o.relayout.seed));
  for (const auto& t : tools) std::printf(", %s", ReaderName(o, t).c_str());
  std::printf("; every frame; errors in body lengths (AnalyzeBody's median standing height)\n");
  std::printf("%-76s %-18s %-9s %5s %5s %7s %10s  %s\n", "kinds", "reader", "offsets", "files", "over", "frames",
              "max (bl)", "where (clip, joint, frame)");

  Rows rows;
  std::map<std::string, double> tool_seconds;
  for (size_t si = 0; si < o.specs.size(); ++si)
    if (RunKinds(o, originals, tools, si, &rows, &tool_seconds) != 0) return 2;
  if (!o.keep_files) fs::remove(o.work, ec);  // only when empty (a given --work keeps other files)

  std::printf("\n| kinds | reader | OFFSETs | files | over 1e-5 | frames | max error (bl) | where (clip, joint, frame) |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (const Row& r : rows.rows)
    std::printf("| %s | %s | %s | %d | %d | %ld | %.2g | %s |\n", r.spec.c_str(), r.reader.c_str(), r.variant.c_str(),
                r.worst.files, r.worst.over, r.worst.frames, r.worst.error, Where(r.worst).c_str());
  std::printf("\nwall clock %.0f s", Seconds(t_start));
  for (const auto& [name, s] : tool_seconds) std::printf(", %s %.0f s", name.c_str(), s);
  std::printf("; %s\n", rows.ok ? "every error within 1e-5 body lengths" : "FAILED (rows marked FAIL)");

  if (o.timing) {
    benchmark::RegisterBenchmark("RelayoutAllKindsAndFormat", BM_RelayoutAndFormat, clips.front());
    int n = static_cast<int>(o.rest.size());
    benchmark::Initialize(&n, o.rest.data());
    benchmark::RunSpecifiedBenchmarks();
  }
  return rows.ok ? 0 : 1;
}
