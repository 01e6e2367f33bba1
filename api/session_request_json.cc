#include "api/session_request_json.h"

#include "api/object_fields.h"
#include "api/synthesize_request_json.h"

namespace mg::api {
namespace {

const ObjectField<SessionStartFrame> kStartFieldList[] = {
    {.key = "clip", .value = &SessionStartFrame::clip, .description = "a clip of the graph, by name"},
    {.key = "frame", .value = &SessionStartFrame::frame, .description = "graph frame of the clip (0 when only clip is given)",
     .minimum = 0},
};
const ObjectFields<SessionStartFrame> kStartFields{
    .fields = kStartFieldList, .description = "start pose: a clip frame (default: the graph's default start)"};

using CustomSessionField = CustomField<SessionStart, NoContext>;
const ObjectField<SessionStart> kSessionFieldList[] = {
    {.key = "start",
     .value = CustomSessionField{[] { return ObjectSchema(kStartFields); },
                                 [](const Json& v, const std::string& path, const NoContext&, SessionStart* out) {
                                   return ReadObject(kStartFields, v, path, NoContext{}, &out->start);
                                 }}},
    {.key = "position", .value = &SessionStart::position},
    {.key = "heading_rad", .value = &SessionStart::heading_rad,
     .description = "world heading of the start frame, radians (default: its own)"},
    {.key = "matching",
     .value = CustomSessionField{[] { return Json{{"$ref", "#/components/schemas/MatchingOptions"}}; },
                                 [](const Json& v, const std::string&, const NoContext&, SessionStart* out) {
                                   return ReadMatchingOptions(v, &out->matching);
                                 }}},
};
const ObjectFields<SessionStart> kSessionFields{.fields = kSessionFieldList};

}  // namespace

Result<SessionStart> ReadSessionStart(const Json& body) {
  SessionStart out;
  MG_RETURN_IF_ERROR(ReadObject(kSessionFields, body, "", NoContext{}, &out));
  return out;
}

Json SessionStartSchema() { return ObjectSchema(kSessionFields); }

}  // namespace mg::api
