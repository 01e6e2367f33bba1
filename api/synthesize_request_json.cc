#include "api/synthesize_request_json.h"

#include <algorithm>
#include <limits>
#include <memory>
#include <optional>
#include <type_traits>

#include "api/fields_json.h"
#include "api/names.h"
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

// A position in a clip: at most one of "frame" (graph frames, `frame_min` and
// up), "source_frame" (the source file's frames, as GET /v1/clips/{id} counts
// them), "source_time_s" (seconds into the source file); graph/source_frames.h.
Status ReadClipPosition(ObjectReader& r, int frame_min, int* frame, std::optional<int>* source_frame,
                        std::optional<double>* source_time_s, bool* given) {
  const Json* f = r.Find("frame");
  const Json* sf = r.Find("source_frame");
  const Json* st = r.Find("source_time_s");
  if ((f != nullptr) + (sf != nullptr) + (st != nullptr) > 1)
    return FieldError(r.FieldPath(f ? "frame" : "source_frame"),
                      "give one of frame (graph frames), source_frame (the source file's frames) or source_time_s "
                      "(seconds into the source file)");
  if (f) MG_RETURN_IF_ERROR(ReadInt(*f, r.FieldPath("frame"), frame_min, kIntMax, frame));
  if (sf) {
    int v = 0;
    MG_RETURN_IF_ERROR(ReadInt(*sf, r.FieldPath("source_frame"), 0, kIntMax, &v));
    *source_frame = v;
  }
  if (st) {
    double v = 0;
    MG_RETURN_IF_ERROR(ReadNumber(*st, r.FieldPath("source_time_s"), &v));
    if (v < 0) return FieldError(r.FieldPath("source_time_s"), "expected a time >= 0 s, got " + core::General(v));
    *source_time_s = v;
  }
  *given = f || sf || st;
  return Status::Ok();
}

Status ReadStart(const Json& value, graph::StartSpec* out) {
  auto r_or = ObjectReader::Make(value, "start");
  if (!r_or.ok()) return r_or.error();
  ObjectReader& r = r_or.value();
  const Json* clip = r.Find("clip");
  if (!clip) return FieldError("start.clip", "required (the clip to start in)");
  MG_RETURN_IF_ERROR(ReadString(*clip, "start.clip", &out->clip));
  bool given = false;
  MG_RETURN_IF_ERROR(ReadClipPosition(r, -1, &out->frame, &out->source_frame, &out->source_time_s, &given));
  return r.Finish();
}

Status ReadPose(const Json& value, const std::string& path, graph::PoseConstraint* out) {
  auto r_or = ObjectReader::Make(value, path);
  if (!r_or.ok()) return r_or.error();
  ObjectReader& r = r_or.value();
  const Json* clip = r.Find("clip");
  const Json* bvh = r.Find("bvh");
  const Json* frame = r.Find("frame");
  if (bvh) {
    // A pose as BVH text on the graph's skeleton: the walk passes through the
    // graph frame nearest it (graph/pose_match.h); "frame" picks the BVH's frame.
    if (clip) return FieldError(r.FieldPath("clip"), "give either clip (and frame) or bvh, not both");
    if (r.Find("source_frame") || r.Find("source_time_s"))
      return FieldError(r.FieldPath(r.Find("source_frame") ? "source_frame" : "source_time_s"),
                        "a bvh pose has no source clip; frame picks the bvh's own frame");
    std::string text;
    MG_RETURN_IF_ERROR(ReadString(*bvh, r.FieldPath("bvh"), &text));
    core::BvhReadOptions read;  // frames at most 4x the text (plus 1 MiB), as for uploads
    read.memory_floor_bytes = size_t{1} << 20;
    auto motion = core::ParseBvh(text, r.FieldPath("bvh"), read);  // "bvh: constraints.poses[0].bvh: line N: ..."
    if (!motion.ok()) return MakeError(ErrorCode::kInvalidArgument, motion.error().message);
    out->pose = std::make_shared<const core::Motion>(std::move(motion.value()));
    if (frame) MG_RETURN_IF_ERROR(ReadInt(*frame, r.FieldPath("frame"), 0, kIntMax, &out->pose_frame));
    if (out->pose_frame >= out->pose->num_frames())
      return FieldError(r.FieldPath("frame"), "frame " + std::to_string(out->pose_frame) + " outside the bvh's " +
                                                  std::to_string(out->pose->num_frames()) + " frames");
  } else {
    if (!clip) return FieldError(r.FieldPath("clip"), "required (or bvh: a pose as BVH text)");
    MG_RETURN_IF_ERROR(ReadString(*clip, r.FieldPath("clip"), &out->clip));
    bool given = false;
    MG_RETURN_IF_ERROR(ReadClipPosition(r, 0, &out->frame, &out->source_frame, &out->source_time_s, &given));
    if (!given)
      return FieldError(r.FieldPath("frame"),
                        "required: frame (graph frames), source_frame (the source file's frames) or source_time_s");
  }
  const Json* time = r.Find("time_s");
  if (!time)
    return FieldError(r.FieldPath("time_s"),
                      "required: when the walk plays the pose, seconds from its start (tolerance_s widens it, "
                      "default 0.2 s)");
  MG_RETURN_IF_ERROR(ReadNumber(*time, r.FieldPath("time_s"), &out->time_s));
  MG_RETURN_IF_ERROR(r.Number("tolerance_s", &out->tolerance_s));
  return r.Finish();
}

