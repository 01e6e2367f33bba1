// The body of POST /v1/graphs/{id}/sessions: where a motion-matching session starts
// and its knobs, read and documented from one field list per object
// (api/object_fields.h), as the synthesis request is. The OpenAPI schema SessionStart
// (GET /openapi.json) is written from the same lists. Checks against the graph (the
// clip exists, the frame is inside it) are the server's (server/session_routes.cc).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>

#include "api/json_fields.h"
#include "core/result.h"
#include "graph/motion_matching.h"

namespace mg::api {

// "start": a clip frame.
struct SessionStartFrame {
  // A clip of the graph, by name (core::Motion::name); absent: the clip of the graph's
  // default start node (MotionGraph::default_start_node).
  std::optional<std::string> clip;
  // Graph frames of that clip, >= 0 (the server checks it against the clip's length);
  // absent: 0 when clip is given, else the default start node's frame.
  std::optional<int> frame;
};

struct SessionStart {
  SessionStartFrame start;
  // Where the start frame's travel joint is put on the world floor, (x, z) file units;
  // absent: where it is in its clip.
  std::optional<Eigen::Vector2d> position;
  // Its world heading, radians (atan2(fx, fz)); absent: its heading in its clip.
  std::optional<double> heading_rad;
  graph::MotionMatchingOptions matching;  // "matching": motion matching's knobs (MatchingOptions)
};

// Reads the body (an object; the server passes {} for an empty body). The message names
// the field: "start.frame: expected integer, got string", "position: expected [x, z]
// (2 numbers), got 3 values", "colour: unknown field (expected one of start, ...)".
Result<SessionStart> ReadSessionStart(const Json& body);
// components/schemas/SessionStart.
Json SessionStartSchema();

}  // namespace mg::api
