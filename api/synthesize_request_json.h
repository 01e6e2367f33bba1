// The body of POST /v1/graphs/{id}/synthesize -> graph::SynthesisRequest.
//
//   {"path": [[x, z], ...],                       floor polyline, file units (world)
//    "start": {"clip": "07_01", "frame": 10},     optional start clip / frame
//    "start_position": [x, z], "start_heading_rad": 0.0,
//    "seed": 0,
//    "constraints": {"poses": [{"clip", "frame", "time_s", "tolerance_s"}],
//                    "locations": [{"position": [x, z], "time_s", "tolerance",
//                                   "facing_rad", "facing_tolerance_rad"}],
//                    "duration_s": 8.0},
//    "fps": 0, "deadline_ms": 2000, "max_expansions": 2000000,
//    "horizon_s": 3, "commit_s": 1, "foot_cleanup": true, "path_fitting": true,
//    "format": "bvh" | "json", "precision": 6,
//    "method": "graph_search" | "motion_matching",  how the walk is made (synthesis_request.h)
//    "matching": {"weights": {"foot_position", "foot_velocity", "travel_velocity",
//                             "trajectory_position", "trajectory_facing"},
//                 "search_interval_s": 0.1, "halflife_s": 0.1},   motion matching's knobs
//    "transitions": "blend" | "inertialize"}      graph search: how transitions are rendered
//
// All fields are optional here; what makes a request complete (e.g. a path of at
// least 2 points unless constraints drive the walk, clips that exist) is decided
// by graph::ValidateRequest against the graph. This parser refuses unknown fields,
// wrong types, non-finite numbers and sizes beyond the server's limits, each with
// the field path: "path[1][0]: expected number, got string".
#pragma once

#include <cstddef>
#include <string_view>

#include "api/json_fields.h"
#include "graph/synthesis_request.h"

namespace mg::api {

enum class OutputFormat { kBvh, kJson };

struct SynthesizeLimits {
  int deadline_cap_ms = 10000;             // deadline_ms above this is lowered to it
  long long max_expansions_cap = 50'000'000;
  size_t max_path_points = 100000;
  size_t max_constraints = 1000;           // poses + locations
  JsonShapeLimits json;                    // checked before the document is built
};

struct SynthesizeCall {
  graph::SynthesisRequest request;
  OutputFormat format = OutputFormat::kBvh;
  int precision = 6;                       // BVH significant digits (core::BvhWriteOptions)
  bool deadline_capped = false;            // deadline_ms asked for more than the cap (or was absent and the default exceeded it)
};

Result<SynthesizeCall> ParseSynthesizeRequest(std::string_view body, const SynthesizeLimits& limits = {});
// Same, from an already parsed document.
Result<SynthesizeCall> SynthesizeCallFromJson(const Json& body, const SynthesizeLimits& limits = {});

}  // namespace mg::api
