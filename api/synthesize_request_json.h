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
  long long max_expansions_cap = 50'000'000;  // max_expansions above this is lowered to it
  double max_fps = graph::kMaxOutputFps;     // fps above this is refused (0 = the graph's is always accepted)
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

// The request's scalar knobs, listed once: v(name, member, description) for each
// top-level field that sets one member of a SynthesizeCall (seed, fps, deadline_ms,
// max_expansions, horizon_s, commit_s, foot_cleanup, path_fitting, precision). The
// OpenAPI schema SynthesizeRequest takes their types, defaults (SynthesisRequest's own
// member initialisers) and descriptions from here (SynthesizeScalarSchemas).
template <class Call, class V>
void VisitSynthesizeScalars(Call& c, V&& v) {
  v("seed", c.request.seed, "breaks exact ties in the search reproducibly");
  v("fps", c.request.fps, "output frame rate (Hz), 1..240 (--max-output-fps); 0 = the graph's");
  v("deadline_ms", c.request.deadline_ms, "search deadline, wall clock (ms); capped by --deadline-cap-ms");
  v("max_expansions", c.request.max_expansions, "search node-expansion budget; capped by --max-expansions-cap");
  v("horizon_s", c.request.horizon_s, "optimisation horizon: how deep each search round looks (seconds), (0, 30]");
  v("commit_s", c.request.commit_s, "how much of each round's best walk is kept before the next (seconds), (0, horizon_s]");
  v("foot_cleanup", c.request.foot_cleanup, "foot-skate cleanup in the renderer");
  v("path_fitting", c.request.path_fitting,
    "after the search, bend the walk toward the path with smooth displacement maps (speed change and extra turning "
    "limited); false keeps the searched walk");
  v("precision", c.precision, "BVH significant digits, 1..17");
}
// {name: {"type", "default", "description"}} for every VisitSynthesizeScalars field.
Json SynthesizeScalarSchemas();

Result<SynthesizeCall> ParseSynthesizeRequest(std::string_view body, const SynthesizeLimits& limits = {});
// The "matching" object (motion matching's weights and knobs), also used by the session routes.
Status ReadMatchingOptions(const Json& value, graph::MotionMatchingOptions* out);
// Same, from an already parsed document. `path_points` (may be null): the path,
// read from the text by ParseSynthesizeRequest (a long path as a tree would take
// about 11 x its text), moved into the request in place of the document's absent
// "path".
Result<SynthesizeCall> SynthesizeCallFromJson(const Json& body, const SynthesizeLimits& limits = {},
                                              std::vector<Eigen::Vector2d>* path_points = nullptr);

}  // namespace mg::api
