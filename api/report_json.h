// Reports as JSON: the build report of a graph ("stats" of GET /v1/graphs/{id}) and
// the synthesis report (format "json" of POST /v1/graphs/{id}/synthesize), plus the
// synthesis report's headline figures as HTTP response headers (format "bvh").
// Field names mirror the C++ structs; units as documented there (file units,
// seconds, body lengths (bl, core/body_analysis.h) for *_bl).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "api/json_fields.h"
#include "graph/build_report.h"
#include "graph/synthesis_request.h"

namespace mg::api {

// One key per graph::VisitBuildReport field (the graph file's report records; stages
// as [{"stage", "seconds"}]). `mograph build --json` / `info --json` print the same.
Json BuildReportToJson(const graph::BuildReport& report);
// Its OpenAPI schema (components/schemas/BuildReport), from the same field list.
Json BuildReportSchema();
// One key per field of graph/synthesis_report_fields.h's lists (nested for segments,
// search and constraints).
Json SynthesisReportToJson(const graph::SynthesisReport& report);
// The report as the API returns it (format "json") and `mograph synth --report` writes
// it: SynthesisReportToJson plus "deadline_ms", the deadline used.
Json SynthesisResponseReport(const graph::SynthesisReport& report, int deadline_ms);
// Its OpenAPI schema (components/schemas/SynthesisReport), from the same lists.
Json SynthesisReportSchema();

// Headline figures, in this order:
//   X-Mograph-Frames, X-Mograph-Duration-S, X-Mograph-Fps, X-Mograph-Progress,
//   X-Mograph-Path-Error-Mean, X-Mograph-Path-Error-Max, X-Mograph-Final-Distance
//   (file units), X-Mograph-Path-Error-Mean-Bl (body lengths), X-Mograph-Transitions,
//   X-Mograph-Expanded, X-Mograph-Search-Ms, X-Mograph-Deadline-Hit ("true"/"false"),
//   X-Mograph-Budget-Hit, X-Mograph-Constraints-Satisfied ("true" when every
//   reported constraint is met, the path's within its tolerance:
//   graph/path_constraint.h), X-Mograph-Warnings (how many warnings); then one
//   X-Mograph-Warning header per report warning, in order (printable ASCII, at
//   most 512 bytes each).
std::vector<std::pair<std::string, std::string>> ReportHeaders(const graph::SynthesisReport& report);

// The header names above (X-Mograph-Warning included), comma-separated (for Access-Control-Expose-Headers).
std::string ReportHeaderNames();

}  // namespace mg::api
