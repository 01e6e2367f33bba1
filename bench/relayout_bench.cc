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

}  // namespace

int main(int argc, char** argv) {
  std::string set = "cmu";
  core::BvhWriteOptions write;
  write.precision = 8;
  core::RelayoutOptions options;
  bool timing = false, keep_files = false;
  size_t max_clips = 0;
  std::vector<std::string> tool_names, only_clips, specs;
  std::string blender_mode = "NATIVE";
  fs::path work;
  std::vector<char*> rest = {argv[0]};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--set" && i + 1 < argc) {
      set = argv[++i];
    } else if (a == "--precision" && i + 1 < argc) {
      write.precision = std::atoi(argv[++i]);
    } else if (a == "--seed" && i + 1 < argc) {
      options.seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (a == "--clips" && i + 1 < argc) {
      max_clips = std::strtoul(argv[++i], nullptr, 10);
    } else if (a == "--work" && i + 1 < argc) {
      work = argv[++i];
    } else if (a == "--clip" && i + 1 < argc) {
      only_clips.push_back(argv[++i]);
    } else if (a == "--kinds" && i + 1 < argc) {
      specs.push_back(argv[++i]);
    } else if (a == "--blender-rotate-mode" && i + 1 < argc) {
      blender_mode = argv[++i];
      if (blender_mode != "NATIVE" && blender_mode != "QUATERNION")
        return std::fprintf(stderr, "relayout_bench: --blender-rotate-mode NATIVE or QUATERNION\n"), 2;
    } else if (a == "--keep") {
      keep_files = true;
    } else if (a == "--tools" && i + 1 < argc) {
      std::stringstream list(argv[++i]);
      std::string t;
      while (std::getline(list, t, ','))
        if (!t.empty()) tool_names.push_back(t);
    } else {
      if (a.rfind("--benchmark_filter", 0) == 0) timing = true;
      rest.push_back(argv[i]);
    }
  }
  std::vector<fs::path> clips = Clips(set);
  if (clips.empty()) {
    std::fprintf(stderr, "relayout_bench: no .bvh files in %s (set MOGRAPH_DATA)\n", (DataDir() / set).c_str());
    return 2;
  }
  if (!only_clips.empty())
    std::erase_if(clips, [&](const fs::path& p) {
      return std::find(only_clips.begin(), only_clips.end(), p.stem().string()) == only_clips.end();
    });
  if (max_clips > 0 && clips.size() > max_clips) clips.resize(max_clips);
  if (clips.empty()) return std::fprintf(stderr, "relayout_bench: no clip left after --clip / --clips\n"), 2;
  if (specs.empty()) specs = Specs();
  std::vector<interop::ToolCommand> tools;
  for (const std::string& t : tool_names) {
    tools.push_back(interop::LocateTool(t, MOGRAPH_INTEROP_SCRIPTS));
    if (!tools.back().missing.empty())
      return std::fprintf(stderr, "relayout_bench: %s\n", tools.back().missing.c_str()), 2;
    if (t == "blender" && blender_mode != "NATIVE")
      tools.back().prefix = "env MOGRAPH_BLENDER_ROTATE_MODE=" + blender_mode + " " + tools.back().prefix;
  }
  if (work.empty()) {
    const std::string tmp = interop::Env("TMPDIR");
    std::string templ = (fs::path(tmp.empty() ? "/tmp" : tmp) / "relayout_bench.XXXXXX").string();
    if (!::mkdtemp(templ.data())) return std::fprintf(stderr, "relayout_bench: cannot make %s\n", templ.c_str()), 2;
    work = templ;
  }
  std::error_code ec;
  fs::create_directories(work, ec);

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
              clips.size(), (DataDir() / set).c_str(), total_frames, write.precision,
              static_cast<unsigned long long>(options.seed));
  auto reader_name = [&](const interop::ToolCommand& t) {
    return t.name == "blender" && blender_mode != "NATIVE" ? "blender-" + blender_mode : t.name;
  };
  for (const auto& t : tools) std::printf(", %s", reader_name(t).c_str());
  std::printf("; every frame; errors in body lengths (AnalyzeBody's median standing height)\n");
  std::printf("%-76s %-18s %-9s %5s %5s %7s %10s  %s\n", "kinds", "reader", "offsets", "files", "over", "frames",
              "max (bl)", "where (clip, joint, frame)");

  std::vector<Row> rows;
  std::map<std::string, double> tool_seconds;
  bool ok = true;
  auto emit = [&](Row row) {
    const bool pass = row.worst.error <= kTolerance && row.worst.failures.empty();
    ok = ok && pass;
    std::printf("%-76s %-18s %-9s %5d %5d %7ld %10.3g  %s%s\n", row.spec.c_str(), row.reader.c_str(),
                row.variant.c_str(), row.worst.files, row.worst.over, row.worst.frames, row.worst.error,
                Where(row.worst).c_str(), pass ? "" : "  FAIL");
    for (const std::string& f : row.worst.failures) std::printf("    %s\n", f.c_str());
    std::fflush(stdout);
    rows.push_back(std::move(row));
  };
  for (size_t si = 0; si < specs.size(); ++si) {
    const std::string& spec = specs[si];
    auto steps = core::ParseRelayoutSpec(spec);
    if (!steps.ok()) return std::fprintf(stderr, "%s\n", steps.error().message.c_str()), 2;
    const fs::path dir = work / ("kinds" + std::to_string(si));
    fs::create_directories(dir, ec);
    std::vector<Written> written;
    Worst fk_keep, fk_zero;  // keep: every clip's first file (keep or keep=zero)
    for (size_t c = 0; c < originals.size(); ++c) {
      const Original& o = originals[c];
      auto r = core::Relayout(o.motion, *steps, options);
      if (!r.ok()) return std::fprintf(stderr, "%s: %s\n", o.name.c_str(), r.error().message.c_str()), 2;
      std::string previous;
      for (const bool keep : {true, false}) {
        core::BvhWriteOptions wo = write;
        wo.keep_position_offsets = keep;
        const std::string text = core::FormatBvh(r->motion, wo);
        if (text == previous) {  // no OFFSET on a position axis: one file for both
          written.back().variant = "keep=zero";
          continue;
        }
        previous = text;
        const std::string variant = keep ? "keep" : "zero";
        Written w;
        w.clip = static_cast<int>(c);
        w.variant = variant;
        w.bvh = dir / (o.name + "." + variant + ".bvh");
        std::ofstream(w.bvh, std::ios::binary) << text;
        auto back = core::ParseBvh(text, w.bvh.filename().string());
        if (!back.ok()) return std::fprintf(stderr, "%s\n", back.error().message.c_str()), 2;
        w.read = std::move(back).value();
        const core::Skeleton& sk = w.read.skeleton();
        const core::Skeleton& rs = r->motion.skeleton();
        w.source.assign(sk.num_joints(), -1);
        for (int k = 0; k < sk.num_joints(); ++k) {
          const int j = rs.Find(sk.joint(k).name);
          if (j < 0) return std::fprintf(stderr, "%s: joint '%s' not in the relayout\n", o.name.c_str(),
                                         sk.joint(k).name.c_str()), 2;
          w.source[k] = r->source_joint[j];
        }
        w.A = r->world_scale * r->world_rotation;
        w.scale = r->world_scale;
        w.position_offsets = HasOffsetsOnPositionAxes(sk);
        Compare(OurReading(w.read), w, o, keep ? &fk_keep : &fk_zero);
        written.push_back(std::move(w));
      }
    }
    // One label per row: "keep=zero" when no clip of these kinds has OFFSETs on position axes.
    auto label = [&](bool keep) {
      for (const Written& w : written)
        if (w.variant != "keep=zero") return std::string(keep ? "keep" : "zero");
      return std::string("keep=zero");
    };
    emit({spec, "fk", label(true), fk_keep});
    if (fk_zero.files > 0) emit({spec, "fk", label(false), fk_zero});
    for (const interop::ToolCommand& tool : tools) {
      // three.js adds OFFSET to position channels: it reads the files without OFFSETs there.
      std::vector<const Written*> batch;
      for (const Written& w : written)
        if (tool.name != "three" || !w.position_offsets) batch.push_back(&w);
      const fs::path list = dir / (tool.name + ".list");
      {
        std::ofstream out(list);
        for (const Written* w : batch) out << w->bvh.string() << "\t" << w->bvh.string() << "." << tool.name << ".json\n";
      }
      const auto t0 = std::chrono::steady_clock::now();
      const std::string err = interop::Run(tool.prefix + " --batch " + interop::Quote(list), dir / (tool.name + ".log"),
                                           4 * 3600);
      tool_seconds[tool.name] += Seconds(t0);
      if (!err.empty()) return std::fprintf(stderr, "relayout_bench: %s: %s\n", spec.c_str(), err.c_str()), 2;
      Worst keep, zero;
      for (const Written* w : batch) {
        Worst* into = w->variant == "zero" ? &zero : &keep;
        auto reading = interop::ReadTool(tool.name, w->bvh.string() + "." + tool.name + ".json", w->read.skeleton());
        if (!reading.ok()) {
          ++into->files;
          into->failures.push_back(originals[w->clip].name + " (" + w->variant + "): " + reading.error().message);
          continue;
        }
        Compare(*reading, *w, originals[w->clip], into);
      }
      if (keep.files > 0) emit({spec, reader_name(tool), label(true), keep});
      if (zero.files > 0) emit({spec, reader_name(tool), label(false), zero});
    }
    if (!keep_files) fs::remove_all(dir, ec);
  }
  if (!keep_files) fs::remove(work, ec);  // only when empty (a given --work keeps other files)

  std::printf("\n| kinds | reader | OFFSETs | files | over 1e-5 | frames | max error (bl) | where (clip, joint, frame) |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (const Row& r : rows)
    std::printf("| %s | %s | %s | %d | %d | %ld | %.2g | %s |\n", r.spec.c_str(), r.reader.c_str(), r.variant.c_str(),
                r.worst.files, r.worst.over, r.worst.frames, r.worst.error, Where(r.worst).c_str());
  std::printf("\nwall clock %.0f s", Seconds(t_start));
  for (const auto& [name, s] : tool_seconds) std::printf(", %s %.0f s", name.c_str(), s);
  std::printf("; %s\n", ok ? "every error within 1e-5 body lengths" : "FAILED (rows marked FAIL)");

  if (timing) {
    benchmark::RegisterBenchmark("RelayoutAllKindsAndFormat", BM_RelayoutAndFormat, clips.front());
    int n = static_cast<int>(rest.size());
    benchmark::Initialize(&n, rest.data());
    benchmark::RunSpecifiedBenchmarks();
  }
  return ok ? 0 : 1;
}
