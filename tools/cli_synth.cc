// mograph synth --graph GRAPH [--path PATH.json] --out OUT.bvh [--report REPORT.json]
//   [--seed N] [--constraints C.json] [--fps F] [--deadline-ms MS] [--start CLIP[:FRAME|:source_frame=N|:source_time_s=S]]
//   [--method graph_search|motion_matching] [--transitions blend|inertialize]
// Synthesizes a walk along a floor path on a saved graph (graph/synthesis.h) and
// writes it as BVH, with the synthesis report as JSON beside it.
//
// Inputs are read with the HTTP API's parser (api/synthesize_request_json.h), so
// the CLI and POST /v1/graphs/{id}/synthesize accept the same JSON:
//   PATH.json  [[x, z], ...] or {"path": [[x, z], ...]}: the floor polyline, the
//              graph's file units (Y up, floor = XZ plane).
//   C.json     the request's "constraints" object ({"poses": [...], "locations":
//              [...], "duration_s": T}), or a whole request body (any field of
//              the HTTP request: "path", "constraints", "start", "horizon_s",
//              ...); a body's "path" replaces --path (both at once is refused).
// --seed, --fps, --deadline-ms, --start and --no-path-fitting override the same fields of a request body.
// REPORT.json is the report the HTTP API returns with format "json"
// (api/report_json.h SynthesisResponseReport: the report plus "deadline_ms").
// Both outputs are written atomically (core/file_io.h); on any error nothing is
// written and the command exits 1 with one line naming the file and field.
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include "api/json_fields.h"
#include "api/report_json.h"
#include "api/synthesize_request_json.h"
#include "core/bvh_writer.h"
#include "core/file_io.h"
#include "graph/graph_file.h"
#include "graph/synthesis.h"
#include "tools/cli.h"
#include "tools/cli_attribute.h"
#include "tools/cli_util.h"

