// BuildParams <-> JSON, the "params" object of POST /v1/graphs and of graph metadata.
//
//   {"fps": 30, "window_s": 0.333, "threshold": 0.05 | "auto" | null,
//    "contacts": true, "mode": "auto" | "dense" | "candidates",
//    "dense_limit_frames": 40000, "knn": 128, "min_clip_frames": 0,
//    "trim_hygiene": true, "merge_subjects": true, "image_size": 1024,
//    "up_axis": "auto" | "y" | "z"}
//
// One key per graph::VisitBuildParams field (the graph file's params records); the
// reader, the writer and the OpenAPI schema are all written from that list.
// Every field is optional (absent = the value in `defaults`: the BuildParams default,
// or the server's, e.g. `mograph serve --up z`). threshold is unit-free
// (RMS aligned point distance / body length); "auto" or null = automatic. Unknown
// fields and wrong types are refused with the field path ("params.fps: expected
// number, got string"); ranges are checked by graph::ValidateBuildParams.
#pragma once

#include <string_view>

#include "api/json_fields.h"
#include "graph/build_params.h"

namespace mg::api {

Result<graph::BuildParams> BuildParamsFromJson(const Json& value, std::string_view path = "params",
                                               const graph::BuildParams& defaults = {});
// Every field, threshold as a number or "auto"; BuildParamsFromJson reads it back unchanged.
Json BuildParamsToJson(const graph::BuildParams& params);
// Its OpenAPI schema (components/schemas/BuildParams): types, enums, the BuildParams
// defaults and the field list's descriptions.
Json BuildParamsSchema();

}  // namespace mg::api
