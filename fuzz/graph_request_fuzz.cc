// libFuzzer target: the JSON body of POST /v1/graphs (api::ParseGraphCreateRequest
// with the server's default limits: clips, duplicates, params ranges, image size,
// dense limit). Any input must give a request or an error with a message - never
// a crash, a hang or unbounded memory. Seeds: fuzz/corpus_graph_request/.
// Run: bash fuzz/run_json_fuzz.sh graph 600
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "api/graph_info.h"
#include "api/limits.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view body(reinterpret_cast<const char*>(data), size);
  const mg::api::Limits limits;
  auto req = mg::api::ParseGraphCreateRequest(body, limits);
  if (req.ok()) {
    if (req->clips && req->clips->size() > static_cast<size_t>(limits.max_build_clips)) __builtin_trap();
    if (req->params.image_size > limits.max_image_size) __builtin_trap();
    if (req->params.dense_limit_frames > limits.max_dense_limit_frames) __builtin_trap();
    if (!mg::graph::ValidateBuildParams(req->params).ok()) __builtin_trap();
  } else if (req.error().message.empty()) {
    __builtin_trap();
  }
  return 0;
}
