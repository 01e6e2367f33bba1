// Interop: do Blender's BVH importer and three.js's BVHLoader see the motion that our
// BVH files hold?
//
// For each case (a clip written by our writer: `mograph generate`, `mograph convert` of
// real clips in three conventions, a synthesized walk, two synthetic channel layouts, and
// the layouts of `mograph convert --relayout` of a real clip, each kind and all combined) the
// test writes the BVH file, runs the external loader on it (tests/interop/blender_import.py
// under `blender -b`, tests/interop/threejs_load.mjs under node) and compares, at every
// frame, the world position of every joint (and of every End Site the tool exposes) with
// our own forward kinematics (core/kinematics.h) of the same file as our reader reads it.
// Also: same number of frames, same frame time. Relayout cases are compared with the
// original clip too (through the relayout's joint map and world change). three.js adds
// OFFSET to position channels: on files with non-zero OFFSETs there (all-channels with
// --offsets keep) it is checked against that reading of the file, and shown to differ from
// ours (docs/interop.md, "The OFFSET convention").
//
// Axis and unit mapping:
// - three.js keeps the file's axes and units: compared as is.
// - Blender (import defaults axis_forward='-Z', axis_up='Y', global_scale=1) turns the
//   file's Y-up world into its Z-up one: file (x, y, z) is Blender (x, -z, y); units are
//   kept. The test maps Blender positions back with file = (bx, bz, -by).
// Tolerance: kTolerance x Skeleton::CharacteristicLength() (the body size), per joint per
// frame. Both tools store keys in single precision (Float32Array; Blender's float
// properties), which alone costs ~1e-7 of the coordinates' magnitude.
//
// External tools (each test skips itself, saying why, when its tool is missing):
//   blender: $MOGRAPH_BLENDER or `blender` on PATH;
//   three.js: node ($MOGRAPH_NODE or `node` on PATH) and the npm package `three` in
//     $MOGRAPH_THREE_DIR or $XDG_CACHE_HOME/mograph-interop (default ~/.cache/mograph-interop),
//     a directory holding node_modules/three. scripts/interop.sh installs both.
// $MOGRAPH_INTEROP_OUT: keep the written BVH and the tools' JSON there (default: a
// temporary directory removed at exit). $MOGRAPH_EXE: the `mograph` CLI to run (default:
// the one built with this test).
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "core/bvh_reader.h"
#include "core/bvh_writer.h"
#include "core/kinematics.h"
#include "core/locomotion_generator.h"
#include "core/relayout.h"
#include "core/rotation.h"
#include "graph/graph_builder.h"
#include "graph/synthesis.h"
#include "interop/interop_tools.h"
#include "test_data.h"

