// mograph info FILE [--json]: what a file holds, decided from its content (not its
// name). BVH is built in; other formats (graph files...) plug in through
// RegisterInfoHandler (tools/cli.h).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <numbers>
#include <string_view>

#include "core/body_analysis.h"
#include "core/bvh_reader.h"
#include "core/foot_contact.h"
#include "core/hygiene.h"
#include "core/source_layout.h"
#include "core/travel.h"
#include "tools/cli.h"
#include "tools/cli_util.h"

namespace mg::cli {
namespace {

using nlohmann::json;
constexpr double kRadToDeg = 180.0 / std::numbers::pi;

struct InfoFormat {
  InfoSniffer looks_like;
  InfoHandler handler;
};

std::map<std::string, InfoFormat>& Formats() {
  static std::map<std::string, InfoFormat> formats;
  return formats;
}

// BVH text starts with the keyword HIERARCHY (any case; after blanks, blank lines or a
// UTF-8 byte order mark).
bool LooksLikeBvh(std::string_view head) {
  if (head.starts_with("\xEF\xBB\xBF")) head.remove_prefix(3);
  while (!head.empty() && std::isspace(static_cast<unsigned char>(head.front()))) head.remove_prefix(1);
  constexpr std::string_view kKeyword = "HIERARCHY";
  if (head.size() < kKeyword.size()) return false;
  for (size_t i = 0; i < kKeyword.size(); ++i)
    if (std::toupper(static_cast<unsigned char>(head[i])) != kKeyword[i]) return false;
  return head.size() == kKeyword.size() || std::isspace(static_cast<unsigned char>(head[kKeyword.size()]));
}

// The first bytes of the file, for the error message: printable ASCII kept, others as \xNN.
std::string Shown(std::string_view head) {
  std::string out;
  for (unsigned char c : head.substr(0, 16)) {
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      out += fmt::format("\\x{:02x}", c);
    }
  }
  return out;
}

// Everything `info` says about a BVH clip, as JSON; the text form is printed from it.
// Facts come from the frames (core/body_analysis.h): the clip is analysed and put in
// the canonical form the graph pipeline uses (Y up, the travel joint as root), and
// everything below is measured on that; joints are named as in the file.
json DescribeBvh(const std::string& path, core::UpAxis up) {
  const core::Motion source = Unwrap(core::ReadBvhFile(path));
  const core::BodyAnalysis analysis = Unwrap(core::AnalyzeBody({&source}, up));
  const core::Motion m = Unwrap(core::ToCanonical(source, analysis)).motion;
  const core::Skeleton& sk = m.skeleton();
  const core::Skeleton& ssk = source.skeleton();
  json out;
  out["file"] = path;
  out["format"] = "bvh";
  out["name"] = m.name();
  int end_sites = 0;
  for (const core::Joint& j : sk.joints()) end_sites += j.end_site.has_value();
  out["joints"] = ssk.num_joints();
  out["end_sites"] = end_sites;
  out["channels"] = ssk.num_channels();
  out["root"] = ssk.joint(0).name;
  out["body_length"] = analysis.body.body_length;
  out["units_per_metre"] = analysis.body.units_per_metre;
  out["units_per_metre_from"] = analysis.units_reason;
  out["up_axis"] = analysis.body.up_axis;
  out["up_axis_reason"] = analysis.up_reason;
  json statics = json::array();
  for (int j = 0; j < ssk.num_joints(); ++j)
    if (analysis.static_joint[j]) statics.push_back(ssk.joint(j).name);
  out["static_joints"] = statics;
  out["frames"] = m.num_frames();
  out["fps"] = m.fps();
  out["frame_time_s"] = m.frame_time();
  out["duration_s"] = m.duration();

  // Travel over the longest clean piece, so glitches (teleports) do not count as walking.
  const core::HygieneReport report = core::AnalyzeClip(m);
  const std::vector<core::FrameRange> ranges = core::CleanRanges(m, report, 2);
  core::FrameRange span{0, m.num_frames()};
  for (const core::FrameRange& r : ranges)
    if (span.size() == m.num_frames() || r.size() > span.size()) span = r;
  const core::Motion part = span.size() == m.num_frames() ? m : m.Slice(span.begin, span.end);
  const core::TravelFrame travel = core::EstimateTravelFrame({&part});
  const core::TravelStats stats = core::SummarizeTrajectory(core::ComputeFloorTrajectory(part, travel));
  out["travel"] = {
      {"joint", sk.joint(travel.joint).name},
      {"first_frame", span.begin},
      {"last_frame", span.end - 1},
      {"forward_local", {travel.forward_local.x(), travel.forward_local.y(), travel.forward_local.z()}},
      {"path_length", stats.path_length},
      {"net_distance", stats.net_distance},
      {"mean_speed", part.duration() > 0 ? stats.path_length / part.duration() : 0.0},
      {"heading_change_deg", stats.heading_change * kRadToDeg},
  };

  auto feet = core::DetectFootJoints(sk);
  if (!feet.ok()) {
    out["feet"] = json::array();
    out["feet_error"] = feet.error().message;
  } else {
    auto contacts = core::DetectContacts(m, feet.value());
    json list = json::array();
    for (int k = 0; k < 2; ++k) {
      const core::Foot& foot = feet->feet[k];
      json names = json::array();
      for (int j : foot.joints) names.push_back(sk.joint(j).name);
      json item = {{"side", k == 0 ? "left" : "right"},
                   {"ankle", sk.joint(foot.ankle()).name},
                   {"toe", sk.joint(foot.toe()).name},
                   {"joints", names}};
      if (contacts.ok()) item["contact_share"] = contacts->ContactShare(k);
      list.push_back(item);
    }
    out["feet"] = list;
    if (!contacts.ok()) out["feet_error"] = contacts.error().message;
  }

  json findings = json::array();
  for (const core::HygieneFinding& f : report.findings)
    findings.push_back({{"kind", core::HygieneKindName(f.kind)},
                        {"first_frame", f.first_frame},
                        {"last_frame", f.last_frame},
                        {"description", f.description}});
  out["hygiene"] = findings;
  json pieces = json::array();
  for (const core::FrameRange& r : ranges)
    pieces.push_back({{"begin", r.begin}, {"end", r.end}, {"frames", r.size()}});
  out["clean_pieces"] = pieces;
  return out;
}

void PrintBvhText(const json& d) {
  std::cout << d["file"].get<std::string>() << "\n";
  std::cout << fmt::format("  skeleton  {} joints ({} End Sites), {} channels, root {}, body length {:.4g} units\n",
                      d["joints"].get<int>(), d["end_sites"].get<int>(), d["channels"].get<int>(),
                      d["root"].get<std::string>(), d["body_length"].get<double>());
  std::cout << fmt::format("  units     {:.4g} units per metre (from the {}), up axis {} ({})\n",
                      d["units_per_metre"].get<double>(),
                      d["units_per_metre_from"] == "legs" ? "leg bones, 0.95 m" : "standing height, 1.50 m",
                      d["up_axis"].get<std::string>(),
                      d["up_axis_reason"].get<std::string>());
  if (!d["static_joints"].empty()) {
    std::cout << "  static   ";
    for (const json& n : d["static_joints"]) std::cout << " " << n.get<std::string>();
    std::cout << " (never move: left out of the body)\n";
  }
  std::cout << fmt::format("  frames    {} at {:.6g} fps (frame time {:.6g} s), {:.3f} s\n", d["frames"].get<int>(),
                      d["fps"].get<double>(), d["frame_time_s"].get<double>(), d["duration_s"].get<double>());
  const json& t = d["travel"];
  std::cout << fmt::format(
      "  travel    {} (local forward {:+.2f} {:+.2f} {:+.2f}), frames {}-{}: path {:.4g} units, start->end {:.4g} units, "
      "{:.4g} units/s, heading change {:+.1f} deg\n",
      t["joint"].get<std::string>(), t["forward_local"][0].get<double>(), t["forward_local"][1].get<double>(),
      t["forward_local"][2].get<double>(), t["first_frame"].get<int>(), t["last_frame"].get<int>(),
      t["path_length"].get<double>(), t["net_distance"].get<double>(), t["mean_speed"].get<double>(),
      t["heading_change_deg"].get<double>());
  std::cout << "  feet      ";
  if (d["feet"].empty()) {
    std::cout << "not found";
  } else {
    bool first = true;
    for (const json& f : d["feet"]) {
      if (!first) std::cout << ", ";
      first = false;
      std::cout << f["side"].get<std::string>() << " " << f["ankle"].get<std::string>();
      if (f["toe"] != f["ankle"]) std::cout << ".." << f["toe"].get<std::string>();
      if (f.contains("contact_share")) std::cout << fmt::format(" (contact {:.0f}%)", 100.0 * f["contact_share"].get<double>());
    }
  }
  if (d.contains("feet_error")) std::cout << " (" << d["feet_error"].get<std::string>() << ")";
  std::cout << "\n";
  const json& h = d["hygiene"];
  if (h.empty()) {
    std::cout << "  hygiene   clean\n";
  } else {
    std::cout << fmt::format("  hygiene   {} finding{}\n", h.size(), h.size() == 1 ? "" : "s");
    for (const json& f : h) std::cout << "    " << f["description"].get<std::string>() << "\n";
  }
  const json& p = d["clean_pieces"];
  std::cout << fmt::format("  clean     {} piece{}", p.size(), p.size() == 1 ? "" : "s");
  const char* sep = ": ";
  for (const json& r : p) {
    std::cout << fmt::format("{}frames {}-{}", sep, r["begin"].get<int>(), r["end"].get<int>() - 1);
    sep = ", ";
  }
  std::cout << "\n";
}

int InfoMain(const std::string& path, bool as_json, core::UpAxis up) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) Fail("info: " + path + ": no such file");
  if (std::filesystem::is_directory(path, ec)) Fail("info: " + path + ": is a directory, expected a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) Fail("info: " + path + ": cannot open the file for reading");
  std::string head(kInfoSniffBytes, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<size_t>(in.gcount()));
  if (head.empty()) Fail("info: " + path + ": empty file, expected BVH text or a mograph graph file");
  if (LooksLikeBvh(head)) {
    const json d = DescribeBvh(path, up);
    if (as_json) {
      PrintJson(d);
    } else {
      PrintBvhText(d);
    }
    return 0;
  }
  for (const auto& [name, format] : Formats())
    if (format.looks_like(head)) return format.handler(path, as_json);
  std::string known = "BVH text (starting with HIERARCHY)";
  for (const std::string& name : InfoFormats()) known += ", " + name;
  Fail("info: " + path + ": unknown content (starts with \"" + Shown(head) + "\"), expected one of: " + known);
}

}  // namespace

void RegisterInfoHandler(std::string format_name, InfoSniffer looks_like, InfoHandler handler) {
  Formats()[std::move(format_name)] = {std::move(looks_like), std::move(handler)};
}

std::vector<std::string> InfoFormats() {
  std::vector<std::string> out;
  for (const auto& [name, format] : Formats()) out.push_back(name);
  return out;
}

void AddInfoCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("info", "Describe a file: a BVH clip (skeleton, frames, travel, feet, hygiene)");
  auto path = std::make_shared<std::string>();
  auto as_json = std::make_shared<bool>(false);
  auto up = std::make_shared<std::string>("auto");
  cmd->add_option("FILE", *path, "The file to describe: BVH text or a mograph graph file (told apart by content)")
      ->required();
  cmd->add_flag("--json", *as_json, "Print one JSON object instead of text");
  cmd->add_option("--up", *up, "The BVH's up axis: y, z or auto (read from the frames)")
      ->check(CLI::IsMember({"y", "z", "auto"}));
  cmd->callback([path, as_json, up] { SetExitCode(InfoMain(*path, *as_json, *core::ParseUpAxis(*up))); });
}

}  // namespace mg::cli
