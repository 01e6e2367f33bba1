#include "api/report_json.h"

#include <cstdio>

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
  Json j;
  j["clips_in"] = r.clips_in;
  j["source_frames_in"] = r.source_frames_in;
  j["hygiene_clips_flagged"] = r.hygiene_clips_flagged;
  j["hygiene_frames_dropped"] = r.hygiene_frames_dropped;
  j["hygiene_findings"] = r.hygiene_findings;
  j["rejected_clips"] = r.rejected_clips;
  j["pieces"] = r.pieces;
  j["frames_in"] = r.frames_in;
  j["fps"] = r.fps;
  j["window_frames"] = r.window_frames;
  j["num_joints"] = r.num_joints;
  j["body_length"] = r.body_length;
  j["units_per_metre"] = r.units_per_metre;
  j["up_axis"] = r.up_axis;
  j["mode_used"] = r.mode_used;
  j["pairs_evaluated"] = r.pairs_evaluated;
  j["threshold"] = r.threshold;
  j["threshold_units"] = r.threshold_units;
  j["threshold_mode"] = r.threshold_mode;
  j["candidate_transitions"] = r.candidate_transitions;
  j["transitions"] = r.transitions;
  j["nodes"] = r.nodes;
  j["edges"] = r.edges;
  j["frames_kept"] = r.frames_kept;
  j["clips_kept"] = r.clips_kept;
  j["scc_share"] = r.scc_share;
  j["frames_discarded"] = r.frames_discarded;
  j["clips_discarded"] = r.clips_discarded;
  Json stages = Json::array();
  for (const auto& s : r.stages) stages.push_back({{"stage", s.stage}, {"seconds", s.seconds}});
  j["stages"] = std::move(stages);
  j["total_seconds"] = r.total_seconds;
  return j;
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
