// Every limit of `mograph serve`, in one place: what it bounds, its default (sized
// for a 2-core, 24 GB machine), its `mograph serve` flag and the HTTP status a
// request gets when it is over it. Each is enforced before the memory or CPU it
// guards is spent:
//   - connection limits and timeouts in server/connection.cc (before a request is
//     read, while it is read);
//   - the body limit before the body is read (Content-Length) or while it is read
//     (chunked: wire bytes counted as they arrive); compressed bodies are refused;
//   - JSON size, nesting and the tree's memory (at most 4 x the body + 1 MiB) before
//     the document tree is built (api/json_fields.h CheckJsonShape);
//   - the store's size (clips, graphs) before an upload is parsed or a build is
//     registered (server/store_quota.h);
//   - request contents (path points, constraints, build clips / frames / image
//     size) by the parsers and the Service before any search or build starts;
//   - synthesis length before the search (graph::SynthesisOptions), build time by
//     the build's own deadline.
// DescribeLimits lists them all (docs/api.md "Limits" and the served
// /openapi.json's x-mograph-limits come from the same list; a test checks that
// every flag appears in both).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace mg::api {

struct Limits {
  // ---- connections (server/connection.h) ----
  int max_connections = 256;          // --max-connections: connections served at once (one thread each)
  int max_queued_connections = 64;    // --max-queued-connections: accepted beyond that wait; more get 503
  int header_timeout_s = 10;          // --header-timeout-s: request line + headers complete within (408)
  int read_timeout_s = 10;            // --read-timeout-s: longest pause while a request is read (408)
  int body_timeout_s = 120;           // --body-timeout-s: whole body received within (408)
  int keep_alive_timeout_s = 5;       // --keep-alive-timeout-s: idle keep-alive connection closed after
  int write_timeout_s = 10;           // --write-timeout-s: longest pause while a response is written
  size_t max_header_bytes = 64 << 10; // --max-header-kb (KiB): request line + headers (431)
  // ---- request bodies ----
  size_t max_body_bytes = size_t{64} << 20;  // --max-body-mib (MiB; old name --max-body-mb): any body, chunked included (413)
  int json_max_depth = 64;                   // --json-max-depth: nesting of arrays / objects (400)
  size_t json_max_elements = 2'000'000;      // --json-max-elements: values in one document (400)
  // ---- synthesis ----
  size_t max_path_points = 100000;           // --max-path-points (400)
  size_t max_constraints = 1000;             // --max-constraints: poses + locations (400)
  double max_synth_seconds = 600;            // --max-synth-seconds: walk length whatever the constraints (400)
  long long max_synth_joint_frames = 16'000'000;  // --max-synth-joint-frames: output frames x joints (400)
  double max_output_fps = 240;               // --max-output-fps: a request's fps at most (400; <= graph::kMaxOutputFps)
  long long max_expansions_cap = 50'000'000; // --max-expansions-cap: a request's max_expansions is lowered to it
  int deadline_cap_ms = 10000;               // --deadline-cap-ms: a request's deadline_ms is lowered to it
  int max_syntheses = 0;                     // --max-syntheses: running at once; 0 = hardware threads
  int max_queued_syntheses = 32;             // --max-queued-syntheses: waiting for a slot; more get 503
  // ---- builds ----
  int max_build_clips = 1000;                // --max-build-clips: clips in one build (400; duplicates 400)
  long long max_build_frames = 1'000'000;    // --max-build-frames: frames after resampling to params.fps (400)
  int max_image_size = 4096;                 // --max-image-size: params.image_size (400)
  int max_dense_limit_frames = 100000;       // --max-dense-limit-frames: params.dense_limit_frames (400)
  int max_builds = 1;                        // --max-builds: builds running at once
  int max_queued_builds = 16;                // --max-queued-builds: builds waiting; more get 429
  int build_deadline_s = 3600;               // --build-deadline-s: a build running longer fails ("deadline")
  // ---- the store (--data-dir) ----
  int max_stored_clips = 10000;              // --max-stored-clips: clips in the store; an upload beyond gets 429
  int max_stored_graphs = 64;                // --max-stored-graphs: graphs in the store, any status; a build beyond gets 429
  long long max_stored_joint_frames = 100'000'000;  // --max-stored-joint-frames: frames x joints of the graphs held in memory (429)
  // ---- uploads ----
  double min_frame_time_s = 1e-4;            // --min-frame-time-s: Frame Time of an uploaded clip at least (400)
  double max_frame_time_s = 1.0;             // --max-frame-time-s: and at most (400)
};

struct LimitInfo {
  std::string name;     // "max_body_bytes"
  std::string flag;     // "--max-body-mib"
  std::string value;    // the value in the flag's unit: "64"
  std::string status;   // HTTP status when exceeded: "413", or "-" (lowered / queued / closed)
  std::string what;     // one line
};

// Every field of Limits, in declaration order, with `limits`' values.
std::vector<LimitInfo> DescribeLimits(const Limits& limits);

}  // namespace mg::api
