// The one error shape of the HTTP API: {"error":{"code":"...","message":"..."}}
// with an HTTP status, and the mapping from library errors (mg::ErrorCode) to it.
//
// Status mapping (ErrorCode -> status, code string = ErrorCodeName):
//   kInvalidArgument, kParse  -> 400 (the request or uploaded file is malformed)
//   kNotFound                 -> 404
//   kFailedPrecondition       -> 409 (e.g. the graph failed to build)
//   kUnsatisfiable            -> 422 (well-formed, but the constraints cannot be met)
//   kCancelled                -> 503 (stopped by shutdown / cancellation)
//   kIo, kCorrupt, kInternal  -> 500
// HTTP-only conditions have their own codes: 401 "unauthenticated", 404
// "not_found" (no such route), 409 "building" (graph still building), 413
// "payload_too_large", 500 "internal".
#pragma once

#include <string>
#include <string_view>

#include "core/result.h"

namespace mg::api {

struct ApiError {
  int status = 500;       // HTTP status
  std::string code;       // machine-readable, snake_case
  std::string message;    // for people; names the field / id / limit involved
};

int HttpStatusFor(ErrorCode code);
ApiError ToApiError(const Error& error);
ApiError MakeApiError(int status, std::string code, std::string message);

// The JSON envelope text (no trailing newline).
std::string ErrorEnvelope(std::string_view code, std::string_view message);
inline std::string ErrorEnvelope(const ApiError& e) { return ErrorEnvelope(e.code, e.message); }

}  // namespace mg::api
