#include "api/report_json.h"

#include "api/fields_json.h"
#include "core/format.h"
#include "graph/synthesis_report_fields.h"


namespace mg::api {
namespace {

const char* kHeaderNames[] = {
    "X-Mograph-Frames",          "X-Mograph-Duration-S",      "X-Mograph-Fps",
    "X-Mograph-Progress",        "X-Mograph-Path-Error-Mean", "X-Mograph-Path-Error-Max",
    "X-Mograph-Final-Distance",  "X-Mograph-Path-Error-Mean-Bl", "X-Mograph-Transitions",
    "X-Mograph-Expanded",        "X-Mograph-Search-Ms",       "X-Mograph-Deadline-Hit",
    "X-Mograph-Budget-Hit",      "X-Mograph-Constraints-Satisfied", "X-Mograph-Warnings",
};

// A warning as a header value: printable ASCII only (no CR / LF), at most 512 bytes.
std::string HeaderText(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (out.size() >= 512) break;
    const unsigned char u = static_cast<unsigned char>(c);
    out += u >= 0x20 && u < 0x7f ? c : '?';
  }
  return out;
}

}  // namespace

Json BuildReportToJson(const graph::BuildReport& r) { return FieldsToJson(r); }

Json BuildReportSchema() {
  Json schema = FieldsSchema<graph::BuildReport>();
  schema["description"] = "what the build did (the graph file stores the same fields)";
  return schema;
}

Json SynthesisReportToJson(const graph::SynthesisReport& r) { return FieldsToJson(r); }

Json SynthesisResponseReport(const graph::SynthesisReport& r, int deadline_ms) {
  Json j = SynthesisReportToJson(r);
  j["deadline_ms"] = deadline_ms;
  return j;
}

Json SynthesisReportSchema() {
  Json schema = FieldsSchema<graph::SynthesisReport>();
  schema["description"] = "what the synthesis did (mograph synth --report writes the same)";
  schema["properties"]["deadline_ms"] = {{"type", "integer"},
                                         {"description", "the search deadline used (after the server's cap)"}};
  return schema;
}

std::vector<std::pair<std::string, std::string>> ReportHeaders(const graph::SynthesisReport& r) {
  bool satisfied = true;
  for (const auto& c : r.constraints) satisfied = satisfied && c.satisfied;
  const std::string values[] = {
      std::to_string(r.frames),
      core::General(r.duration_s),
      core::General(r.fps),
      core::General(r.progress),
      core::General(r.path_error_mean),
      core::General(r.path_error_max),
      core::General(r.final_distance),
      core::General(r.path_error_mean_bl),
      std::to_string(r.transitions_used),
      std::to_string(r.search.expanded),
      core::General(r.search.seconds * 1000.0),
      r.search.deadline_hit ? "true" : "false",
      r.search.budget_hit ? "true" : "false",
      satisfied ? "true" : "false",
      std::to_string(r.warnings.size()),
  };
  static_assert(sizeof(values) / sizeof(values[0]) == sizeof(kHeaderNames) / sizeof(kHeaderNames[0]));
  std::vector<std::pair<std::string, std::string>> out;
  for (size_t i = 0; i < std::size(kHeaderNames); ++i) out.emplace_back(kHeaderNames[i], values[i]);
  for (const std::string& w : r.warnings) out.emplace_back("X-Mograph-Warning", HeaderText(w));
  return out;
}

std::string ReportHeaderNames() {
  std::string out;
  for (const char* n : kHeaderNames) out += (out.empty() ? "" : ", ") + std::string(n);
  return out + ", X-Mograph-Warning";
}

}  // namespace mg::api
