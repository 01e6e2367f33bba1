#include "api/openapi.h"

#include <algorithm>
#include <cctype>

#include "api/build_params_json.h"
#include "api/report_json.h"
#include "api/session_request_json.h"
#include "api/synthesize_request_json.h"

namespace mg::api {
namespace {

// Keep in step with server/http_server.cc's route table (tests/server compares them)
// and with docs/api.md.
constexpr const char* kDocument = R"json(
{
  "openapi": "3.0.3",
  "info": {
    "title": "mograph",
    "version": "1",
    "description": "Motion graphs from BVH clips (Kovar, Gleicher, Pighin 2002): upload clips, build graphs, synthesize motion along floor paths. Lengths are in the clips' own file units (Y up, floor = XZ), times in seconds, angles in radians. Writes (POST, DELETE) need 'Authorization: Bearer <token>' when the server runs with --token. Every error is {\"error\":{\"code\",\"message\"}}."
  },
  "servers": [{"url": "http://localhost:8080"}],
  "components": {
    "securitySchemes": {"bearer": {"type": "http", "scheme": "bearer"}},
    "parameters": {
      "ClipRef": {"name": "id", "in": "path", "required": true, "description": "Clip id ([a-z0-9]{12}) or clip name ([A-Za-z0-9._-], 1..64 characters, not starting with '.')", "schema": {"type": "string", "pattern": "^[A-Za-z0-9_-][A-Za-z0-9._-]{0,63}$"}},
      "GraphRef": {"name": "id", "in": "path", "required": true, "description": "Graph id ([a-z0-9]{12}) or graph name ([A-Za-z0-9._-], 1..64 characters, not starting with '.')", "schema": {"type": "string", "pattern": "^[A-Za-z0-9_-][A-Za-z0-9._-]{0,63}$"}}
    },
    "schemas": {
      "Error": {
        "type": "object",
        "required": ["error"],
        "properties": {"error": {"type": "object", "required": ["code", "message"], "properties": {
          "code": {"type": "string", "description": "invalid_argument, parse_error, not_found, unauthenticated, request_timeout (408), length_required (411), payload_too_large (413), unsupported_media_type (415), too_many_requests (429), store_full (429), headers_too_large (431), building, failed_precondition, unsatisfiable, cancelled, unavailable (503), io_error, corrupt, internal. Every limit with its flag and status: info.x-mograph-limits"},
          "message": {"type": "string", "example": "path: expected at least 2 points, got 1"}}}}
      },
      "Hygiene": {
        "type": "object",
        "properties": {"kind": {"type": "string", "enum": ["rest_pose", "zero_frames", "frozen", "jump"]}, "first_frame": {"type": "integer"}, "last_frame": {"type": "integer"}, "description": {"type": "string"}}
      },
      "Clip": {
        "type": "object",
        "properties": {
          "id": {"type": "string"}, "name": {"type": "string"}, "frames": {"type": "integer"}, "fps": {"type": "number"},
          "joints": {"type": "integer"}, "duration_s": {"type": "number"},
          "hygiene": {"type": "array", "items": {"$ref": "#/components/schemas/Hygiene"}},
          "checksum": {"type": "string", "description": "FNV-1a 64 of the BVH bytes, hex"}, "bytes": {"type": "integer"}, "created_at": {"type": "string"}
        }
      },
      "GraphCreate": {
        "type": "object",
        "additionalProperties": false,
        "properties": {
          "name": {"type": "string", "pattern": "^[A-Za-z0-9_-][A-Za-z0-9._-]{0,63}$"},
          "clips": {"type": "array", "items": {"type": "string"}, "description": "clip ids or names; absent = every stored clip"},
          "params": {"$ref": "#/components/schemas/BuildParams"}
        }
      },
      "Graph": {
        "type": "object",
        "properties": {
          "id": {"type": "string"}, "name": {"type": "string"},
          "status": {"type": "string", "enum": ["building", "ready", "failed"]},
          "progress": {"type": "number", "minimum": 0, "maximum": 1},
          "stage": {"type": "string"}, "error": {"type": "string"},
          "clips": {"type": "array", "items": {"type": "string"}}, "origin": {"type": "string"},
          "params": {"$ref": "#/components/schemas/BuildParams"},
          "stats": {"$ref": "#/components/schemas/BuildReport"},
          "created_at": {"type": "string"}, "finished_at": {"type": "string"}
        }
      },
      "Point": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2, "description": "[x, z], file units"}
    },
    "responses": {
      "BadRequest": {"description": "malformed JSON, wrong type, unknown field, value out of range", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}}},
      "Unauthorized": {"description": "missing or wrong bearer token", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}}},
      "NotFound": {"description": "no such clip or graph", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}}},
      "Conflict": {"description": "graph still building (code building), failed, or name already used", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}}},
      "TooLarge": {"description": "request body larger than --max-body-mib (MiB)", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}}},
      "StoreFull": {"description": "code store_full: the store is at --max-stored-clips / --max-stored-graphs, or a build would pass --max-stored-joint-frames (delete one first; no Retry-After); for builds also code too_many_requests: the build queue is full (--max-queued-builds, Retry-After)", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}}}
    }
  },
  "paths": {
    "/healthz": {
      "get": {"summary": "Liveness", "responses": {"200": {"description": "{\"status\":\"ok\"}", "content": {"application/json": {"schema": {"type": "object", "properties": {"status": {"type": "string"}}}}}}}}
    },
    "/metrics": {
      "get": {"summary": "Prometheus metrics: requests by route and status, latency histogram, builds running / queued, graphs and clips stored", "responses": {"200": {"description": "Prometheus text exposition format 0.0.4", "content": {"text/plain": {"schema": {"type": "string"}}}}}}
    },
    "/openapi.json": {
      "get": {"summary": "This document", "responses": {"200": {"description": "OpenAPI 3 document", "content": {"application/json": {"schema": {"type": "object"}}}}}}
    },
    "/": {
      "get": {"summary": "The web front-end (clients/web/index.html, embedded in the binary): draw a floor path, synthesize, play the result; it calls this API with relative URLs", "responses": {"200": {"description": "HTML page", "content": {"text/html": {"schema": {"type": "string"}}}}}}
    },
    "/index.html": {
      "get": {"summary": "The web front-end (same page as GET /)", "responses": {"200": {"description": "HTML page", "content": {"text/html": {"schema": {"type": "string"}}}}}}
    },
    "/v1/clips": {
      "post": {
        "summary": "Upload a BVH clip", "security": [{"bearer": []}],
        "parameters": [{"name": "name", "in": "query", "required": false, "description": "clip name, unique, [A-Za-z0-9._-]{1,64}; default: the id", "schema": {"type": "string"}}],
        "requestBody": {"required": true, "content": {"text/plain": {"schema": {"type": "string", "description": "BVH text"}}}},
        "responses": {
          "201": {"description": "stored", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Clip"}}}},
          "400": {"description": "BVH parse error (message carries the line number) or bad name", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}}},
          "401": {"$ref": "#/components/responses/Unauthorized"}, "409": {"$ref": "#/components/responses/Conflict"}, "413": {"$ref": "#/components/responses/TooLarge"},
          "429": {"$ref": "#/components/responses/StoreFull"}}
      },
      "get": {"summary": "List clips", "responses": {"200": {"description": "clips", "content": {"application/json": {"schema": {"type": "object", "properties": {"clips": {"type": "array", "items": {"$ref": "#/components/schemas/Clip"}}}}}}}}}
    },
    "/v1/clips/{id}": {
      "parameters": [{"$ref": "#/components/parameters/ClipRef"}],
      "get": {"summary": "One clip", "responses": {"200": {"description": "clip", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Clip"}}}}, "404": {"$ref": "#/components/responses/NotFound"}}},
      "delete": {"summary": "Delete a clip (graphs built from it keep working: graph files are self-contained)", "security": [{"bearer": []}], "responses": {"200": {"description": "{\"id\",\"deleted\":true}"}, "401": {"$ref": "#/components/responses/Unauthorized"}, "404": {"$ref": "#/components/responses/NotFound"}}}
    },
    "/v1/clips/{id}/bvh": {
      "parameters": [{"$ref": "#/components/parameters/ClipRef"}],
      "get": {"summary": "The clip's BVH text as uploaded", "responses": {"200": {"description": "BVH", "content": {"text/plain": {"schema": {"type": "string"}}}}, "404": {"$ref": "#/components/responses/NotFound"}}}
    },
    "/v1/graphs": {
      "post": {
        "summary": "Build a graph (queued; at most --max-builds run at once)", "security": [{"bearer": []}],
        "requestBody": {"required": false, "content": {"application/json": {"schema": {"$ref": "#/components/schemas/GraphCreate"}}}},
        "responses": {
          "202": {"description": "{\"id\",\"name\",\"status\":\"building\"}", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Graph"}}}},
          "400": {"$ref": "#/components/responses/BadRequest"}, "401": {"$ref": "#/components/responses/Unauthorized"},
          "404": {"$ref": "#/components/responses/NotFound"}, "409": {"$ref": "#/components/responses/Conflict"}, "413": {"$ref": "#/components/responses/TooLarge"},
          "429": {"$ref": "#/components/responses/StoreFull"}}
      },
      "get": {"summary": "List graphs (every status): small records by default (no params, clip ids or hygiene lists); view=full: the records of GET /v1/graphs/{id}",
        "parameters": [{"name": "view", "in": "query", "required": false, "schema": {"type": "string", "enum": ["summary", "full"], "default": "summary"}}],
        "responses": {"400": {"$ref": "#/components/responses/BadRequest"}, "200": {"description": "graphs", "content": {"application/json": {"schema": {"type": "object", "properties": {"graphs": {"type": "array", "items": {"$ref": "#/components/schemas/Graph"}}}}}}}}}
    },
    "/v1/graphs/{id}": {
      "parameters": [{"$ref": "#/components/parameters/GraphRef"}],
      "get": {"summary": "One graph: status, progress, stats", "responses": {"200": {"description": "graph", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Graph"}}}}, "404": {"$ref": "#/components/responses/NotFound"}}},
      "delete": {"summary": "Delete a graph; cancels its build when still building", "security": [{"bearer": []}], "responses": {"200": {"description": "{\"id\",\"deleted\":true,\"cancelled\"}"}, "401": {"$ref": "#/components/responses/Unauthorized"}, "404": {"$ref": "#/components/responses/NotFound"}}}
    },
    "/v1/graphs/{id}/distance.png": {
      "parameters": [{"$ref": "#/components/parameters/GraphRef"}],
      "get": {"summary": "The (min-pooled) frame distance matrix with the chosen transitions marked", "responses": {"200": {"description": "PNG", "content": {"image/png": {"schema": {"type": "string", "format": "binary"}}}}, "404": {"$ref": "#/components/responses/NotFound"}, "409": {"$ref": "#/components/responses/Conflict"}}}
    },
    "/v1/graphs/{id}/synthesize": {
      "parameters": [{"$ref": "#/components/parameters/GraphRef"}],
      "post": {
        "summary": "Synthesize motion along a floor path and/or constraints", "security": [{"bearer": []}],
        "requestBody": {"required": true, "content": {"application/json": {"schema": {"$ref": "#/components/schemas/SynthesizeRequest"}}}},
        "responses": {
          "200": {
            "description": "format bvh: the BVH text, report headline in X-Mograph-* headers; format json: {\"bvh\", \"report\"}",
            "headers": {
              "X-Mograph-Frames": {"schema": {"type": "integer"}}, "X-Mograph-Duration-S": {"schema": {"type": "number"}},
              "X-Mograph-Fps": {"schema": {"type": "number"}}, "X-Mograph-Progress": {"schema": {"type": "number"}},
              "X-Mograph-Path-Error-Mean": {"schema": {"type": "number"}}, "X-Mograph-Path-Error-Max": {"schema": {"type": "number"}},
              "X-Mograph-Final-Distance": {"schema": {"type": "number"}}, "X-Mograph-Path-Error-Mean-Bl": {"schema": {"type": "number"}},
              "X-Mograph-Transitions": {"schema": {"type": "integer"}}, "X-Mograph-Expanded": {"schema": {"type": "integer"}},
              "X-Mograph-Search-Ms": {"schema": {"type": "number"}}, "X-Mograph-Deadline-Hit": {"schema": {"type": "boolean"}},
              "X-Mograph-Budget-Hit": {"schema": {"type": "boolean"}}, "X-Mograph-Constraints-Satisfied": {"schema": {"type": "boolean"}},
              "X-Mograph-Warnings": {"schema": {"type": "integer"}, "description": "number of report warnings"},
              "X-Mograph-Warning": {"schema": {"type": "string"}, "description": "one header per report warning (e.g. a walk that stops short of the path's end)"},
              "X-Mograph-Deadline-Ms": {"schema": {"type": "integer"}}
            },
            "content": {
              "text/plain": {"schema": {"type": "string", "description": "BVH text"}},
              "application/json": {"schema": {"type": "object", "properties": {"bvh": {"type": "string"}, "report": {"$ref": "#/components/schemas/SynthesisReport"}}}}
            }
          },
          "400": {"$ref": "#/components/responses/BadRequest"}, "401": {"$ref": "#/components/responses/Unauthorized"},
          "404": {"$ref": "#/components/responses/NotFound"}, "409": {"$ref": "#/components/responses/Conflict"}, "413": {"$ref": "#/components/responses/TooLarge"},
          "422": {"description": "constraints cannot be met (message names the constraint and the best error)", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}}},
          "503": {"description": "cancelled by shutdown", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}}}
        }
      }
    },
    "/v1/graphs/{id}/sessions": {
      "parameters": [{"$ref": "#/components/parameters/GraphRef"}],
      "post": {
        "summary": "Start an interactive motion-matching session (one character); sessions expire when idle and are bounded in number", "security": [{"bearer": []}],
        "requestBody": {"required": false, "content": {"application/json": {"schema": {"$ref": "#/components/schemas/SessionStart"}}}},
        "responses": {
          "201": {"description": "{\"id\", \"joints\", \"parents\", \"graph\", \"frame_time_s\", \"idle_timeout_s\", \"max_frames_per_step\", \"frame\": SessionFrame}", "content": {"application/json": {"schema": {"type": "object"}}}},
          "400": {"$ref": "#/components/responses/BadRequest"}, "401": {"$ref": "#/components/responses/Unauthorized"},
          "404": {"$ref": "#/components/responses/NotFound"}, "409": {"$ref": "#/components/responses/Conflict"},
          "429": {"description": "too many live sessions", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}}}
        }
      }
    },
    "/v1/graphs/{id}/sessions/{sid}/step": {
      "parameters": [{"$ref": "#/components/parameters/GraphRef"}, {"name": "sid", "in": "path", "required": true, "schema": {"type": "string"}}],
      "post": {
        "summary": "Advance a session: controller input in, the next frames out", "security": [{"bearer": []}],
        "requestBody": {"required": true, "content": {"application/json": {"schema": {"type": "object", "additionalProperties": false, "properties": {
          "velocity": {"$ref": "#/components/schemas/Point", "description": "desired floor velocity [vx, vz], file units per second, world"},
          "facing_rad": {"type": "number", "description": "desired heading (default: along the velocity)"},
          "trajectory": {"type": "array", "minItems": 3, "maxItems": 3, "items": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}, "description": "instead of velocity: [x, z, heading_rad] at +1/3, +2/3, +1 s, world"},
          "frames": {"type": "integer", "minimum": 1, "default": 1}}}}}},
        "responses": {
          "200": {"description": "{\"frames\": [{\"rotations\": [[w,x,y,z] per joint, local], \"translations\": [[x,y,z] per translation slot], \"positions\": [[x,y,z] per joint, world], \"root\": {\"position\", \"rotation\"}, \"floor\": {\"position\": [x, z], \"heading_rad\"}, \"clip\", \"frame\"}], \"switches\", \"frame_time_s\"}", "content": {"application/json": {"schema": {"type": "object"}}}},
          "400": {"$ref": "#/components/responses/BadRequest"}, "401": {"$ref": "#/components/responses/Unauthorized"},
          "404": {"$ref": "#/components/responses/NotFound"}
        }
      }
    },
    "/v1/graphs/{id}/sessions/{sid}": {
      "parameters": [{"$ref": "#/components/parameters/GraphRef"}, {"name": "sid", "in": "path", "required": true, "schema": {"type": "string"}}],
      "delete": {"summary": "End a session", "security": [{"bearer": []}], "responses": {"200": {"description": "{\"id\", \"deleted\": true}"}, "401": {"$ref": "#/components/responses/Unauthorized"}, "404": {"$ref": "#/components/responses/NotFound"}}}
    }
  }
}
)json";

}  // namespace

