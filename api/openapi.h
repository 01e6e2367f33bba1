// The OpenAPI 3.0 description of the HTTP API, served at GET /openapi.json.
// It is written by hand (api/openapi.cc) so that it documents intent; the server
// test compares its operations with the routes the server actually registers.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "api/json_fields.h"

namespace mg::api {

// The document (parsed once, then copied).
const Json& OpenApiDocument();

// (METHOD, path template) of every operation in a document, e.g. ("POST",
// "/v1/graphs/{id}/synthesize"), sorted. Methods upper-case.
std::vector<std::pair<std::string, std::string>> OpenApiOperations(const Json& document);

}  // namespace mg::api
