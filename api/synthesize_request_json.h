// The body of POST /v1/graphs/{id}/synthesize -> graph::SynthesisRequest.
//
// The fields, their types, ranges and defaults are listed once, in the field table of
// synthesize_request_json.cc (kRequestFields), which the parser reads in order and the
// OpenAPI schema SynthesizeRequest is written from (GET /openapi.json; docs/api.md).
// The nested objects (start, constraints, a pose, a location, matching and its
// weights) are one field list each in the same file (api/object_fields.h), from which
// come their readers and their schemas.
//
// All fields are optional here; what makes a request complete (e.g. a path of at
// least 2 points unless constraints drive the walk, clips that exist) is decided
// by graph::ValidateRequest against the graph. This parser refuses unknown fields,
// wrong types, non-finite numbers and sizes beyond the server's limits, each with
// the field path: "path[1][0]: expected number, got string".
#pragma once

#include <cstddef>
#include <string_view>
#include <vector>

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

// The request's top-level fields are listed once, in synthesize_request_json.cc's
// field table (key, OpenAPI schema, description, reader, default): the parser reads
// them in its order, and the three functions below are written from it.
// The keys, in the parser's order (`mograph synth` tells a whole request body from a
// constraints object by them).
std::vector<std::string_view> SynthesizeRequestKeys();
// components/schemas/SynthesizeRequest: one property per key, with its type, range,
// enum names, default and description.
Json SynthesizeRequestSchema();
// {key: value} of every field that is one value (seed, fps, method, format, ...; not
// path, start, constraints, matching), as the request would spell it: the schema's
// defaults are SynthesizeCallValues(SynthesizeCall{}).
Json SynthesizeCallValues(const SynthesizeCall& call);

Result<SynthesizeCall> ParseSynthesizeRequest(std::string_view body, const SynthesizeLimits& limits = {});
// The "matching" object (motion matching's weights and knobs), also used by the session routes.
Status ReadMatchingOptions(const Json& value, graph::MotionMatchingOptions* out);
// components/schemas/MatchingOptions, from the same field list.
Json MatchingOptionsSchema();
// Same, from an already parsed document. `path_points` (may be null): the path,
// read from the text by ParseSynthesizeRequest (a long path as a tree would take
// about 11 x its text), moved into the request in place of the document's absent
// "path".
Result<SynthesizeCall> SynthesizeCallFromJson(const Json& body, const SynthesizeLimits& limits = {},
                                              std::vector<Eigen::Vector2d>* path_points = nullptr);

}  // namespace mg::api
