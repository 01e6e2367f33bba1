#include "api/report_json.h"

#include <cstdio>
#include <type_traits>

namespace mg::api {
namespace {

std::string G(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

const char* kHeaderNames[] = {
    "X-Mograph-Frames",          "X-Mograph-Duration-S",      "X-Mograph-Fps",
    "X-Mograph-Progress",        "X-Mograph-Path-Error-Mean", "X-Mograph-Path-Error-Max",
    "X-Mograph-Final-Distance",  "X-Mograph-Path-Error-Mean-Bh", "X-Mograph-Transitions",
    "X-Mograph-Expanded",        "X-Mograph-Search-Ms",       "X-Mograph-Deadline-Hit",
    "X-Mograph-Budget-Hit",      "X-Mograph-Constraints-Satisfied",
};

}  // namespace

Json BuildReportToJson(const graph::BuildReport& r) {
  Json j = Json::object();
  graph::VisitBuildReport(r, [&j](const char* name, const auto& value, const char*) {
    using T = std::decay_t<decltype(value)>;
    if constexpr (std::is_same_v<T, std::vector<graph::StageTime>>) {
      Json stages = Json::array();
      for (const auto& s : value) stages.push_back({{"stage", s.stage}, {"seconds", s.seconds}});
      j[name] = std::move(stages);
    } else {
      j[name] = value;
    }
  });
  return j;
}

Json BuildReportSchema() {
  Json properties = Json::object();
  const graph::BuildReport defaults;
  graph::VisitBuildReport(defaults, [&properties](const char* name, const auto& value,
                                                              const char* description) {
    using T = std::decay_t<decltype(value)>;
    Json p;
    if constexpr (std::is_same_v<T, std::vector<graph::StageTime>>) {
      Json item = {{"type", "object"}};
      item["properties"] = {{"stage", {{"type", "string"}}}, {"seconds", {{"type", "number"}}}};
      p = {{"type", "array"}};
      p["items"] = std::move(item);
    } else if constexpr (std::is_same_v<T, std::vector<std::string>>) {
      p = {{"type", "array"}};
      p["items"] = {{"type", "string"}};
    } else if constexpr (std::is_same_v<T, std::string>) {
      p = {{"type", "string"}};
    } else if constexpr (std::is_integral_v<T>) {
      p = {{"type", "integer"}};
    } else {
      p = {{"type", "number"}};
    }
    p["description"] = description;
    properties[name] = std::move(p);
  });
  return {{"type", "object"}, {"description", "what the build did (the graph file stores the same fields)"},
          {"properties", std::move(properties)}};
}

Json SynthesisReportToJson(const graph::SynthesisReport& r) {
  Json j;
  Json segments = Json::array();
  for (const auto& s : r.segments)
    segments.push_back({{"clip", s.clip}, {"begin", s.begin}, {"end", s.end}, {"transition", s.transition}});
  j["segments"] = std::move(segments);
  j["transitions_used"] = r.transitions_used;
  j["frames"] = r.frames;
  j["duration_s"] = r.duration_s;
  j["fps"] = r.fps;
  j["path_error_mean"] = r.path_error_mean;
  j["path_error_max"] = r.path_error_max;
  j["final_distance"] = r.final_distance;
  j["path_error_mean_bh"] = r.path_error_mean_bh;
  j["path_error_max_bh"] = r.path_error_max_bh;
  j["arc_error_mean"] = r.arc_error_mean;
  j["arc_error_max"] = r.arc_error_max;
  j["arc_error_sum_sq"] = r.arc_error_sum_sq;
  j["arc_error_mean_bh"] = r.arc_error_mean_bh;
  j["arc_error_max_bh"] = r.arc_error_max_bh;
  j["progress"] = r.progress;
  j["search"] = {{"expanded", r.search.expanded},
                 {"seconds", r.search.seconds},
                 {"deadline_hit", r.search.deadline_hit},
                 {"budget_hit", r.search.budget_hit},
                 {"rounds", r.search.rounds}};
  j["fitting"] = {{"applied", r.fitting.applied},
                  {"max_offset", r.fitting.max_offset},
                  {"max_offset_bh", r.fitting.max_offset_bl},
                  {"max_heading_deg", r.fitting.max_heading_deg},
                  {"max_speed_change", r.fitting.max_speed_change},
                  {"max_extra_turn_deg_s", r.fitting.max_extra_turn_deg_s},
                  {"mean_error_before_bh", r.fitting.mean_error_before_bl},
                  {"mean_error_after_bh", r.fitting.mean_error_after_bl}};
  Json constraints = Json::array();
  for (const auto& c : r.constraints)
    constraints.push_back({{"kind", c.kind},
                           {"index", c.index},
                           {"error", c.error},
                           {"satisfied", c.satisfied},
                           {"detail", c.detail}});
  j["constraints"] = std::move(constraints);
  j["warnings"] = r.warnings;
  return j;
}

std::vector<std::pair<std::string, std::string>> ReportHeaders(const graph::SynthesisReport& r) {
  bool satisfied = true;
  for (const auto& c : r.constraints) satisfied = satisfied && c.satisfied;
  const std::string values[] = {
      std::to_string(r.frames),
      G(r.duration_s),
      G(r.fps),
      G(r.progress),
      G(r.path_error_mean),
      G(r.path_error_max),
      G(r.final_distance),
      G(r.path_error_mean_bh),
      std::to_string(r.transitions_used),
      std::to_string(r.search.expanded),
      G(r.search.seconds * 1000.0),
      r.search.deadline_hit ? "true" : "false",
      r.search.budget_hit ? "true" : "false",
      satisfied ? "true" : "false",
  };
  static_assert(sizeof(values) / sizeof(values[0]) == sizeof(kHeaderNames) / sizeof(kHeaderNames[0]));
  std::vector<std::pair<std::string, std::string>> out;
  for (size_t i = 0; i < std::size(kHeaderNames); ++i) out.emplace_back(kHeaderNames[i], values[i]);
  return out;
}

std::string ReportHeaderNames() {
  std::string out;
  for (const char* n : kHeaderNames) out += (out.empty() ? "" : ", ") + std::string(n);
  return out;
}

}  // namespace mg::api
