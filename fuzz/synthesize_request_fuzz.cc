// libFuzzer target: the JSON body of POST /v1/graphs/{id}/synthesize
// (api::ParseSynthesizeRequest, with the server's default limits), including the
// BVH text of pose constraints. Any input must give a request or an error with a
// message - never a crash, a hang or unbounded memory (run with -rss_limit_mb);
// an accepted request is within the limits (sizes, deadline, expansions, fps).
// The path read straight from the text (api/json_fields.h ReadPointPairsText) is
// cross-checked against the tree reader on the same body: same points.
// Seeds: fuzz/corpus_synthesize/. Run: bash fuzz/run_json_fuzz.sh synthesize 600
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "api/limits.h"
#include "api/synthesize_request_json.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view body(reinterpret_cast<const char*>(data), size);
  const mg::api::Limits server;
  mg::api::SynthesizeLimits limits;
  limits.deadline_cap_ms = server.deadline_cap_ms;
  limits.max_expansions_cap = server.max_expansions_cap;
  limits.max_fps = server.max_output_fps;
  limits.max_path_points = server.max_path_points;
  limits.max_constraints = server.max_constraints;
  limits.json = mg::api::JsonShapeLimits{server.json_max_depth, server.json_max_elements};
  auto call = mg::api::ParseSynthesizeRequest(body, limits);
  if (call.ok()) {
    // What the parser promises: sizes within the limits, the deadline capped.
    if (call->request.path.size() > limits.max_path_points) __builtin_trap();
    if (call->request.poses.size() + call->request.locations.size() > limits.max_constraints) __builtin_trap();
    if (call->request.deadline_ms > limits.deadline_cap_ms) __builtin_trap();
    if (call->request.max_expansions > limits.max_expansions_cap) __builtin_trap();
    if (!(call->request.fps == 0 || (call->request.fps >= 1 && call->request.fps <= limits.max_fps))) __builtin_trap();
    mg::api::JsonShapeLimits unbounded = limits.json;
    unbounded.max_tree_ratio = 1e9;
    auto tree = mg::api::ParseJson(body, "body", unbounded);
    if (!tree.ok()) __builtin_trap();  // accepted by the fast path, refused by the reference
    auto reference = mg::api::SynthesizeCallFromJson(*tree, limits);
    if (!reference.ok() || reference->request.path != call->request.path) __builtin_trap();
  } else if (call.error().message.empty()) {
    __builtin_trap();
  }
  return 0;
}
