// Blender's BVH importer and three.js's BVHLoader, driven from C++: where the tools are
// (LocateTool), how to run their dump scripts (tests/interop/blender_import.py under
// `blender -b`, tests/interop/threejs_load.mjs under node, one file or a batch), and what
// they showed, read back from the dumps in our skeleton's joint order and the file's own
// axes and units (ReadTool). Shared by the interop tests (tests/interop/interop_test.cc)
// and the whole-set identity run (bench/relayout_bench.cc --tools).
//
// Tool locations: $MOGRAPH_BLENDER or `blender` on PATH; node ($MOGRAPH_NODE or `node` on
// PATH) and the npm package `three` in $MOGRAPH_THREE_DIR or
// $XDG_CACHE_HOME/mograph-interop (default ~/.cache/mograph-interop), a directory holding
// node_modules/three. scripts/interop.sh installs both.
//
// A dump is one JSON object; its positions are inline ("heads" / "tails" for Blender,
// "positions" for three.js, one list of x, y, z per bone per frame) or, in the scripts'
// batch mode, in a little-endian side file named by "positions_file" (Blender: float32
// heads[frames][bones][3] then tails[frames][bones][3]; three.js: float64
// positions[frames][bones][3]).
//
// Mapping:
// - bones are matched to our joints by the name the tool gives them (Blender joins the
//   words of a name with '_' and keeps at most 63 bytes; three.js keeps the first word);
// - Blender (import defaults axis_forward='-Z', axis_up='Y', global_scale=1) shows a file
//   point (x, y, z) at Blender (x, -z, y): mapped back with file = (bx, bz, -by). A bone's
//   tail is its End Site when it has one longer than 0.002 units (Blender lengthens
//   shorter bones);
// - three.js keeps the file's axes; End Sites are bones named ENDSITE, whose parent says
//   whose.
#pragma once

#include <unistd.h>

#include <Eigen/Core>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "core/result.h"
#include "core/skeleton.h"

