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

Json SynthesizeScalarSchemas() {
  Json out = Json::object();
  const SynthesizeCall defaults;
  VisitSynthesizeScalars(defaults, [&out](const char* name, const auto& value, const char* description) {
    Json p = FieldsSchema<std::decay_t<decltype(value)>>();
    p["default"] = value;
    p["description"] = description;
    out[name] = std::move(p);
  });
  return out;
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
  graph::SynthesisRequest& req = call.request;
  auto r_or = ObjectReader::Make(body, "");
  if (!r_or.ok()) return r_or.error();
  ObjectReader& r = r_or.value();

  if (path_points) {
    req.path = std::move(*path_points);
  } else if (const Json* path = r.Find("path")) {
    MG_RETURN_IF_ERROR(ReadPath(*path, limits, &req.path));
  }
  if (const Json* start = r.Find("start")) {
    graph::StartSpec spec;
    MG_RETURN_IF_ERROR(ReadStart(*start, &spec));
    req.start = spec;
  }
  if (const Json* p = r.Find("start_position")) {
    double x = 0, z = 0;
    MG_RETURN_IF_ERROR(ReadPoint2(*p, "start_position", &x, &z));
    req.start_position = Eigen::Vector2d(x, z);
  }
  MG_RETURN_IF_ERROR(r.OptionalNumber("start_heading_rad", &req.start_heading_rad));
  MG_RETURN_IF_ERROR(r.Uint64("seed", &req.seed));
  if (const Json* c = r.Find("constraints")) MG_RETURN_IF_ERROR(ReadConstraints(*c, limits, &req));
  MG_RETURN_IF_ERROR(r.Number("fps", &req.fps));
  const double max_fps = std::clamp(limits.max_fps, 1.0, graph::kMaxOutputFps);
  if (req.fps != 0 && !(req.fps >= 1 && req.fps <= max_fps))
    return FieldError("fps", "expected 0 (the graph's) or 1.." + core::General(max_fps) + ", got " + core::General(req.fps));

  const int cap = std::max(1, limits.deadline_cap_ms);
  if (const Json* d = r.Find("deadline_ms")) {
    int ms = 0;
    MG_RETURN_IF_ERROR(ReadInt(*d, "deadline_ms", 1, kIntMax, &ms));
    req.deadline_ms = ms;
  }
  if (req.deadline_ms > cap) {
    req.deadline_ms = cap;
    call.deadline_capped = true;
  }
  MG_RETURN_IF_ERROR(r.Int64("max_expansions", 1, std::numeric_limits<long long>::max(), &req.max_expansions));
  req.max_expansions = std::min(req.max_expansions, std::max(1LL, limits.max_expansions_cap));
  MG_RETURN_IF_ERROR(r.Number("horizon_s", &req.horizon_s));
  MG_RETURN_IF_ERROR(r.Number("commit_s", &req.commit_s));
  if (!(req.horizon_s > 0 && req.horizon_s <= graph::kMaxHorizonS))
    return FieldError("horizon_s", "expected a duration in (0, " + core::General(graph::kMaxHorizonS) + "] seconds, got " +
                                       core::General(req.horizon_s));
  if (!(req.commit_s > 0 && req.commit_s <= req.horizon_s))
    return FieldError("commit_s", "expected a duration in (0, horizon_s = " + core::General(req.horizon_s) + "] seconds, got " +
                                      core::General(req.commit_s));
  MG_RETURN_IF_ERROR(r.Bool("foot_cleanup", &req.foot_cleanup));
  if (const Json* m = r.Find("method")) {
    std::string name;
    MG_RETURN_IF_ERROR(ReadString(*m, "method", &name));
    if (name == "graph_search") {
      req.method = graph::SynthesisMethod::kGraphSearch;
    } else if (name == "motion_matching") {
      req.method = graph::SynthesisMethod::kMotionMatching;
    } else {
      return FieldError("method", "expected \"graph_search\" or \"motion_matching\", got '" + Printable(name) + "'");
    }
  }
  if (const Json* m = r.Find("matching")) MG_RETURN_IF_ERROR(ReadMatchingOptions(*m, &req.matching));
  if (const Json* t = r.Find("transitions")) {
    std::string name;
    MG_RETURN_IF_ERROR(ReadString(*t, "transitions", &name));
    if (name == "blend") {
      req.transitions = graph::TransitionStyle::kBlend;
    } else if (name == "inertialize") {
      req.transitions = graph::TransitionStyle::kInertialize;
    } else {
      return FieldError("transitions", "expected \"blend\" or \"inertialize\", got '" + Printable(name) + "'");
    }
  }
  MG_RETURN_IF_ERROR(r.Bool("path_fitting", &req.path_fitting));
  if (const Json* f = r.Find("format")) {
    std::string name;
    MG_RETURN_IF_ERROR(ReadString(*f, "format", &name));
    if (name == "bvh") {
      call.format = OutputFormat::kBvh;
    } else if (name == "json") {
      call.format = OutputFormat::kJson;
    } else {
      return FieldError("format", "expected \"bvh\" or \"json\", got '" + Printable(name) + "'");
    }
  }
  MG_RETURN_IF_ERROR(r.Int("precision", 1, 17, &call.precision));
  MG_RETURN_IF_ERROR(r.Finish());
  return call;
}

}  // namespace mg::api
