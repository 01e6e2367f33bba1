#include "api/limits.h"

#include "core/format.h"

namespace mg::api {
namespace {

std::string Int(long long v) { return std::to_string(v); }
std::string Real(double v) { return core::General(v); }

}  // namespace

std::vector<LimitInfo> DescribeLimits(const Limits& l) {
  return {
      {"max_connections", "--max-connections", Int(l.max_connections), "-",
       "connections served at once, one thread each (a slow or idle client holds only its own)"},
      {"max_queued_connections", "--max-queued-connections", Int(l.max_queued_connections), "503",
       "connections accepted beyond max_connections wait for a thread; more are answered 503 and closed"},
      {"header_timeout_s", "--header-timeout-s", Int(l.header_timeout_s), "408",
       "request line and headers must arrive within this many seconds (slowloris)"},
      {"read_timeout_s", "--read-timeout-s", Int(l.read_timeout_s), "408",
       "longest pause while a request is being received, seconds"},
      {"body_timeout_s", "--body-timeout-s", Int(l.body_timeout_s), "408", "the whole body must arrive within, seconds"},
      {"keep_alive_timeout_s", "--keep-alive-timeout-s", Int(l.keep_alive_timeout_s), "-",
       "an idle keep-alive connection is closed after, seconds"},
      {"write_timeout_s", "--write-timeout-s", Int(l.write_timeout_s), "-",
       "longest pause while a response is written (a client that stops reading is dropped), seconds"},
      {"max_header_bytes", "--max-header-kb", Int(static_cast<long long>(l.max_header_bytes >> 10)), "431",
       "request line + headers, KiB (2^10 bytes)"},
      {"max_body_bytes", "--max-body-mib", Real(static_cast<double>(l.max_body_bytes) / (1 << 20)), "413",
       "request body, MiB (2^20 bytes; --max-body-mb is the deprecated old name), whatever its framing (Content-Length or chunked; Content-Encoding is refused with 415, "
       "Transfer-Encoding other than chunked with 411)"},
      {"json_max_depth", "--json-max-depth", Int(l.json_max_depth), "400",
       "nesting depth of a JSON body, checked before the document is built"},
      {"json_max_elements", "--json-max-elements", Int(static_cast<long long>(l.json_max_elements)), "400",
       "values (numbers, strings, arrays, objects...) in a JSON body, checked before the document is built"},
      {"max_path_points", "--max-path-points", Int(static_cast<long long>(l.max_path_points)), "400",
       "points of a synthesize path"},
      {"max_constraints", "--max-constraints", Int(static_cast<long long>(l.max_constraints)), "400",
       "pose + location constraints of one synthesize request"},
      {"max_synth_seconds", "--max-synth-seconds", Real(l.max_synth_seconds), "400",
       "seconds of synthesized motion whatever the constraints ask (pose windows are cut there; at most 600)"},
      {"max_synth_joint_frames", "--max-synth-joint-frames", Int(l.max_synth_joint_frames), "400",
       "output frames x skeleton joints of one synthesis (bounds the output's memory at high fps)"},
      {"max_output_fps", "--max-output-fps", Real(l.max_output_fps), "400",
       "a synthesize request's fps, Hz (at most 240); fps 0 (the graph's own rate) on a graph built at a higher rate "
       "is rendered at this rate (the report warns)"},
      {"max_expansions_cap", "--max-expansions-cap", Int(l.max_expansions_cap), "-",
       "a synthesize request's max_expansions (search node expansions, the search's CPU) is lowered to this"},
      {"deadline_cap_ms", "--deadline-cap-ms", Int(l.deadline_cap_ms), "-",
       "a request's deadline_ms is lowered to this (the report warns); the deadline counts from the start of the "
       "synthesis, and a synthesis still running at 2 x deadline_ms + 1 s (writing its BVH text included) is stopped (503 "
       "deadline_exceeded)"},
      {"max_syntheses", "--max-syntheses", Int(l.max_syntheses), "-",
       "syntheses running at once (0 = hardware threads); the rest wait, within their deadline"},
      {"max_queued_syntheses", "--max-queued-syntheses", Int(l.max_queued_syntheses), "503",
       "syntheses waiting for a slot; more are answered 503 with Retry-After"},
      {"max_build_clips", "--max-build-clips", Int(l.max_build_clips), "400",
       "clips in one POST /v1/graphs (a clip listed twice is refused too)"},
      {"max_build_frames", "--max-build-frames", Int(l.max_build_frames), "400",
       "frames of a build's clips after resampling to params.fps (known from the stored clips before queueing)"},
      {"max_image_size", "--max-image-size", Int(l.max_image_size), "400", "params.image_size, pixels per side"},
      {"max_dense_limit_frames", "--max-dense-limit-frames", Int(l.max_dense_limit_frames), "400",
       "params.dense_limit_frames (the frame count up to which the dense distance matrix is used)"},
      {"max_builds", "--max-builds", Int(l.max_builds), "-", "builds running at once"},
      {"max_queued_builds", "--max-queued-builds", Int(l.max_queued_builds), "429",
       "builds waiting for a build worker; more are answered 429 with Retry-After"},
      {"build_deadline_s", "--build-deadline-s", Int(l.build_deadline_s), "-",
       "a build running longer is cancelled and recorded failed, seconds"},
      {"max_stored_clips", "--max-stored-clips", Int(l.max_stored_clips), "429",
       "clips in the store; POST /v1/clips beyond it is answered 429 store_full before the upload is parsed "
       "(delete a clip first)"},
      {"max_stored_graphs", "--max-stored-graphs", Int(l.max_stored_graphs), "429",
       "graphs in the store whatever their status (ready graphs stay in memory); POST /v1/graphs beyond it is answered "
       "429 store_full before anything is queued (delete a graph first); the server's own `default` is never refused"},
      {"max_stored_joint_frames", "--max-stored-joint-frames", Int(l.max_stored_joint_frames), "429",
       "frames x skeleton joints of the graphs held in memory (ready ones, and builds by their clips' frames at "
       "params.fps): a build that would pass it is answered 429 store_full before it is queued; about 90 bytes "
       "resident each"},
      {"min_frame_time_s", "--min-frame-time-s", Real(l.min_frame_time_s), "400",
       "smallest Frame Time of an uploaded clip, seconds"},
      {"max_frame_time_s", "--max-frame-time-s", Real(l.max_frame_time_s), "400",
       "largest Frame Time of an uploaded clip, seconds (a 2-frame clip cannot become millions of frames)"},
  };
}

}  // namespace mg::api