namespace mg::cli {
namespace {

using api::Json;

// Input files are small documents; refuse anything absurd before reading it.
constexpr size_t kMaxInputBytes = size_t{256} << 20;

struct SynthArgs {
  std::string graph, path, out, report, constraints, start, method, transitions;
  std::optional<uint64_t> seed;
  std::optional<double> fps;
  std::optional<int> deadline_ms;
  bool no_path_fitting = false;
};

bool StartsWith(const std::string& s, std::string_view prefix) { return s.compare(0, prefix.size(), prefix) == 0; }

// A JSON document from a file; errors name the file.
Json ReadJsonFile(const std::string& file) {
  auto text = core::ReadFileToString(file, kMaxInputBytes);
  if (!text.ok()) Fail("synth: " + text.error().message);
  auto json = api::ParseJson(text.value(), file);
  if (!json.ok()) Fail("synth: " + json.error().message);
  return std::move(json.value());
}

// The error as the input it came from (cli_attribute.h).
std::string Attribute(const Error& e, const SynthArgs& a, bool constraints_object) {
  return AttributeError(e, SynthInputs{a.path, a.start, a.constraints, constraints_object});
}

// PATH.json and C.json -> one request body for the API's parser.
Json RequestBody(const SynthArgs& a, bool* constraints_object) {
  Json body = Json::object();
  *constraints_object = false;
  if (!a.constraints.empty()) {
    Json c = ReadJsonFile(a.constraints);
    if (!c.is_object()) Fail("synth: " + a.constraints + ": expected object, got " + api::JsonTypeName(c));
    // A whole request body: any field of POST /v1/graphs/{id}/synthesize
    // ("path" included, then --path is not needed); otherwise the "constraints" object.
    bool whole = false;
    for (std::string_view f : api::SynthesizeRequestKeys()) whole = whole || c.contains(std::string(f));
    if (whole) {
      if (c.contains("path") && !a.path.empty())
        Fail("synth: " + a.constraints + ": path: given twice (here and --path " + a.path + "); give one of them");
      body = std::move(c);
    } else {
      body["constraints"] = std::move(c);
      *constraints_object = true;
    }
  }
  if (!a.start.empty()) {
    // CLIP, CLIP:FRAME (a graph frame), CLIP:source_frame=N or CLIP:source_time_s=S (the
    // request's "start" fields: the source file's own frames or seconds, as GET
    // /v1/clips/{id} and `mograph info` count them); the clip's node nearest that frame.
    // Overrides a request body's "start"; the API's parser checks the values.
    const char* kUsage = "synth: --start: expected CLIP, CLIP:FRAME, CLIP:source_frame=N or CLIP:source_time_s=S "
                         "(FRAME, N whole numbers >= 0, S seconds >= 0), got '";
    Json st = Json::object();
    const size_t colon = a.start.rfind(':');
    std::string clip = a.start;
    if (colon != std::string::npos) {
      clip = a.start.substr(0, colon);
      std::string f = a.start.substr(colon + 1), key = "frame";
      for (const char* k : {"source_frame", "source_time_s", "frame"})
        if (StartsWith(f, std::string(k) + "=")) {
          key = k;
          f = f.substr(key.size() + 1);
          break;
        }
      std::optional<double> value;
      if (key == "source_time_s") value = ParseWhole<double>(f);
      else if (const auto whole = ParseWhole<long long>(f)) value = static_cast<double>(*whole);
      if (!value || !(*value >= 0) || *value > std::numeric_limits<int>::max())
        Fail(kUsage + a.start + "'");
      if (key == "source_time_s") st[key] = *value;
      else st[key] = static_cast<long long>(*value);
    }
    if (clip.empty()) Fail(kUsage + a.start + "'");
    st["clip"] = clip;
    body["start"] = std::move(st);
  }
  if (!a.method.empty()) body["method"] = a.method;
  if (!a.transitions.empty()) body["transitions"] = a.transitions;
  if (a.path.empty()) {
    if (!body.contains("path") && !body.contains("constraints"))
      Fail("synth: --path: required (or a request body with \"path\" or \"constraints\" in --constraints)");
    return body;
  }
  Json p = ReadJsonFile(a.path);
  if (p.is_object()) {
    for (auto it = p.begin(); it != p.end(); ++it)
      if (it.key() != "path") Fail("synth: " + a.path + ": " + it.key() + ": unknown field (expected only \"path\")");
    if (!p.contains("path")) Fail("synth: " + a.path + ": path: required ([[x, z], ...])");
    body["path"] = std::move(p["path"]);
  } else if (p.is_array()) {
    body["path"] = std::move(p);
  } else {
    Fail("synth: " + a.path + ": expected an array of [x, z] points or {\"path\": [...]}, got " + api::JsonTypeName(p));
  }
  return body;
}

void SynthMain(const SynthArgs& a) {
  bool constraints_object = false;
  const Json body = RequestBody(a, &constraints_object);
  api::SynthesizeLimits limits;
  limits.deadline_cap_ms = std::numeric_limits<int>::max();  // no server to protect: the request's own deadline
  limits.max_expansions_cap = std::numeric_limits<long long>::max();
  auto call_or = api::SynthesizeCallFromJson(body, limits);
  if (!call_or.ok()) Fail(Attribute(call_or.error(), a, constraints_object));
  api::SynthesizeCall call = std::move(call_or.value());
  graph::SynthesisRequest& req = call.request;
  if (a.seed) req.seed = *a.seed;
  if (a.fps) req.fps = *a.fps;
  if (a.deadline_ms) req.deadline_ms = *a.deadline_ms;
  if (a.no_path_fitting) req.path_fitting = false;

  const graph::LoadedGraph g = Unwrap(graph::LoadGraph(a.graph));
  const graph::MotionGraph& mg = *g.graph;
  if (const Status s = graph::ValidateRequest(mg, req); !s.ok())
    Fail(Attribute(s.error(), a, constraints_object));
  // The graph's tables, built once here as a server builds them at load (the one
  // request's method needs only its own).
  const graph::ServingGraphPtr serving = req.method == graph::SynthesisMethod::kMotionMatching
                                             ? graph::ServingGraph::Make(g.graph, g.matching)
                                             : graph::ServingGraph::ForSearch(g.graph);
  auto result = graph::Synthesize(*serving, req, graph::SynthesisOptions{});
  if (!result.ok()) Fail(Attribute(result.error(), a, constraints_object));
  const graph::SynthesisReport& rep = result->report;

  core::BvhWriteOptions write;
  write.precision = call.precision;
  if (const Status s = core::WriteBvhFile(result->motion, a.out, write); !s.ok())
    Fail("synth: --out: " + s.error().message);
  if (!a.report.empty()) {
    Json report = api::SynthesisResponseReport(rep, req.deadline_ms);
    if (const Status s = core::WriteFileAtomic(a.report, api::DumpJson(report, 2) + "\n"); !s.ok())
      Fail("synth: --report: " + s.error().message);
  }

  const double bl = mg.database().skeleton->CharacteristicLength();
  auto row = [](const char* key, const std::string& value) { std::cout << fmt::format("  {:<12} {}\n", key, value); };
  std::cout << a.out << "\n";
  row("frames", fmt::format("{} at {:.6g} fps ({:.2f} s of motion)", rep.frames, rep.fps, rep.duration_s));
  if (!req.path.empty())
    row("path", fmt::format("progress {:.3f}, mean deviation {:.3f} bl (max {:.3f}), arc-length error {:.3f} bl, final distance "
                       "{:.3g} units (body length {:.4g} units)",
                       rep.progress, rep.path_error_mean_bl, rep.path_error_max_bl, rep.arc_error_mean_bl,
                       rep.final_distance, bl));
  row("walk", fmt::format("{} segments, {} transitions", rep.segments.size(), rep.transitions_used));
  const std::string stalls = rep.search.replans + rep.search.backtracks > 0
                                 ? fmt::format(" ({} replanned, {} stall backtracks)", rep.search.replans, rep.search.backtracks)
                                 : "";
  const std::string narrowed =
      rep.search.narrowed_rounds > 0 ? fmt::format(", {} at a narrower beam (short limits)", rep.search.narrowed_rounds) : "";
  row("search", fmt::format("{} nodes expanded (+ {} greedy steps) in {:.3f} s, {} rounds{}{}{}{}", rep.search.expanded,
                       rep.search.greedy_steps, rep.search.seconds, rep.search.rounds, stalls, narrowed,
                       rep.search.deadline_hit ? ", deadline hit" : "", rep.search.budget_hit ? ", expansion budget hit" : ""));
  for (const graph::ConstraintError& c : rep.constraints)
    if (c.kind != graph::ConstraintKind::kPath) row("constraint", fmt::format("{}[{}] {}: {}", graph::ConstraintKindName(c.kind), c.index,
                                                   c.satisfied ? "met" : "NOT met", c.detail));
  // Warnings (a walk that stops short, a deadline or budget reached) also go to
  // stderr: a script that keeps only the BVH must still hear about them.
  for (const std::string& w : rep.warnings) {
    row("warning", w);
    std::cerr << "synth: warning: " << w << "\n";
  }
  if (!a.report.empty()) row("report", a.report);
}

}  // namespace

void AddSynthCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "synth", "Synthesize a walk along a floor path on a graph file and write it as BVH (plus a JSON report)");
  auto a = std::make_shared<SynthArgs>();
  cmd->add_option("--graph", a->graph, "Graph file (from 'mograph build')")->required();
  cmd->add_option("--path", a->path,
                  "Floor path file, JSON: [[x, z], ...] or {\"path\": [...]}, file units (optional when --constraints is a "
                  "request body with a path)");
  cmd->add_option("--out", a->out, "BVH file to write (atomically)")->required();
  cmd->add_option("--report", a->report, "Also write the synthesis report (the HTTP API's JSON report)");
  cmd->add_option("--seed", a->seed, "Seed breaking exact ties in the search (default 0)");
  cmd->add_option("--start", a->start,
                  "Start clip and frame: CLIP, CLIP:FRAME (a graph frame), CLIP:source_frame=N (a frame of the "
                  "source file, as 'mograph info' counts them) or CLIP:source_time_s=S (seconds into it); the "
                  "clip's node nearest that frame (default: the graph's default start)");
  cmd->add_option("--constraints", a->constraints,
                  "Constraints file, JSON: the request's \"constraints\" object, or a whole request body of POST "
                  "/v1/graphs/{id}/synthesize (its \"path\" then replaces --path)");
  cmd->add_option("--fps", a->fps, "Output frame rate (Hz), 1..240; default: the graph's")
      ->check(CLI::Range(1.0, 240.0));
  cmd->add_option("--deadline-ms", a->deadline_ms, "Search deadline, wall clock (default 2000)")
      ->check(CLI::Range(1, std::numeric_limits<int>::max()));
  cmd->add_option("--method", a->method,
                  "graph_search (default) or motion_matching (path following by motion matching on the same clips)")
      ->check(CLI::IsMember({"graph_search", "motion_matching"}));
  cmd->add_option("--transitions", a->transitions, "Graph search transitions: blend (default) or inertialize")
      ->check(CLI::IsMember({"blend", "inertialize"}));
  cmd->add_flag("--no-path-fitting", a->no_path_fitting,
                "Keep the searched walk as it is: no bending toward the path after the search (request path_fitting: false)");
  cmd->callback([a] {
    SynthMain(*a);
    SetExitCode(0);
  });
}

}  // namespace mg::cli