const Json& OpenApiDocument() {
  static const Json document = [] {
    Json d = Json::parse(kDocument);
    // Written from the field lists (graph/build_params.h, build_report.h,
    // synthesis_report_fields.h, the request's field table), so they are the JSON's keys.
    d["components"]["schemas"]["BuildParams"] = BuildParamsSchema();
    d["components"]["schemas"]["BuildReport"] = BuildReportSchema();
    d["components"]["schemas"]["SynthesisReport"] = SynthesisReportSchema();
    d["components"]["schemas"]["SynthesizeRequest"] = SynthesizeRequestSchema();
    d["components"]["schemas"]["MatchingOptions"] = MatchingOptionsSchema();
    d["components"]["schemas"]["SessionStart"] = SessionStartSchema();
    return d;
  }();
  return document;
}

std::vector<std::pair<std::string, std::string>> OpenApiOperations(const Json& document) {
  static const char* kMethods[] = {"get", "put", "post", "delete", "options", "head", "patch", "trace"};
  std::vector<std::pair<std::string, std::string>> out;
  const auto paths = document.find("paths");
  if (paths == document.end() || !paths->is_object()) return out;
  for (auto it = paths->begin(); it != paths->end(); ++it) {
    if (!it.value().is_object()) continue;
    for (const char* m : kMethods) {
      if (!it.value().contains(m)) continue;
      std::string upper = m;
      for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      out.emplace_back(upper, it.key());
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace mg::api
