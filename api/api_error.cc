#include "api/api_error.h"

#include <nlohmann/json.hpp>

namespace mg::api {

int HttpStatusFor(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument:
    case ErrorCode::kParse: return 400;
    case ErrorCode::kNotFound: return 404;
    case ErrorCode::kFailedPrecondition: return 409;
    case ErrorCode::kUnsatisfiable: return 422;
    case ErrorCode::kCancelled: return 503;
    case ErrorCode::kIo:
    case ErrorCode::kCorrupt:
    case ErrorCode::kInternal: return 500;
  }
  return 500;
}

ApiError ToApiError(const Error& error) {
  return ApiError{HttpStatusFor(error.code), ErrorCodeName(error.code), error.message};
}

ApiError MakeApiError(int status, std::string code, std::string message) {
  return ApiError{status, std::move(code), std::move(message)};
}

std::string ErrorEnvelope(std::string_view code, std::string_view message) {
  nlohmann::json j;
  j["error"]["code"] = std::string(code);
  // Messages may echo user input that is not valid UTF-8: replace, never throw.
  j["error"]["message"] = std::string(message);
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace mg::api