namespace mg::test {
namespace {

namespace fs = std::filesystem;
using core::Channel;
using interop::Env;
using interop::Quote;
using interop::ReadText;
using interop::Run;
using interop::ReadTool;
using interop::Reading;
using nlohmann::json;

constexpr double kTolerance = 1e-4;  // x CharacteristicLength, per joint and frame
constexpr double kPi = 3.14159265358979323846;

// One directory per test (ctest runs them in parallel processes; they must not share
// files), under $MOGRAPH_INTEROP_OUT or the process's temporary directory.
fs::path OutDir() {
  const std::string keep = Env("MOGRAPH_INTEROP_OUT");
  std::string name = "interop";
  if (const auto* info = testing::UnitTest::GetInstance()->current_test_info())
    name = std::string(info->test_suite_name()) + "." + info->name();
  for (char& c : name)
    if (c == '/') c = '.';
  const fs::path dir = (keep.empty() ? TempDir() : fs::path(keep)) / name;
  fs::create_directories(dir);
  return dir;
}

struct Tool {
  std::string name;                   // "blender", "three"
  std::string missing;                // why it cannot run ("" = available)
  std::function<std::string(const fs::path& bvh, const fs::path& json_out, const fs::path& log)> run;
};

// $MOGRAPH_REQUIRE_INTEROP: the tools scripts/test.sh installed, comma-separated
// ("blender,three"). A test whose tool is listed fails, instead of skipping, when the tool
// cannot be found or run.
bool Required(const std::string& tool) {
  std::stringstream list(Env("MOGRAPH_REQUIRE_INTEROP"));
  std::string t;
  while (std::getline(list, t, ','))
    if (t == tool) return true;
  return false;
}

// Skips (or, for a required tool, fails) the test when `tool` is missing.
#define MOGRAPH_REQUIRE_TOOL(tool)                                                                  \
  if (!(tool).missing.empty())                                                                      \
  return GTEST_MESSAGE_AT_(__FILE__, __LINE__, Required((tool).name) ? "required tool missing" : "Skipped", \
                           Required((tool).name) ? ::testing::TestPartResult::kFatalFailure                \
                                                 : ::testing::TestPartResult::kSkip)                       \
      << (tool).missing

// A located tool, run on one file.
Tool MakeTool(const std::string& name) {
  const interop::ToolCommand c = interop::LocateTool(name, MOGRAPH_INTEROP_SCRIPTS);
  Tool t{name, c.missing, nullptr};
  if (c.missing.empty())
    t.run = [prefix = c.prefix](const fs::path& bvh, const fs::path& out, const fs::path& log) {
      return Run(prefix + " " + Quote(bvh) + " " + Quote(out), log);
    };
  return t;
}
Tool Blender() { return MakeTool("blender"); }
Tool Three() { return MakeTool("three"); }

// ---------------------------------------------------------------------------------------
// The cases: each writes one BVH file with our writer and returns its path.

// A relayouted file's promise: its world positions are those of `original` (our reading of
// the file it was made from), through result's joint map and world change.
struct Identity {
  core::Motion original;
  core::RelayoutResult result;
};

struct Prepared {
  fs::path bvh;
  std::string skip;   // non-empty: the case cannot run here (data missing)
  std::string error;  // non-empty: preparing failed (a test failure)
  std::string note;   // how the file was made, when that varies
  std::shared_ptr<const Identity> identity;  // set for `mograph convert --relayout` cases
};

Prepared Fail(std::string e) { return {{}, "", std::move(e), "", nullptr}; }

// The `mograph` executable: $MOGRAPH_EXE, default the one built with this test.
std::string MographExe() {
  const std::string env = Env("MOGRAPH_EXE");
  return env.empty() ? std::string(MOGRAPH_EXE) : env;
}

Prepared MographCli(const std::string& args, const fs::path& out_bvh, const std::string& name) {
  const std::string err = Run(Quote(MographExe()) + " " + args, OutDir() / (name + ".mograph.log"));
  if (!err.empty()) return Fail(err);
  return {out_bvh, "", "", "", nullptr};
}

// `mograph convert` of a real clip (source file never copied; only our output is kept).
Prepared ConvertReal(const std::string& name, const std::string& sub, const std::string& file, const std::string& opts) {
  const fs::path in = DataDir() / sub / file;
  if (!fs::exists(in)) return {{}, "no data: " + in.string() + " (set MOGRAPH_DATA)", "", "", nullptr};
  const fs::path out = OutDir() / (name + ".bvh");
  return MographCli("convert " + Quote(in) + " " + Quote(out) + " " + opts, out, name);
}

Prepared Generated(const std::string& name) {
  const fs::path dir = OutDir() / (name + "_set");
  Prepared p = MographCli("generate --out " + Quote(dir), dir / "walk_left_60.bvh", name);
  return p;
}

// The floor path of the synthesized walk: 1.25 turns of a circle of radius 3 m (cm, the
// built-in set's units), so the root keeps turning past 360 degrees.
std::vector<Eigen::Vector2d> CirclePath() {
  std::vector<Eigen::Vector2d> path;
  const double radius = 300;
  for (int i = 0; i <= 80; ++i) {
    const double a = 2.5 * kPi * i / 80;
    path.emplace_back(radius * std::sin(a), radius * (1 - std::cos(a)));
  }
  return path;
}

// A walk synthesized along CirclePath on a graph of the built-in set: with `mograph build`
// + `mograph synth` when the CLI has `synth`, else through the library (graph/synthesis.h)
// and our writer.
Prepared SynthesizedWalk(const std::string& name) {
  const fs::path out = OutDir() / (name + ".bvh");
  const fs::path help = OutDir() / (name + ".help.log");
  const bool has_synth = Run(Quote(MographExe()) + " --help", help, 60).empty() &&
                         ReadText(help).find("\n  synth ") != std::string::npos;
  if (has_synth) {
    const fs::path graph = OutDir() / (name + ".graph"), path = OutDir() / (name + ".path.json");
    json pts = json::array();
    for (const Eigen::Vector2d& p : CirclePath()) pts.push_back({p.x(), p.y()});
    std::ofstream(path) << pts.dump();
    Prepared p = MographCli("build --out " + Quote(graph), out, name + ".build");
    if (!p.error.empty()) return p;
    p = MographCli("synth --graph " + Quote(graph) + " --path " + Quote(path) + " --out " + Quote(out) +
                       " --report " + Quote(OutDir() / (name + ".report.json")) + " --deadline-ms 5000",
                   out, name);
    p.note = "mograph build (built-in set) + mograph synth";
    return p;
  }
  auto built = graph::BuildGraph(core::GenerateLocomotionSet(), {}, graph::BuildParams{});
  if (!built.ok()) return Fail("build: " + built.error().message);
  graph::SynthesisRequest r;
  r.path = CirclePath();
  r.deadline_ms = 5000;
  auto res = graph::Synthesize(*built->graph, r);
  if (!res.ok()) return Fail("synthesize: " + res.error().message);
  const Status st = core::WriteBvhFile(res->motion, out);
  if (!st.ok()) return Fail(st.error().message);
  return {out, "", "", "graph::Synthesize + WriteBvhFile (this mograph has no synth command)", nullptr};
}

// A walk synthesized on a graph of the built-in set after every clip was re-expressed
// with `mograph convert --relayout spec`: the walk comes out in that layout (static
// ROOT, 6 channels per joint, bones along local X, Z up, ... as the sources), and the
// other tools must read it as our FK does. The circle is given in the variant's own
// floor coordinates (for Z up: x, y).
Prepared SynthesizedWalkInLayout(const std::string& name, const std::string& spec) {
  const fs::path gen = OutDir() / (name + ".gen"), var = OutDir() / (name + ".var");
  fs::create_directories(var);
  Prepared p = MographCli("generate --out " + Quote(gen), {}, name + ".generate");
  if (!p.error.empty()) return p;
  for (const auto& e : fs::directory_iterator(gen)) {
    if (e.path().extension() != ".bvh") continue;
    p = MographCli("convert " + Quote(e.path()) + " " + Quote(var / e.path().filename()) + " --relayout " + Quote(spec),
                   {}, name + ".convert." + e.path().stem().string());
    if (!p.error.empty()) return p;
  }
  const fs::path out = OutDir() / (name + ".bvh"), graph = OutDir() / (name + ".graph"),
                 path = OutDir() / (name + ".path.json");
  json pts = json::array();
  for (const Eigen::Vector2d& q : CirclePath()) pts.push_back({q.x(), q.y()});
  std::ofstream(path) << pts.dump();
  p = MographCli("build --bvh " + Quote(var) + " --out " + Quote(graph), out, name + ".build");
  if (!p.error.empty()) return p;
  p = MographCli("synth --graph " + Quote(graph) + " --path " + Quote(path) + " --out " + Quote(out) +
                     " --deadline-ms 5000",
                 out, name);
  p.note = "mograph generate + convert --relayout " + spec + " + build + synth";
  return p;
}

// Synthetic skeletons with the channel layouts real files use but the CMU sets do not:
// a static ROOT with 6 channels and a child (Hips) that carries the travel and turns
// 1.5 times around; 6 channels on non-root joints; position channels listed after or
// between rotation channels; orders XYZ, YZX, XZY, YXZ, ZXY, ZYX; a joint without
// channels; a joint with both a child and an End Site. `partial` adds what only some
// loaders accept: 1 and 2 rotation channels, position channels on some axes only.
struct JointSpec {
  std::string name;
  int parent;
  Eigen::Vector3d offset;
  std::string channels;  // e.g. "Xp Yp Zp Zr Xr Yr"
  std::optional<Eigen::Vector3d> end_site;
};

std::vector<Channel> ParseChannels(const std::string& s) {
  std::vector<Channel> out;
  std::stringstream ss(s);
  std::string tok;
  while (ss >> tok) {
    const int axis = tok[0] - 'X';
    out.push_back(static_cast<Channel>((tok[1] == 'r' ? 3 : 0) + axis));
  }
  return out;
}

// `orders`: every joint lists its rotation channels before its position channels or
// interleaved with them, positions in the orders Z X Y / Y Z X / X Z Y (not X Y Z), on
// the root, the travelling joint and non-root limbs; rotation orders ZXY, YXZ, XZY, ZYX.
std::vector<JointSpec> OrdersSpec() {
  return {
      {"Root", -1, {10, 0, -5}, "Zr Xr Yr Zp Xp Yp", std::nullopt},
      {"Hips", 0, {0, 90, 0}, "Yr Xr Zr Yp Zp Xp", std::nullopt},
      {"Spine", 1, {0, 10, 0}, "Xr Zp Zr Xp Yr Yp", std::nullopt},
      {"Chest", 2, {0, 15, 1}, "Zr Yr Xr", std::nullopt},
      {"Head", 3, {0, 20, 1}, "Yp Zr Zp Xr Xp Yr", Eigen::Vector3d(0, 10, 0)},
      {"LeftArm", 3, {15, 8, 0}, "Xr Zr Yr Xp Zp Yp", Eigen::Vector3d(20, 0, 0)},
      {"LeftLeg", 1, {9, -5, 0}, "Zr Xr Yr", std::nullopt},
      {"LeftFoot", 6, {0, -80, 0}, "Yr Xr Zr Zp Yp Xp", Eigen::Vector3d(0, -5, 15)},
      {"RightLeg", 1, {-9, -5, 0}, "Xr Zr Yr", std::nullopt},
      {"RightFoot", 8, {0, -80, 0}, "Zp Xp Yp Yr Xr Zr", Eigen::Vector3d(0, -5, 15)},
  };
}

// `partial` adds what only some loaders accept (see above).
std::vector<JointSpec> SixChannelSpec(bool partial) {
  return {
      {"Root", -1, {10, 0, -5}, "Xp Yp Zp Zr Yr Xr", std::nullopt},
      {"Hips", 0, {0, 90, 0}, "Xp Yp Zp Xr Yr Zr", std::nullopt},
      {"Spine", 1, {0, 10, 0}, partial ? "Yr" : "Yr Zr Xr", std::nullopt},
      {"Chest", 2, {0, 15, 1}, partial ? "Zr Xr Yr Yp" : "Zr Xr Yr Xp Yp Zp", std::nullopt},
      {"Neck", 3, {0, 12, 0}, "", std::nullopt},
      {"Head", 4, {0, 8, 1}, partial ? "Zr Xr" : "Xr Zr Yr", Eigen::Vector3d(0, 10, 0)},
      {"LeftArm", 3, {15, 8, 0}, "Yr Xr Zr", Eigen::Vector3d(20, 0, 0)},
      {"LeftHand", 6, {25, 0, 0}, partial ? "Zp Xr" : "Xp Xr Yp Yr Zp Zr", Eigen::Vector3d(8, 0, 0)},
      {"LeftLeg", 1, {9, -5, 0}, partial ? "Xp Zp Zr Yr Xr" : "Zr Yr Xr Xp Yp Zp", std::nullopt},
      {"LeftFoot", 8, {0, -80, 0}, "Zr Xr Yr", Eigen::Vector3d(0, -5, 15)},
      {"RightLeg", 1, {-9, -5, 0}, "Zr Yr Xr", std::nullopt},
      {"RightFoot", 10, {0, -80, 0}, "Zr Xr Yr", Eigen::Vector3d(0, -5, 15)},
  };
}

Prepared SyntheticLayout(const std::string& name, const std::vector<JointSpec>& spec) {
  // Written as given: the writer keeps each joint's channel list (bvh_writer_test.cc
  // ChannelsInAnyOrderGoToTheirOwnColumns checks the columns on the text).
  std::vector<core::Joint> joints;
  for (const JointSpec& s : spec) {
    core::Joint j;
    j.name = s.name;
    j.parent = s.parent;
    j.offset = s.offset;
    j.channels = ParseChannels(s.channels);
    j.end_site = s.end_site;
    joints.push_back(std::move(j));
  }
  auto sk = core::Skeleton::Create(std::move(joints));
  if (!sk.ok()) return Fail(sk.error().message);
  const auto skeleton = std::make_shared<const core::Skeleton>(std::move(sk.value()));
  const int frames = 240;
  const double dt = 1.0 / 60;
  core::Motion m(skeleton, dt, frames);
  for (int f = 0; f < frames; ++f) {
    const double t = f * dt;
    for (int j = 0; j < skeleton->num_joints(); ++j) {
      const core::Joint& jt = skeleton->joint(j);
      // Per rotation channel, a smooth angle curve; composed in listed order, so the
      // rotation is exactly representable in the joint's layout.
      Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
      int k = 0;
      for (Channel c : jt.channels) {
        if (!core::IsRotation(c)) continue;
        const double angle = 0.9 * std::sin(1.3 * t * (1 + 0.37 * j) + 0.7 * k + 0.3 * j);
        q = q * Eigen::Quaterniond(Eigen::AngleAxisd(angle, Eigen::Vector3d::Unit(core::ChannelAxis(c))));
        ++k;
      }
      if (jt.name == "Root") q = Eigen::Quaterniond::Identity();     // static ROOT
      if (jt.name == "Hips") q = core::YawRotation(3 * kPi * t / (frames * dt)) * q;  // 1.5 turns
      m.rotation(f, j) = q.normalized();
      const int slot = skeleton->translation_slot(j);
      if (slot < 0) continue;
      Eigen::Vector3d tr = jt.offset;  // axes without a position channel keep the OFFSET
      for (Channel c : jt.channels) {
        if (core::IsRotation(c)) continue;
        const int a = core::ChannelAxis(c);
        tr[a] = jt.offset[a] + 3 * std::sin(2.1 * t + a + j);
      }
      if (jt.name == "Root") tr = jt.offset;                          // static ROOT
      if (jt.name == "Hips") {                                        // travels on a circle
        const double a = 3 * kPi * t / (frames * dt);
        tr = Eigen::Vector3d(150 * std::sin(a), 90 + 2 * std::sin(6 * t), 150 * (1 - std::cos(a)));
      }
      m.translation(f, slot) = tr;
    }
  }
  const fs::path out = OutDir() / (name + ".bvh");
  const Status st = core::WriteBvhFile(m, out);
  if (!st.ok()) return Fail(st.error().message);
  return {out, "", "", "", nullptr};
}

// The layouts of issue 10, made by `mograph convert --relayout SPEC` from a real clip
// (cmu/06_10, trimmed, 30 fps: first `mograph convert --trim --fps 30`, then the relayout
// of that file, so that the original is a file our reader reads). `offsets` is convert's
// --offsets: keep (the layout's own OFFSETs: all-channels writes the first frame's
// positions there) or zero (what every loader reads alike). The same relayout is made
// in-process (same seed) for the joint map and the world change.
Prepared RelayoutCase(const std::string& name, const std::string& spec, const std::string& offsets) {
  Prepared base = ConvertReal(name + ".base", "cmu", "06_10.bvh", "--trim --fps 30");
  if (!base.skip.empty() || !base.error.empty()) return base;
  const fs::path out = OutDir() / (name + ".bvh");
  Prepared p = MographCli("convert " + Quote(base.bvh) + " " + Quote(out) + " --relayout " + Quote(spec) +
                              " --offsets " + offsets,
                          out, name);
  if (!p.error.empty()) return p;
  auto original = core::ReadBvhFile(base.bvh);
  if (!original.ok()) return Fail(original.error().message);
  auto steps = core::ParseRelayoutSpec(spec);
  if (!steps.ok()) return Fail(steps.error().message);
  auto r = core::Relayout(*original, *steps);
  if (!r.ok()) return Fail(r.error().message);
  p.identity = std::make_shared<const Identity>(Identity{std::move(original).value(), std::move(r).value()});
  p.note = "mograph convert --relayout " + spec + " --offsets " + offsets;
  return p;
}

struct Case {
  std::string name;
  std::function<Prepared()> prepare;
  std::vector<std::string> tools;  // the tools that read this layout
  std::string source;              // what the file is, for the log
};

const std::vector<Case>& Cases() {
  static const std::vector<Case> cases = {
      {"generated", [] { return Generated("generated"); }, {"blender", "three"},
       "mograph generate: walk_left_60.bvh (cm, ZXY joints, turning 60 deg/s)"},
      {"cmu_convert", [] { return ConvertReal("cmu_convert", "cmu", "06_10.bvh", "--trim --fps 30"); },
       {"blender", "three"}, "mograph convert cmu/06_10.bvh --trim --fps 30 (ZYX, 90-degree turns)"},
      {"cmu_daz", [] { return ConvertReal("cmu_daz", "cmu_daz", "12_01.bvh", ""); }, {"blender", "three"},
       "mograph convert cmu_daz/12_01.bvh (cm, root ZYX, joints ZXY)"},
      {"cmu_max", [] { return ConvertReal("cmu_max", "cmu_max", "131_01.bvh", "--fps 60"); }, {"blender", "three"},
       "mograph convert cmu_max/131_01.bvh --fps 60 (ZYX and ZXY mixed)"},
      {"synth_walk", [] { return SynthesizedWalk("synth_walk"); }, {"blender", "three"},
       "a walk synthesized on the built-in set along 1.25 turns of a 3 m circle"},
      {"synth_walk_relayout_all",
       [] {
         return SynthesizedWalkInLayout("synth_walk_relayout_all",
                                        "static-root,all-channels,bone-x,z-up,orders=random,rename");
       },
       {"blender", "three"},
       "a walk synthesized on the built-in set re-expressed with every relayout kind (output in that layout)"},
      {"layout_6ch", [] { return SyntheticLayout("layout_6ch", SixChannelSpec(false)); }, {"blender", "three"},
       "synthetic: static ROOT, travelling Hips, 6 channels on non-root joints, 6 orders"},
      // Blender 3.4's importer cannot read joints with 1 or 2 rotation channels (KeyError
      // in its rotation-order table) and gives axes without a position channel 0 instead
      // of OFFSET: see docs/interop.md. three.js reads both.
      {"layout_partial", [] { return SyntheticLayout("layout_partial", SixChannelSpec(true)); }, {"three"},
       "synthetic: 1 and 2 rotation channels, position channels on some axes"},
      {"layout_orders", [] { return SyntheticLayout("layout_orders", OrdersSpec()); }, {"blender", "three"},
       "synthetic: rotations before or between positions, positions in Z X Y / Y Z X / X Z Y order, on non-root "
       "joints, rotation orders ZXY, YXZ, XZY, ZYX"},
  };
  static const std::vector<Case> all = [] {
    std::vector<Case> out = cases;
    const std::string every = "static-root,all-channels,bone-x,z-up,scale=2.54,orders=random,rename";
    for (const std::string& spec : {std::string("static-root"), std::string("all-channels"), std::string("bone-x"),
                                    std::string("z-up"), std::string("scale=2.54"), std::string("orders=random"),
                                    std::string("rename"), every, std::string("standard"), every + ",standard"}) {
      std::string name = "relayout_" + (spec == every              ? std::string("all")
                                          : spec == every + ",standard" ? std::string("all_then_standard")
                                                                        : spec);
      for (char& c : name)
        if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
      out.push_back({name, [name, spec] { return RelayoutCase(name, spec, "keep"); }, {"blender", "three"},
                     "relayout of cmu/06_10 (trimmed, 30 fps): " + spec});
    }
    // The combined layout as our writer writes it by default (OFFSET 0 on position axes).
    out.push_back({"relayout_all_zero_offsets", [every] { return RelayoutCase("relayout_all_zero_offsets", every, "zero"); },
                   {"blender", "three"}, "relayout of cmu/06_10 (trimmed, 30 fps): all kinds, OFFSET 0 on position axes"});
    return out;
  }();
  return all;
}

// ---------------------------------------------------------------------------------------

struct Param {
  std::string tool;
  std::string case_name;
};

void PrintTo(const Param& p, std::ostream* os) { *os << p.tool << "/" << p.case_name; }

std::string ParamName(const testing::TestParamInfo<Param>& info) {
  return info.param.tool + "_" + info.param.case_name;
}

std::vector<Param> AllParams() {
  std::vector<Param> out;
  for (const char* tool : {"blender", "three"})
    for (const Case& c : Cases())
      for (const std::string& t : c.tools)
        if (t == tool) out.push_back({tool, c.name});
  return out;
}

// What a tool read, against our reader + FK of the same file.
struct Comparison {
  std::string version;
  int frames = 0, our_frames = 0, end_sites = 0, worst_frame = -1;
  double frame_time = 0, our_frame_time = 0, body = 1;
  double joint_max = 0, end_max = 0;  // file units
  std::string worst_joint;
  // The file has a non-zero OFFSET on an axis with a position channel: three.js then
  // reads channel + OFFSET there (docs/interop.md), not our FK.
  bool offsets_on_position_axes = false;
  // three.js only: against the three.js reading of the file (our FK with OFFSET added to
  // every position channel), which is ours when offsets_on_position_axes is false.
  double three_model_max = 0;
  // Relayout cases: against the original clip's world positions (through the relayout's
  // joint map and world change), joints and End Sites; -1 when not applicable.
  double identity_max = -1;
};

// Our reader's motion as three.js's BVHLoader reads it: a joint's translation is its
// position channels plus OFFSET on those axes (OFFSET alone on the others).
core::Motion ThreeJsReading(const core::Motion& m) {
  core::Motion out = m;
  const core::Skeleton& sk = m.skeleton();
  for (int s = 0; s < m.num_slots(); ++s) {
    const core::Joint& jt = sk.joint(sk.translated_joints()[s]);
    for (int f = 0; f < m.num_frames(); ++f)
      for (Channel c : jt.channels)
        if (!core::IsRotation(c)) out.translation(f, s)[core::ChannelAxis(c)] += jt.offset[core::ChannelAxis(c)];
  }
  return out;
}

bool HasOffsetsOnPositionAxes(const core::Skeleton& sk) {
  for (const core::Joint& jt : sk.joints())
    for (Channel c : jt.channels)
      if (!core::IsRotation(c) && jt.offset[core::ChannelAxis(c)] != 0) return true;
  return false;
}

Result<Comparison> Compare(const Tool& tool, const fs::path& bvh, const std::string& label,
                           const Identity* identity = nullptr) {
  auto read = core::ReadBvhFile(bvh);
  if (!read.ok()) return read.error();
  const core::Motion& m = read.value();
  const core::Skeleton& sk = m.skeleton();
  const fs::path json_path = OutDir() / (label + "." + tool.name + ".json");
  const std::string err = tool.run(bvh, json_path, OutDir() / (label + "." + tool.name + ".log"));
  if (!err.empty()) return MakeError(ErrorCode::kInternal, err);
  auto reading = ReadTool(tool.name, json_path, sk);
  if (!reading.ok()) return reading.error();
  const Reading& r = reading.value();
  if (static_cast<int>(r.joints.size()) != r.frames)
    return MakeError(ErrorCode::kInternal, tool.name + ": " + std::to_string(r.joints.size()) +
                                               " position rows for " + std::to_string(r.frames) + " frames");
  Comparison c;
  c.version = r.version;
  c.frames = r.frames;
  c.our_frames = m.num_frames();
  c.frame_time = r.frame_time;
  c.our_frame_time = m.frame_time();
  c.body = core::MaxFrameExtent(m);
  c.offsets_on_position_axes = HasOffsetsOnPositionAxes(sk);
  const core::Motion three = ThreeJsReading(m);
  // identity: joint k of the file -> the relayout's joint of that name -> its source.
  std::vector<int> source(sk.num_joints(), -1);
  Eigen::Matrix3d A = Eigen::Matrix3d::Identity();
  if (identity) {
    c.identity_max = 0;
    A = identity->result.world_scale * identity->result.world_rotation;
    const core::Skeleton& rs = identity->result.motion.skeleton();
    for (int k = 0; k < sk.num_joints(); ++k) {
      const int j = rs.Find(sk.joint(k).name);
      if (j < 0) return MakeError(ErrorCode::kNotFound, "relayout has no joint '" + sk.joint(k).name + "'");
      source[k] = identity->result.source_joint[j];
    }
    if (identity->original.num_frames() != m.num_frames())
      return MakeError(ErrorCode::kInternal, "relayout changed the frame count");
  }
  for (int f = 0; f < std::min(r.frames, m.num_frames()); ++f) {
    const core::GlobalPose pose = core::ForwardKinematics(m, f);
    if (tool.name == "three") {
      const core::GlobalPose tp = core::ForwardKinematics(three, f);
      for (int k = 0; k < sk.num_joints(); ++k) {
        c.three_model_max = std::max(c.three_model_max, (r.joints[f][k] - tp.positions[k]).norm());
        if (r.end_sites[f][k])
          c.three_model_max = std::max(c.three_model_max, (*r.end_sites[f][k] - core::EndSitePosition(sk, k, tp)).norm());
      }
    }
    if (identity) {
      const core::GlobalPose o = core::ForwardKinematics(identity->original, f);
      const core::Skeleton& os = identity->original.skeleton();
      for (int k = 0; k < sk.num_joints(); ++k) {
        if (source[k] < 0) continue;
        c.identity_max = std::max(c.identity_max, (r.joints[f][k] - A * o.positions[source[k]]).norm());
        if (r.end_sites[f][k] && os.joint(source[k]).end_site)
          c.identity_max =
              std::max(c.identity_max, (*r.end_sites[f][k] - A * core::EndSitePosition(os, source[k], o)).norm());
      }
    }
    for (int k = 0; k < sk.num_joints(); ++k) {
      const double e = (r.joints[f][k] - pose.positions[k]).norm();
      if (e > c.joint_max) {
        c.joint_max = e;
        c.worst_frame = f;
        c.worst_joint = sk.joint(k).name;
      }
      if (r.end_sites[f][k]) {
        c.end_max = std::max(c.end_max, (*r.end_sites[f][k] - core::EndSitePosition(sk, k, pose)).norm());
        if (f == 0) ++c.end_sites;
      }
    }
  }
  return c;
}

class InteropTest : public testing::TestWithParam<Param> {};

TEST_P(InteropTest, ToolSeesOurJointPositions) {
  const Param& p = GetParam();
  const Tool tool = p.tool == "blender" ? Blender() : Three();
  MOGRAPH_REQUIRE_TOOL(tool);
  const Case* c = nullptr;
  for (const Case& k : Cases())
    if (k.name == p.case_name) c = &k;
  ASSERT_NE(c, nullptr);
  const Prepared prep = c->prepare();
  if (!prep.skip.empty()) MOGRAPH_DATA_MISSING() << prep.skip;
  ASSERT_TRUE(prep.error.empty()) << prep.error;

  auto cmp = Compare(tool, prep.bvh, p.case_name, prep.identity.get());
  ASSERT_TRUE(cmp.ok()) << cmp.error().message;
  const Comparison& r = cmp.value();
  // three.js on a file with OFFSETs on position axes: it adds them (its convention), so
  // it must match the three.js reading of the file, not our FK.
  const bool three_displaced = p.tool == "three" && r.offsets_on_position_axes;
  std::ostringstream line;
  line.precision(3);
  line << "[interop] " << p.tool << " " << r.version << " | " << p.case_name << ": " << c->source
       << (prep.note.empty() ? "" : " (" + prep.note + ")") << " | "
       << r.our_frames << " frames, " << r.end_sites << " End Sites | max joint error " << r.joint_max / r.body
       << " x body (" << r.joint_max << " units, body " << r.body << ", frame " << r.worst_frame << " "
       << r.worst_joint << "), End Sites " << r.end_max / r.body << " x body";
  if (p.tool == "three") line << " | three.js reading (channel + OFFSET) " << r.three_model_max / r.body << " x body";
  if (r.identity_max >= 0) line << " | vs the original clip " << r.identity_max / r.body << " x body";
  if (three_displaced) line << " | OFFSETs on position axes: three.js adds them (expected)";
  line << " | frame time " << r.frame_time << " vs " << r.our_frame_time;
  std::cout << line.str() << "\n";
  RecordProperty("max_joint_error_rel", std::to_string(r.joint_max / r.body));
  RecordProperty("max_end_site_error_rel", std::to_string(r.end_max / r.body));

  EXPECT_EQ(r.frames, r.our_frames) << p.tool << " read a different number of frames";
  // Both tools keep the frame time in single precision.
  if (r.our_frames > 1) {
    EXPECT_NEAR(r.frame_time, r.our_frame_time, 1e-6 * r.our_frame_time) << p.tool;
  }
  if (p.tool == "three") {
    EXPECT_LE(r.three_model_max, kTolerance * r.body) << line.str();
  }
  if (three_displaced) {
    EXPECT_GT(r.joint_max, kTolerance * r.body) << "three.js did not add OFFSET to the position channels: " << line.str();
  } else {
    EXPECT_LE(r.joint_max, kTolerance * r.body) << line.str();
    EXPECT_LE(r.end_max, kTolerance * r.body) << line.str();
    // The relayout moved no world position, as this tool reads the file.
    if (r.identity_max >= 0) {
      EXPECT_LE(r.identity_max, kTolerance * r.body) << line.str();
    }
  }
}

// Controls: files that do NOT follow our writer's rules, to show that the comparison
// sees a disagreement and to pin down the tools' behaviour docs/interop.md describes.
// A root and a child with 3 position channels; the child's OFFSET is (0, 5, 0) and its
// channels say (0, 0, 0): our reader (and Blender) put the child at the channels,
// three.js at channels + OFFSET, 5 units off. This is why the writer writes OFFSET 0 on
// axes that have a position channel.
constexpr const char* kOffsetOnPositionAxes =
    "HIERARCHY\nROOT a\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
    "\tJOINT b\n\t{\n\t\tOFFSET 0 5 0\n\t\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
    "\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 10 0\n\t\t}\n\t}\n}\n"
    "MOTION\nFrames: 3\nFrame Time: 0.1\n"
    "1 2 3 0 0 0 0 0 0 0 0 0\n"
    "1 2 4 30 0 0 0 0 0 0 45 0\n"
    "1 2 5 60 10 0 0 0 0 10 90 0\n";

// A joint with a Yposition channel only and OFFSET z = 1 (as our writer writes it): our
// reader and three.js keep z = 1, Blender's importer puts the joint at z = 0.
constexpr const char* kPartialPositionAxes =
    "HIERARCHY\nROOT a\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
    "\tJOINT b\n\t{\n\t\tOFFSET 0 0 1\n\t\tCHANNELS 4 Yposition Zrotation Yrotation Xrotation\n"
    "\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 10 0\n\t\t}\n\t}\n}\n"
    "MOTION\nFrames: 3\nFrame Time: 0.1\n"
    "1 2 3 0 0 0 5 0 0 0\n"
    "1 2 4 30 0 0 6 0 45 0\n"
    "1 2 5 60 10 0 7 10 90 0\n";

Result<Comparison> CompareText(const Tool& tool, const std::string& label, const char* text) {
  const fs::path bvh = OutDir() / (label + ".bvh");
  std::ofstream(bvh, std::ios::binary) << text;
  return Compare(tool, bvh, label);
}

TEST(InteropControlTest, ThreeAddsOffsetToPositionChannels) {
  const Tool tool = Three();
  MOGRAPH_REQUIRE_TOOL(tool);
  auto c = CompareText(tool, "control_offset_on_position_axes", kOffsetOnPositionAxes);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_NEAR(c->joint_max, 5.0, 1e-5);  // joint b, moved by R_a * (0, 5, 0)
  EXPECT_NEAR(c->end_max, 5.0, 1e-5);
}

TEST(InteropControlTest, BlenderReplacesOffsetWithPositionChannels) {
  const Tool tool = Blender();
  MOGRAPH_REQUIRE_TOOL(tool);
  auto c = CompareText(tool, "control_offset_on_position_axes", kOffsetOnPositionAxes);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_LT(c->joint_max, 1e-5);
  EXPECT_LT(c->end_max, 1e-5);
}

TEST(InteropControlTest, ThreeKeepsOffsetOnAxesWithoutPositionChannel) {
  const Tool tool = Three();
  MOGRAPH_REQUIRE_TOOL(tool);
  auto c = CompareText(tool, "control_partial_position_axes", kPartialPositionAxes);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_LT(c->joint_max, 1e-5);
  EXPECT_LT(c->end_max, 1e-5);
}

// three.js's AnimationMixer binds a track to its bone by PropertyBinding, which cannot
// parse names with '.', ':', '/', '[' or ']' (Mixamo's "mixamorig:Hips"): such a joint
// is not animated (it keeps its rest pose). Our writer keeps names as they are.
TEST(InteropControlTest, ThreeLeavesJointsNamedWithColonUnanimated) {
  const Tool tool = Three();
  MOGRAPH_REQUIRE_TOOL(tool);
  std::string text = kPartialPositionAxes;
  text.replace(text.find("JOINT b"), 7, "JOINT rig:b");
  auto c = CompareText(tool, "control_colon_name", text.c_str());
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(c->worst_joint, "rig:b");
  EXPECT_GT(c->joint_max, 1.0);
}

TEST(InteropControlTest, BlenderZeroesAxesWithoutPositionChannel) {
  const Tool tool = Blender();
  MOGRAPH_REQUIRE_TOOL(tool);
  auto c = CompareText(tool, "control_partial_position_axes", kPartialPositionAxes);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_NEAR(c->joint_max, 1.0, 1e-5);  // joint b, moved by R_a * (0, 0, -1)
  EXPECT_NEAR(c->end_max, 1.0, 1e-5);
}

// The scripts' batch mode (many files in one process, positions in binary side files, as
// relayout_bench --tools uses it) shows exactly what the one-file mode shows, file by
// file: each import starts from an empty scene / a fresh loader.
void ExpectBatchEqualsSingle(const Tool& tool) {
  const interop::ToolCommand cmd = interop::LocateTool(tool.name, MOGRAPH_INTEROP_SCRIPTS);
  std::vector<Prepared> files = {Generated("batch_generated"), SyntheticLayout("batch_6ch", SixChannelSpec(false))};
  const fs::path list = OutDir() / "batch.list";
  {
    std::ofstream out(list);
    for (const Prepared& p : files) {
      ASSERT_TRUE(p.error.empty()) << p.error;
      out << p.bvh.string() << "\t" << p.bvh.string() << ".batch.json\n";
    }
  }
  ASSERT_EQ(Run(cmd.prefix + " --batch " + Quote(list), OutDir() / "batch.log"), "");
  for (const Prepared& p : files) {
    ASSERT_EQ(tool.run(p.bvh, p.bvh.string() + ".single.json", OutDir() / "single.log"), "");
    auto m = core::ReadBvhFile(p.bvh);
    ASSERT_TRUE(m.ok()) << m.error().message;
    auto single = ReadTool(tool.name, p.bvh.string() + ".single.json", m->skeleton());
    auto batch = ReadTool(tool.name, p.bvh.string() + ".batch.json", m->skeleton());
    ASSERT_TRUE(single.ok()) << single.error().message;
    ASSERT_TRUE(batch.ok()) << batch.error().message;
    EXPECT_EQ(batch->frames, m->num_frames()) << p.bvh;
    EXPECT_EQ(batch->frames, single->frames) << p.bvh;
    EXPECT_EQ(batch->frame_time, single->frame_time) << p.bvh;
    ASSERT_EQ(batch->joints.size(), single->joints.size()) << p.bvh;
    for (size_t f = 0; f < batch->joints.size(); ++f) {
      ASSERT_EQ(batch->joints[f], single->joints[f]) << p.bvh << " frame " << f;
      ASSERT_EQ(batch->end_sites[f], single->end_sites[f]) << p.bvh << " frame " << f;
    }
  }
}

TEST(InteropBatchTest, BlenderBatchEqualsOneFileMode) {
  const Tool tool = Blender();
  MOGRAPH_REQUIRE_TOOL(tool);
  ExpectBatchEqualsSingle(tool);
}

TEST(InteropBatchTest, ThreeBatchEqualsOneFileMode) {
  const Tool tool = Three();
  MOGRAPH_REQUIRE_TOOL(tool);
  ExpectBatchEqualsSingle(tool);
}

INSTANTIATE_TEST_SUITE_P(Interop, InteropTest, testing::ValuesIn(AllParams()), ParamName);

}  // namespace
}  // namespace mg::test