Status ReadLocation(const Json& value, const std::string& path, graph::LocationConstraint* out) {
  auto r_or = ObjectReader::Make(value, path);
  if (!r_or.ok()) return r_or.error();
  ObjectReader& r = r_or.value();
  const Json* position = r.Find("position");
  if (!position) return FieldError(r.FieldPath("position"), "required ([x, z])");
  double x = 0, z = 0;
  MG_RETURN_IF_ERROR(ReadPoint2(*position, r.FieldPath("position"), &x, &z));
  out->position = {x, z};
  const Json* time = r.Find("time_s");
  if (!time) return FieldError(r.FieldPath("time_s"), "required: when the walk is to be there, seconds from its start");
  MG_RETURN_IF_ERROR(ReadNumber(*time, r.FieldPath("time_s"), &out->time_s));
  MG_RETURN_IF_ERROR(r.Number("tolerance", &out->tolerance));
  MG_RETURN_IF_ERROR(r.OptionalNumber("facing_rad", &out->facing_rad));
  MG_RETURN_IF_ERROR(r.Number("facing_tolerance_rad", &out->facing_tolerance_rad));
  return r.Finish();
}

Status ReadConstraints(const Json& value, const SynthesizeLimits& limits, graph::SynthesisRequest* request) {
  auto r_or = ObjectReader::Make(value, "constraints");
  if (!r_or.ok()) return r_or.error();
  ObjectReader& r = r_or.value();
  size_t count = 0;
  if (const Json* poses = r.Find("poses")) {
    if (!poses->is_array()) return TypeError("constraints.poses", "array", *poses);
    count += poses->size();
    if (count > limits.max_constraints)
      return FieldError("constraints", "expected at most " + std::to_string(limits.max_constraints) +
                                           " constraints, got " + std::to_string(count));
    request->poses.resize(poses->size());
    for (size_t i = 0; i < poses->size(); ++i)
      MG_RETURN_IF_ERROR(ReadPose((*poses)[i], IndexPath("constraints.poses", i), &request->poses[i]));
  }
  if (const Json* locations = r.Find("locations")) {
    if (!locations->is_array()) return TypeError("constraints.locations", "array", *locations);
    count += locations->size();
    if (count > limits.max_constraints)
      return FieldError("constraints", "expected at most " + std::to_string(limits.max_constraints) +
                                           " constraints, got " + std::to_string(count));
    request->locations.resize(locations->size());
    for (size_t i = 0; i < locations->size(); ++i)
      MG_RETURN_IF_ERROR(
          ReadLocation((*locations)[i], IndexPath("constraints.locations", i), &request->locations[i]));
  }
  MG_RETURN_IF_ERROR(r.OptionalNumber("duration_s", &request->duration_s));
  return r.Finish();
}