namespace mg::interop {

// ---------------------------------------------------------------------------------------
// Running the tools.

inline std::string Env(const char* name) {
  const char* v = std::getenv(name);
  return v && *v ? std::string(v) : std::string();
}

inline std::optional<std::filesystem::path> FindProgram(const std::string& env_name, const std::string& program) {
  const std::string env = Env(env_name.c_str());
  if (!env.empty()) return std::filesystem::exists(env) ? std::optional<std::filesystem::path>(env) : std::nullopt;
  std::stringstream path(Env("PATH"));
  std::string dir;
  while (std::getline(path, dir, ':')) {
    if (dir.empty()) continue;
    const std::filesystem::path p = std::filesystem::path(dir) / program;
    std::error_code ec;
    if (std::filesystem::is_regular_file(p, ec) && ::access(p.c_str(), X_OK) == 0) return p;
  }
  return std::nullopt;
}

inline std::string Quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

inline std::string ReadText(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs `command` under sh with a time limit, output to `log`; returns "" or a message
// with the end of the log.
inline std::string Run(const std::string& command, const std::filesystem::path& log, int timeout_s = 600) {
  const std::string full = "timeout " + std::to_string(timeout_s) + " " + command + " > " + Quote(log) + " 2>&1";
  const int rc = std::system(full.c_str());
  if (rc == 0) return "";
  std::string text = ReadText(log);
  if (text.size() > 3000) text = "..." + text.substr(text.size() - 3000);
  return "command failed (status " + std::to_string(rc) + "): " + full + "\n" + text;
}

// A tool's dump script, ready to run: `prefix + " " + Quote(IN.bvh) + " " + Quote(OUT.json)`
// for one file, `prefix + " --batch " + Quote(LIST)` for a list (the scripts' usage).
struct ToolCommand {
  std::string name;     // "blender", "three"
  std::string missing;  // why it cannot run ("" = available)
  std::string prefix;
};

// `scripts`: the directory holding blender_import.py and threejs_load.mjs.
inline ToolCommand LocateTool(const std::string& name, const std::filesystem::path& scripts) {
  namespace fs = std::filesystem;
  ToolCommand t{name, "", ""};
  if (name == "blender") {
    const auto blender = FindProgram("MOGRAPH_BLENDER", "blender");
    if (!blender)
      t.missing = "blender not found (set MOGRAPH_BLENDER or put blender on PATH; scripts/interop.sh installs it)";
    else
      t.prefix = Quote(*blender) + " -b --factory-startup --python-exit-code 3 --python " +
                 Quote(scripts / "blender_import.py") + " --";
    return t;
  }
  if (name != "three") {
    t.missing = "unknown tool '" + name + "' (blender or three)";
    return t;
  }
  const auto node = FindProgram("MOGRAPH_NODE", "node");
  if (!node) {
    t.missing = "node not found (set MOGRAPH_NODE or put node on PATH; scripts/interop.sh installs nodejs)";
    return t;
  }
  fs::path dir = Env("MOGRAPH_THREE_DIR");
  if (dir.empty()) {
    const std::string cache = Env("XDG_CACHE_HOME");
    dir = (cache.empty() ? fs::path(Env("HOME")) / ".cache" : fs::path(cache)) / "mograph-interop";
  }
  const fs::path modules = dir.filename() == "node_modules" ? dir : dir / "node_modules";
  if (!fs::exists(modules / "three" / "examples" / "jsm" / "loaders" / "BVHLoader.js")) {
    t.missing = "three.js not found in " + modules.string() +
                " (run scripts/interop.sh, which npm-installs `three` there, or set MOGRAPH_THREE_DIR)";
    return t;
  }
  t.prefix = "env NODE_PATH=" + Quote(modules) + " " + Quote(*node) + " " + Quote(scripts / "threejs_load.mjs");
  return t;
}

// ---------------------------------------------------------------------------------------
// Reading the dumps.

struct Reading {
  std::string version;
  int frames = 0;
  double frame_time = 0;
  std::vector<std::vector<Eigen::Vector3d>> joints;                    // [frame][our joint]
  std::vector<std::vector<std::optional<Eigen::Vector3d>>> end_sites;  // [frame][our joint]
};

// Blender joins the words of a name with '_' and keeps at most 63 bytes.
inline std::string BlenderName(const std::string& name) {
  std::stringstream ss(name);
  std::string w, out;
  while (ss >> w) out += (out.empty() ? "" : "_") + w;
  return out.substr(0, 63);
}

// three.js BVHLoader keeps the first word of a name.
inline std::string ThreeName(const std::string& name) {
  std::stringstream ss(name);
  std::string w;
  ss >> w;
  return w;
}

inline Result<nlohmann::json> LoadJson(const std::filesystem::path& p) {
  try {
    return nlohmann::json::parse(ReadText(p));
  } catch (const std::exception& e) {
    return MakeError(ErrorCode::kParse, p.string() + ": " + e.what());
  }
}

// A dump's positions, flat: [block][frame][bone][3] as doubles. Inline: the JSON lists
// named `keys` (one block each). Side file: `blocks` blocks of `Scalar` (float / double).
struct Positions {
  std::vector<double> v;
  size_t bones = 0, frames = 0;
  Eigen::Vector3d At(size_t block, size_t frame, size_t bone) const {
    const size_t o = ((block * frames + frame) * bones + bone) * 3;
    return {v[o], v[o + 1], v[o + 2]};
  }
};

template <class Scalar>
Result<Positions> LoadPositions(const nlohmann::json& j, const std::vector<std::string>& keys) {
  Positions p;
  p.bones = j.at("bones").size();
  p.frames = static_cast<size_t>(j.at("frames").get<int>());
  const size_t per_block = p.frames * p.bones * 3;
  if (j.contains("positions_file")) {
    const std::string file = j.at("positions_file").get<std::string>();
    const std::string bytes = ReadText(file);
    const size_t want = keys.size() * per_block * sizeof(Scalar);
    if (bytes.size() != want)
      return MakeError(ErrorCode::kParse, file + ": " + std::to_string(bytes.size()) + " bytes, expected " +
                                              std::to_string(want) + " (" + std::to_string(keys.size()) + " x " +
                                              std::to_string(p.frames) + " frames x " + std::to_string(p.bones) +
                                              " bones x 3 x " + std::to_string(sizeof(Scalar)) + ")");
    p.v.resize(keys.size() * per_block);
    for (size_t i = 0; i < p.v.size(); ++i) {
      Scalar s;
      std::memcpy(&s, bytes.data() + i * sizeof(Scalar), sizeof(Scalar));
      p.v[i] = static_cast<double>(s);
    }
    return p;
  }
  p.v.reserve(keys.size() * per_block);
  for (const std::string& key : keys) {
    const nlohmann::json& rows = j.at(key);
    if (rows.size() != p.frames)
      return MakeError(ErrorCode::kParse, "'" + key + "' has " + std::to_string(rows.size()) + " rows for " +
                                              std::to_string(p.frames) + " frames");
    for (const nlohmann::json& row : rows) {
      if (row.size() != 3 * p.bones)
        return MakeError(ErrorCode::kParse, "'" + key + "' row of " + std::to_string(row.size()) + " numbers for " +
                                                std::to_string(p.bones) + " bones");
      for (const nlohmann::json& x : row) p.v.push_back(x.get<double>());
    }
  }
  return p;
}

// The index in `bones` (the tool's list) of each of our joints, found by the name the
// tool gives it; End Site entries are not candidates.
inline Result<std::vector<size_t>> JointBones(const nlohmann::json& bones, const core::Skeleton& sk,
                                              const std::string& tool, std::string (*tool_name)(const std::string&)) {
  std::map<std::string, size_t> bone;
  for (size_t b = 0; b < bones.size(); ++b)
    if (!bones[b].value("end_site", false)) bone[bones[b].at("name").get<std::string>()] = b;
  std::vector<size_t> index(sk.num_joints());
  for (int k = 0; k < sk.num_joints(); ++k) {
    auto it = bone.find(tool_name(sk.joint(k).name));
    if (it == bone.end())
      return MakeError(ErrorCode::kNotFound, tool + " has no bone for joint '" + sk.joint(k).name + "'");
    index[k] = it->second;
  }
  return index;
}

inline Reading Header(const nlohmann::json& j) {
  Reading r;
  r.version = j.at("version").get<std::string>();
  r.frames = j.at("frames").get<int>();
  r.frame_time = j.at("frame_time").is_null() ? 0.0 : j.at("frame_time").get<double>();
  return r;
}

inline Result<Reading> ReadBlender(const nlohmann::json& j, const core::Skeleton& sk) {
  Reading r = Header(j);
  auto index = JointBones(j.at("bones"), sk, "blender", BlenderName);
  if (!index.ok()) return index.error();
  auto pos = LoadPositions<float>(j, {"heads", "tails"});
  if (!pos.ok()) return pos.error();
  // Blender world (Z up) back to the file's axes: file (x, y, z) = Blender (x, -z, y).
  auto to_file = [](const Eigen::Vector3d& b) { return Eigen::Vector3d(b.x(), b.z(), -b.y()); };
  for (size_t f = 0; f < pos->frames; ++f) {
    std::vector<Eigen::Vector3d> row(sk.num_joints());
    std::vector<std::optional<Eigen::Vector3d>> ends(sk.num_joints());
    for (int k = 0; k < sk.num_joints(); ++k) {
      row[k] = to_file(pos->At(0, f, (*index)[k]));
      // A bone's tail is its End Site, unless Blender lengthened a zero-length bone
      // (End Site offsets up to 0.001 units; 0.002 keeps clear of that rule).
      if (sk.joint(k).end_site && sk.joint(k).end_site->norm() > 0.002) ends[k] = to_file(pos->At(1, f, (*index)[k]));
    }
    r.joints.push_back(std::move(row));
    r.end_sites.push_back(std::move(ends));
  }
  return r;
}

inline Result<Reading> ReadThree(const nlohmann::json& j, const core::Skeleton& sk) {
  Reading r = Header(j);
  const nlohmann::json& bones = j.at("bones");
  auto index = JointBones(bones, sk, "three", ThreeName);
  if (!index.ok()) return index.error();
  // End Sites are bones named ENDSITE; their parent says whose.
  std::vector<std::optional<size_t>> end_bone(sk.num_joints());
  for (size_t b = 0; b < bones.size(); ++b) {
    if (!bones[b].at("end_site").get<bool>()) continue;
    const int parent = bones[b].at("parent").get<int>();
    for (int k = 0; k < sk.num_joints(); ++k)
      if (parent >= 0 && (*index)[k] == static_cast<size_t>(parent)) end_bone[k] = b;
  }
  for (int k = 0; k < sk.num_joints(); ++k)
    if (sk.joint(k).end_site.has_value() != end_bone[k].has_value())
      return MakeError(ErrorCode::kInvalidArgument, "three: End Site of joint '" + sk.joint(k).name + "' " +
                                                        (end_bone[k] ? "not in the file" : "missing"));
  auto pos = LoadPositions<double>(j, {"positions"});
  if (!pos.ok()) return pos.error();
  for (size_t f = 0; f < pos->frames; ++f) {
    std::vector<Eigen::Vector3d> row(sk.num_joints());
    std::vector<std::optional<Eigen::Vector3d>> ends(sk.num_joints());
    for (int k = 0; k < sk.num_joints(); ++k) {
      row[k] = pos->At(0, f, (*index)[k]);
      if (end_bone[k]) ends[k] = pos->At(0, f, *end_bone[k]);
    }
    r.joints.push_back(std::move(row));
    r.end_sites.push_back(std::move(ends));
  }
  return r;
}

// Reads a tool's dump ("blender" or "three"); a missing or mistyped field is an error,
// not an exception.
inline Result<Reading> ReadTool(const std::string& tool, const std::filesystem::path& p, const core::Skeleton& sk) {
  auto j = LoadJson(p);
  if (!j.ok()) return j.error();
  try {
    return tool == "blender" ? ReadBlender(*j, sk) : ReadThree(*j, sk);
  } catch (const std::exception& e) {
    return MakeError(ErrorCode::kParse, p.string() + ": " + e.what());
  }
}

}  // namespace mg::interop
