#include "api/synthesize_request_json.h"

#include <algorithm>
#include <array>
#include <limits>
#include <memory>
#include <optional>
#include <type_traits>
#include <utility>

#include "api/fields_json.h"
#include "api/names.h"
#include "api/object_fields.h"
#include "core/bvh_reader.h"
#include "core/format.h"

namespace mg::api {
namespace {

constexpr int kIntMax = std::numeric_limits<int>::max();

Status ReadPath(const Json& value, const SynthesizeLimits& limits, std::vector<Eigen::Vector2d>* out) {
  if (!value.is_array()) return TypeError("path", "array of [x, z] points", value);
  if (value.size() > limits.max_path_points)
    return FieldError("path", "expected at most " + std::to_string(limits.max_path_points) + " points, got " +
                                  std::to_string(value.size()));
  out->clear();
  out->reserve(value.size());
  for (size_t i = 0; i < value.size(); ++i) {
    double x = 0, z = 0;
    MG_RETURN_IF_ERROR(ReadPoint2(value[i], IndexPath("path", i), &x, &z));
    out->emplace_back(x, z);
  }
  return Status::Ok();
}

// The request's nested objects, each read and documented from one field list
// (object_fields.h): start, constraints (poses, locations), matching (weights).

// At most one of frame (graph frames), source_frame (the source file's frames at its
// own rate) and source_time_s (seconds into the source file) names a position in a
// clip (graph/source_frames.h): start's, and a pose's by clip.
Status AtMostOnePosition(const ObjectReader& r) {
  const int given = (r.Peek("frame") != nullptr) + (r.Peek("source_frame") != nullptr) +
                    (r.Peek("source_time_s") != nullptr);
  if (given > 1)
    return FieldError(r.FieldPath(r.Peek("frame") ? "frame" : "source_frame"),
                      "give one of frame (graph frames), source_frame (the source file's frames) or source_time_s "
                      "(seconds into the source file)");
  return Status::Ok();
}

const ObjectField<graph::StartSpec> kStartFieldList[] = {
    {.key = "clip", .value = &graph::StartSpec::clip, .required = "required (the clip to start in)"},
    {.key = "frame", .value = &graph::StartSpec::frame, .description = "graph frame; -1 = the clip's first node",
     .minimum = -1},
    {.key = "source_frame", .value = &graph::StartSpec::source_frame, .minimum = 0},
    {.key = "source_time_s", .value = &graph::StartSpec::source_time_s, .minimum = 0, .unit = " s"},
};
const ObjectFields<graph::StartSpec> kStartFields{
    .fields = kStartFieldList, .before = [](const ObjectReader& r, const NoContext&) { return AtMostOnePosition(r); }};
Json StartSchema() { return ObjectSchema(kStartFields); }

// A pose is given by clip (clip and one of frame / source_frame / source_time_s) or as
// BVH text (bvh, and frame: which of its frames).
Status PoseBefore(const ObjectReader& r, const NoContext&) {
  if (r.Peek("bvh")) {
    if (r.Peek("clip")) return FieldError(r.FieldPath("clip"), "give either clip (and frame) or bvh, not both");
    if (r.Peek("source_frame") || r.Peek("source_time_s"))
      return FieldError(r.FieldPath(r.Peek("source_frame") ? "source_frame" : "source_time_s"),
                        "a bvh pose has no source clip; frame picks the bvh's own frame");
    return Status::Ok();
  }
  if (!r.Peek("clip")) return FieldError(r.FieldPath("clip"), "required (or bvh: a pose as BVH text)");
  MG_RETURN_IF_ERROR(AtMostOnePosition(r));
  if (!r.Peek("frame") && !r.Peek("source_frame") && !r.Peek("source_time_s"))
    return FieldError(r.FieldPath("frame"),
                      "required: frame (graph frames), source_frame (the source file's frames) or source_time_s");
  return Status::Ok();
}

// A pose as BVH text on the graph's skeleton: the walk passes through the graph frame
// nearest it (graph/pose_match.h).
Status ReadPoseBvh(const Json& value, const std::string& path, const NoContext&, graph::PoseConstraint* out) {
  std::string text;
  MG_RETURN_IF_ERROR(ReadString(value, path, &text));
  core::BvhReadOptions read;  // frames at most 4x the text (plus 1 MiB), as for uploads
  read.memory_floor_bytes = size_t{1} << 20;
  auto motion = core::ParseBvh(text, path, read);  // "bvh: constraints.poses[0].bvh: line N: ..."
  if (!motion.ok()) return MakeError(ErrorCode::kInvalidArgument, motion.error().message);
  out->pose = std::make_shared<const core::Motion>(std::move(motion.value()));
  return Status::Ok();
}

// A bvh pose's frame is a frame of the BVH (pose_frame), not of a clip.
Status PoseAfter(const ObjectReader& r, graph::PoseConstraint* out) {
  if (!out->pose) return Status::Ok();
  out->pose_frame = std::exchange(out->frame, graph::PoseConstraint{}.frame);
  if (out->pose_frame >= out->pose->num_frames())
    return FieldError(r.FieldPath("frame"), "frame " + std::to_string(out->pose_frame) + " outside the bvh's " +
                                                std::to_string(out->pose->num_frames()) + " frames");
  return Status::Ok();
}

const ObjectField<graph::PoseConstraint> kPoseFieldList[] = {
    {.key = "clip", .value = &graph::PoseConstraint::clip},
    {.key = "bvh",
     .value = CustomField<graph::PoseConstraint, NoContext>{[] { return Json{{"type", "string"}}; }, ReadPoseBvh},
     .description = "BVH text on the graph skeleton's joints"},
    {.key = "frame", .value = &graph::PoseConstraint::frame,
     .description = "with clip: a graph frame; with bvh: which of its frames (default 0)", .minimum = 0,
     .states_default = false},
    {.key = "source_frame", .value = &graph::PoseConstraint::source_frame, .minimum = 0},
    {.key = "source_time_s", .value = &graph::PoseConstraint::source_time_s, .minimum = 0, .unit = " s"},
    {.key = "time_s", .value = &graph::PoseConstraint::time_s,
     .description = "required: when the walk plays the pose, seconds from its start",
     .required = "required: when the walk plays the pose, seconds from its start (tolerance_s widens it, default 0.2 s)"},
    {.key = "tolerance_s", .value = &graph::PoseConstraint::tolerance_s},
};
const ObjectFields<graph::PoseConstraint> kPoseFields{
    .fields = kPoseFieldList,
    .description = "pass through clip + one of frame (graph frames) / source_frame (the source file's frames) / "
                   "source_time_s (seconds into the source file), or through the graph frame nearest the pose in bvh "
                   "(frame: which of its frames, default 0); at time_s (required, seconds from the walk's start) +- "
                   "tolerance_s",
    .before = PoseBefore,
    .after = PoseAfter};

const ObjectField<graph::LocationConstraint> kLocationFieldList[] = {
    {.key = "position", .value = &graph::LocationConstraint::position, .required = "required ([x, z])"},
    {.key = "time_s", .value = &graph::LocationConstraint::time_s,
     .required = "required: when the walk is to be there, seconds from its start"},
    {.key = "tolerance", .value = &graph::LocationConstraint::tolerance},
    {.key = "facing_rad", .value = &graph::LocationConstraint::facing_rad},
    {.key = "facing_tolerance_rad", .value = &graph::LocationConstraint::facing_tolerance_rad},
};
const ObjectFields<graph::LocationConstraint> kLocationFields{.fields = kLocationFieldList};

// Poses and locations together at most limits.max_constraints, before any is read.
Status ConstraintsBefore(const ObjectReader& r, const SynthesizeLimits& limits) {
  size_t count = 0;
  for (const char* key : {"poses", "locations"})
    if (const Json* list = r.Peek(key); list && list->is_array()) count += list->size();
  if (count > limits.max_constraints)
    return FieldError(r.path(), "expected at most " + std::to_string(limits.max_constraints) + " constraints, got " +
                                    std::to_string(count));
  return Status::Ok();
}

using ConstraintsField = CustomField<graph::SynthesisRequest, SynthesizeLimits>;
const ObjectField<graph::SynthesisRequest, SynthesizeLimits> kConstraintsFieldList[] = {
    {.key = "poses",
     .value = ConstraintsField{[] { return ObjectArraySchema(kPoseFields); },
                               [](const Json& v, const std::string& path, const SynthesizeLimits&,
                                  graph::SynthesisRequest* q) { return ReadObjectArray(kPoseFields, v, path, &q->poses); }}},
    {.key = "locations",
     .value = ConstraintsField{[] { return ObjectArraySchema(kLocationFields); },
                               [](const Json& v, const std::string& path, const SynthesizeLimits&,
                                  graph::SynthesisRequest* q) {
                                 return ReadObjectArray(kLocationFields, v, path, &q->locations);
                               }}},
    {.key = "duration_s", .value = &graph::SynthesisRequest::duration_s},
};
const ObjectFields<graph::SynthesisRequest, SynthesizeLimits> kConstraintsFields{.fields = kConstraintsFieldList,
                                                                                 .before = ConstraintsBefore};
Json ConstraintsSchema() { return ObjectSchema(kConstraintsFields); }

// Feature group G's weight, FeatureWeights::w[G], keyed by the group's name.
template <size_t G>
ObjectField<graph::FeatureWeights> WeightField() {
  return {.key = graph::GroupInfo(G).name,
          .value = CustomField<graph::FeatureWeights, NoContext>{
              [] { return Json{{"type", "number"}, {"default", graph::FeatureWeights{}.w[G]}}; },
              [](const Json& v, const std::string& path, const NoContext&, graph::FeatureWeights* out) {
                return ReadNumber(v, path, &out->w[G]);
              }}};
}
template <size_t... G>
std::array<ObjectField<graph::FeatureWeights>, sizeof...(G)> WeightFieldList(std::index_sequence<G...>) {
  return {WeightField<G>()...};
}
const std::array kWeightFieldList = WeightFieldList(std::make_index_sequence<graph::kNumFeatureGroups>{});
const ObjectFields<graph::FeatureWeights> kWeightFields{
    .fields = kWeightFieldList,
    .description = "per feature group, >= 0",
    .after = [](const ObjectReader& r, graph::FeatureWeights* out) { return graph::ValidateWeights(*out, r.path()); }};

const ObjectField<graph::MotionMatchingOptions> kMatchingFieldList[] = {
    {.key = "weights",
     .value = CustomField<graph::MotionMatchingOptions, NoContext>{
         [] { return ObjectSchema(kWeightFields); },
         [](const Json& v, const std::string& path, const NoContext&, graph::MotionMatchingOptions* out) -> Status {
           graph::FeatureWeights weights;
           MG_RETURN_IF_ERROR(ReadObject(kWeightFields, v, path, NoContext{}, &weights));
           out->weights = weights;
           return Status::Ok();
         }}},
    {.key = "search_interval_s", .value = &graph::MotionMatchingOptions::search_interval_s},
    {.key = "halflife_s", .value = &graph::MotionMatchingOptions::halflife_s,
     .description = "inertialization half-life; 0 = none"},
};
const ObjectFields<graph::MotionMatchingOptions> kMatchingFields{
    .fields = kMatchingFieldList,
    .description = "motion matching's knobs",
    .after = [](const ObjectReader& r, graph::MotionMatchingOptions* out) {
      return graph::ValidateMotionMatchingOptions(*out, r.path());
    }};

// What a field's reader reads into, and with what limits.
struct FieldRead {
  SynthesizeCall& call;
  const SynthesizeLimits& limits;
  std::vector<Eigen::Vector2d>* path_points;  // the path read from the text, or null
};

// A field's OpenAPI schema: JSON text, or the function that writes it (a nested
// object's, from its field list).
struct SchemaOf {
  SchemaOf(const char* json_text) : text(json_text) {}
  SchemaOf(Json (*writer)()) : write(writer) {}
  Json Get() const { return write ? write() : Json::parse(text); }
  const char* text = nullptr;
  Json (*write)() = nullptr;
};

// One top-level field of the request: its key, its OpenAPI schema and how it is read.
struct RequestField {
  const char* key;
  // Its OpenAPI schema: type, items, range; "default" and "enum" are added from
  // `value` and `names`, "description" from `description`.
  SchemaOf schema;
  const char* description;  // "" for none (a "$ref" takes no sibling keys in OpenAPI 3.0)
  // Reads the field (`value` null when absent: some fields still apply a cap or a
  // range check to the default then); the message names the field.
  Status (*read)(const Json* value, FieldRead& f);
  // The member as JSON (the schema's default); null for a field without one.
  Json (*value)(const SynthesizeCall& call) = nullptr;
  const char* const* names = nullptr;  // an enum's names, null-terminated; the schema's "enum"
};

constexpr const char* kMethodNames[] = {"graph_search", "motion_matching", nullptr};          // SynthesisMethod order
constexpr const char* kTransitionNames[] = {"blend", "inertialize", nullptr};                 // TransitionStyle order
constexpr const char* kFormatNames[] = {"bvh", "json", nullptr};                               // OutputFormat order

// `"a" or "b"`, `"a", "b" or "c"`.
std::string QuotedOneOf(const char* const* names) {
  std::string out;
  for (const char* const* n = names; *n; ++n)
    out += std::string(n == names ? "" : n[1] ? ", " : " or ") + "\"" + *n + "\"";
  return out;
}

// An enum field named by `names` (the enum's values in order): "method: expected
// \"graph_search\" or \"motion_matching\", got 'fast'".
template <class E>
Status ReadNamed(const Json* value, const char* key, const char* const* names, E* out) {
  if (!value) return Status::Ok();
  std::string name;
  MG_RETURN_IF_ERROR(ReadString(*value, key, &name));
  for (const char* const* n = names; *n; ++n)
    if (name == *n) {
      *out = static_cast<E>(n - names);
      return Status::Ok();
    }
  return FieldError(key, "expected " + QuotedOneOf(names) + ", got '" + Printable(name) + "'");
}

// The request's fields, in the order they are read (and so of "expected one of" in an
// unknown-field message). A range that depends on the limits or on an earlier field is
// checked in the field's reader, after it is read (or, absent, on its default).
const RequestField kRequestFields[] = {
    {"path", R"({"type": "array", "items": {"$ref": "#/components/schemas/Point"}})",
     "floor polyline, at least 2 points unless constraints drive the walk",
     [](const Json* v, FieldRead& f) -> Status {
       if (f.path_points) {
         f.call.request.path = std::move(*f.path_points);
         return Status::Ok();
       }
       return v ? ReadPath(*v, f.limits, &f.call.request.path) : Status::Ok();
     }},
    {"start", StartSchema,
     "at most one of frame (graph frames: the graph's fps, after hygiene trimming), source_frame (the source file's "
     "frames at its own fps, as GET /v1/clips/{id} counts them), source_time_s (seconds into the source file)",
     [](const Json* v, FieldRead& f) -> Status {
       if (!v) return Status::Ok();
       graph::StartSpec spec;
       MG_RETURN_IF_ERROR(ReadObject(kStartFields, *v, "start", NoContext{}, &spec));
       f.call.request.start = spec;
       return Status::Ok();
     }},
    {"start_position", R"({"$ref": "#/components/schemas/Point"})", "",
     [](const Json* v, FieldRead& f) -> Status {
       if (!v) return Status::Ok();
       double x = 0, z = 0;
       MG_RETURN_IF_ERROR(ReadPoint2(*v, "start_position", &x, &z));
       f.call.request.start_position = Eigen::Vector2d(x, z);
       return Status::Ok();
     }},
    {"start_heading_rad", R"({"type": "number"})", "",
     [](const Json* v, FieldRead& f) -> Status {
       if (!v) return Status::Ok();
       double heading = 0;
       MG_RETURN_IF_ERROR(ReadNumber(*v, "start_heading_rad", &heading));
       f.call.request.start_heading_rad = heading;
       return Status::Ok();
     }},
    {"seed", R"({"type": "integer", "minimum": 0})", "breaks exact ties in the search reproducibly",
     [](const Json* v, FieldRead& f) -> Status {
       return v ? ReadUint64(*v, "seed", &f.call.request.seed) : Status::Ok();
     },
     [](const SynthesizeCall& c) { return Json(c.request.seed); }},
    {"constraints", ConstraintsSchema,
     "",
     [](const Json* v, FieldRead& f) -> Status {
       return v ? ReadObject(kConstraintsFields, *v, "constraints", f.limits, &f.call.request) : Status::Ok();
     }},
    {"fps", R"({"type": "number"})", "output frame rate (Hz), 1..240 (--max-output-fps); 0 = the graph's",
     [](const Json* v, FieldRead& f) -> Status {
       double& fps = f.call.request.fps;
       if (v) MG_RETURN_IF_ERROR(ReadNumber(*v, "fps", &fps));
       const double max_fps = std::clamp(f.limits.max_fps, 1.0, graph::kMaxOutputFps);
       if (fps != 0 && !(fps >= 1 && fps <= max_fps))
         return FieldError("fps", "expected 0 (the graph's) or 1.." + core::General(max_fps) + ", got " +
                                      core::General(fps));
       return Status::Ok();
     },
     [](const SynthesizeCall& c) { return Json(c.request.fps); }},
    {"deadline_ms", R"({"type": "integer", "minimum": 1})",
     "search deadline, wall clock (ms); capped by --deadline-cap-ms",
     [](const Json* v, FieldRead& f) -> Status {
       int& ms = f.call.request.deadline_ms;
       if (v) MG_RETURN_IF_ERROR(ReadInt(*v, "deadline_ms", 1, kIntMax, &ms));
       const int cap = std::max(1, f.limits.deadline_cap_ms);
       if (ms > cap) {
         ms = cap;
         f.call.deadline_capped = true;
       }
       return Status::Ok();
     },
     [](const SynthesizeCall& c) { return Json(c.request.deadline_ms); }},
    {"max_expansions", R"({"type": "integer", "minimum": 1})",
     "search node-expansion budget; capped by --max-expansions-cap",
     [](const Json* v, FieldRead& f) -> Status {
       long long& n = f.call.request.max_expansions;
       if (v) MG_RETURN_IF_ERROR(ReadInt64(*v, "max_expansions", 1, std::numeric_limits<long long>::max(), &n));
       n = std::min(n, std::max(1LL, f.limits.max_expansions_cap));
       return Status::Ok();
     },
     [](const SynthesizeCall& c) { return Json(c.request.max_expansions); }},
    {"horizon_s", R"({"type": "number"})", "optimisation horizon: how deep each search round looks (seconds), (0, 30]",
     [](const Json* v, FieldRead& f) -> Status {  // its range: commit_s's reader, after both are read
       return v ? ReadNumber(*v, "horizon_s", &f.call.request.horizon_s) : Status::Ok();
     },
     [](const SynthesizeCall& c) { return Json(c.request.horizon_s); }},
    {"commit_s", R"({"type": "number"})",
     "how much of each round's best walk is kept before the next (seconds), (0, horizon_s]",
     [](const Json* v, FieldRead& f) -> Status {
       const double h = f.call.request.horizon_s;
       double& c = f.call.request.commit_s;
       if (v) MG_RETURN_IF_ERROR(ReadNumber(*v, "commit_s", &c));
       if (!(h > 0 && h <= graph::kMaxHorizonS))
         return FieldError("horizon_s", "expected a duration in (0, " + core::General(graph::kMaxHorizonS) +
                                            "] seconds, got " + core::General(h));
       if (!(c > 0 && c <= h))
         return FieldError("commit_s", "expected a duration in (0, horizon_s = " + core::General(h) +
                                           "] seconds, got " + core::General(c));
       return Status::Ok();
     },
     [](const SynthesizeCall& c) { return Json(c.request.commit_s); }},
    {"foot_cleanup", R"({"type": "boolean"})", "foot-skate cleanup in the renderer",
     [](const Json* v, FieldRead& f) -> Status {
       return v ? ReadBool(*v, "foot_cleanup", &f.call.request.foot_cleanup) : Status::Ok();
     },
     [](const SynthesizeCall& c) { return Json(c.request.foot_cleanup); }},
    {"method", R"({"type": "string"})",
     "graph_search: the motion graph's search; motion_matching: path following by motion matching on the same clips "
     "(paths only)",
     [](const Json* v, FieldRead& f) -> Status {
       return ReadNamed(v, "method", kMethodNames, &f.call.request.method);
     },
     [](const SynthesizeCall& c) { return Json(kMethodNames[static_cast<int>(c.request.method)]); }, kMethodNames},
    {"matching", R"({"$ref": "#/components/schemas/MatchingOptions"})", "",
     [](const Json* v, FieldRead& f) -> Status {
       return v ? ReadMatchingOptions(*v, &f.call.request.matching) : Status::Ok();
     }},
    {"transitions", R"({"type": "string"})",
     "graph search: how transitions are rendered (Kovar's blend, or inertialized offsets)",
     [](const Json* v, FieldRead& f) -> Status {
       return ReadNamed(v, "transitions", kTransitionNames, &f.call.request.transitions);
     },
     [](const SynthesizeCall& c) { return Json(kTransitionNames[static_cast<int>(c.request.transitions)]); },
     kTransitionNames},
    {"path_fitting", R"({"type": "boolean"})",
     "after the search, bend the walk toward the path with smooth displacement maps (speed change and extra turning "
     "limited); false keeps the searched walk",
     [](const Json* v, FieldRead& f) -> Status {
       return v ? ReadBool(*v, "path_fitting", &f.call.request.path_fitting) : Status::Ok();
     },
     [](const SynthesizeCall& c) { return Json(c.request.path_fitting); }},
    {"format", R"({"type": "string"})",
     "bvh: the BVH text, the report headline in X-Mograph-* headers; json: {\"bvh\", \"report\"}",
     [](const Json* v, FieldRead& f) -> Status {
       return ReadNamed(v, "format", kFormatNames, &f.call.format);
     },
     [](const SynthesizeCall& c) { return Json(kFormatNames[static_cast<int>(c.format)]); }, kFormatNames},
    {"precision", R"({"type": "integer", "minimum": 1, "maximum": 17})", "BVH significant digits, 1..17",
     [](const Json* v, FieldRead& f) -> Status {
       return v ? ReadInt(*v, "precision", 1, 17, &f.call.precision) : Status::Ok();
     },
     [](const SynthesizeCall& c) { return Json(c.precision); }},
};

}  // namespace

// "matching": {"weights": {"foot_position": 0.75, ...}, "search_interval_s", "halflife_s"}.
Status ReadMatchingOptions(const Json& value, graph::MotionMatchingOptions* out) {
  return ReadObject(kMatchingFields, value, "matching", NoContext{}, out);
}

Json MatchingOptionsSchema() { return ObjectSchema(kMatchingFields); }

Result<SynthesizeCall> ParseSynthesizeRequest(std::string_view body, const SynthesizeLimits& limits) {
  // The path, the one field that may be long, read from the text into flat points
  // when it has the plain shape [[x, z], ...]; otherwise through the tree (same
  // messages). Either way the tree's memory is bounded by ParseJson.
  std::vector<Eigen::Vector2d> points;
  bool from_text = false;
  if (const auto span = TopLevelFieldText(body, "path")) {
    auto read = ReadPointPairsText(
        body.substr(span->first, span->second - span->first), "path", limits.max_path_points,
        [&points](size_t n) { points.reserve(n); }, [&points](double x, double z) { points.emplace_back(x, z); });
    if (!read.ok()) return read.error();
    from_text = read.value();
    if (!from_text) points = {};
  }
  auto json = ParseJson(body, "body", limits.json, from_text ? "path" : "");
  if (!json.ok()) return json.error();
  return SynthesizeCallFromJson(json.value(), limits, from_text ? &points : nullptr);
}

Result<SynthesizeCall> SynthesizeCallFromJson(const Json& body, const SynthesizeLimits& limits,
                                              std::vector<Eigen::Vector2d>* path_points) {
  SynthesizeCall call;
  auto r_or = ObjectReader::Make(body, "");
  if (!r_or.ok()) return r_or.error();
  ObjectReader& r = r_or.value();
  FieldRead f{call, limits, path_points};
  for (const RequestField& field : kRequestFields) MG_RETURN_IF_ERROR(field.read(r.Find(field.key), f));
  MG_RETURN_IF_ERROR(r.Finish());
  return call;
}

std::vector<std::string_view> SynthesizeRequestKeys() {
  std::vector<std::string_view> out;
  for (const RequestField& field : kRequestFields) out.push_back(field.key);
  return out;
}

Json SynthesizeCallValues(const SynthesizeCall& call) {
  Json out = Json::object();
  for (const RequestField& field : kRequestFields)
    if (field.value) out[field.key] = field.value(call);
  return out;
}

Json SynthesizeRequestSchema() {
  Json properties = Json::object();
  const SynthesizeCall defaults;
  for (const RequestField& field : kRequestFields) {
    Json p = field.schema.Get();
    if (field.names) {
      Json names = Json::array();
      for (const char* const* n = field.names; *n; ++n) names.push_back(*n);
      p["enum"] = std::move(names);
    }
    if (field.value) p["default"] = field.value(defaults);
    if (*field.description) p["description"] = field.description;
    properties[field.key] = std::move(p);
  }
  return {{"type", "object"}, {"additionalProperties", false}, {"properties", std::move(properties)}};
}

}  // namespace mg::api