// What a field's reader reads into, and with what limits.
struct FieldRead {
  SynthesizeCall& call;
  const SynthesizeLimits& limits;
  std::vector<Eigen::Vector2d>* path_points;  // the path read from the text, or null
};

// One top-level field of the request: its key, its OpenAPI schema and how it is read.
struct RequestField {
  const char* key;
  // Its OpenAPI schema, JSON text: type, items, range; "default" and "enum" are added
  // from `value` and `names`, "description" from `description`.
  const char* schema;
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
    {"start",
     R"({"type": "object", "additionalProperties": false, "required": ["clip"], "properties": {
       "clip": {"type": "string"},
       "frame": {"type": "integer", "default": -1, "description": "graph frame; -1 = the clip's first node"},
       "source_frame": {"type": "integer", "minimum": 0}, "source_time_s": {"type": "number", "minimum": 0}}})",
     "at most one of frame (graph frames: the graph's fps, after hygiene trimming), source_frame (the source file's "
     "frames at its own fps, as GET /v1/clips/{id} counts them), source_time_s (seconds into the source file)",
     [](const Json* v, FieldRead& f) -> Status {
       if (!v) return Status::Ok();
       graph::StartSpec spec;
       MG_RETURN_IF_ERROR(ReadStart(*v, &spec));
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
    {"constraints",
     R"({"type": "object", "additionalProperties": false, "properties": {
       "poses": {"type": "array", "items": {"type": "object", "additionalProperties": false, "required": ["time_s"],
         "description": "pass through clip + one of frame (graph frames) / source_frame (the source file's frames) / source_time_s (seconds into the source file), or through the graph frame nearest the pose in bvh (frame: which of its frames, default 0); at time_s (required, seconds from the walk's start) +- tolerance_s",
         "properties": {
           "clip": {"type": "string"}, "frame": {"type": "integer"}, "source_frame": {"type": "integer", "minimum": 0},
           "source_time_s": {"type": "number", "minimum": 0},
           "bvh": {"type": "string", "description": "BVH text on the graph skeleton's joints"},
           "time_s": {"type": "number", "description": "required: when the walk plays the pose, seconds from its start"},
           "tolerance_s": {"type": "number", "default": 0.2}}}},
       "locations": {"type": "array", "items": {"type": "object", "additionalProperties": false,
         "required": ["position", "time_s"], "properties": {
           "position": {"$ref": "#/components/schemas/Point"}, "time_s": {"type": "number"},
           "tolerance": {"type": "number", "default": -1}, "facing_rad": {"type": "number"},
           "facing_tolerance_rad": {"type": "number", "default": 0.5}}}},
       "duration_s": {"type": "number"}}})",
     "",
     [](const Json* v, FieldRead& f) -> Status {
       return v ? ReadConstraints(*v, f.limits, &f.call.request) : Status::Ok();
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
  auto r_or = ObjectReader::Make(value, "matching");
  if (!r_or.ok()) return r_or.error();
  ObjectReader& r = r_or.value();
  if (const Json* w = r.Find("weights")) {
    auto w_or = ObjectReader::Make(*w, "matching.weights");
    if (!w_or.ok()) return w_or.error();
    graph::FeatureWeights weights;
    for (int g = 0; g < graph::kNumFeatureGroups; ++g)
      MG_RETURN_IF_ERROR(w_or->Number(graph::GroupInfo(g).name, &weights.w[g]));
    MG_RETURN_IF_ERROR(w_or->Finish());
    if (Status st = graph::ValidateWeights(weights, "matching.weights"); !st.ok()) return st;
    out->weights = weights;
  }
  MG_RETURN_IF_ERROR(r.Number("search_interval_s", &out->search_interval_s));
  MG_RETURN_IF_ERROR(r.Number("halflife_s", &out->halflife_s));
  MG_RETURN_IF_ERROR(r.Finish());
  if (Status st = graph::ValidateMotionMatchingOptions(*out); !st.ok())
    return FieldError("matching", st.error().message);
  return Status::Ok();
}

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
    Json p = Json::parse(field.schema);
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
