#include "api/synthesize_request_json.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "api/openapi.h"
#include "api/session_request_json.h"

namespace mg::api {
namespace {

// A pose as BVH text: one root joint, two frames.
const char kTwoFrameBvh[] =
    "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    " End Site\n {\n  OFFSET 0 10 0\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.033333\n0 90 0 0 0 0\n1 91 0 0 0 10\n";

std::string ErrorOf(std::string_view body, const SynthesizeLimits& limits = {}) {
  auto r = ParseSynthesizeRequest(body, limits);
  if (r.ok()) return "ok";
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  return r.error().message;
}

TEST(ParseSynthesizeRequest, FullRequest) {
  auto r = ParseSynthesizeRequest(R"({
    "path": [[0, 0], [400, 0], [400, 400]],
    "start": {"clip": "walk_straight", "frame": 3},
    "start_position": [1, 2], "start_heading_rad": 0.5, "seed": 42,
    "constraints": {"poses": [{"clip": "walk_left_30", "frame": 10, "time_s": 2, "tolerance_s": 0.1}],
                    "locations": [{"position": [400, 0], "time_s": 3, "tolerance": 20, "facing_rad": 1.5}],
                    "duration_s": 8},
    "fps": 60, "deadline_ms": 500, "max_expansions": 1000, "horizon_s": 2, "commit_s": 0.5,
    "foot_cleanup": false, "format": "json", "precision": 9})");
  ASSERT_TRUE(r.ok()) << r.error().message;
  const graph::SynthesisRequest& q = r->request;
  ASSERT_EQ(q.path.size(), 3u);
  EXPECT_EQ(q.path[2], Eigen::Vector2d(400, 400));
  ASSERT_TRUE(q.start.has_value());
  EXPECT_EQ(q.start->clip, "walk_straight");
  EXPECT_EQ(q.start->frame, 3);
  EXPECT_EQ(*q.start_position, Eigen::Vector2d(1, 2));
  EXPECT_EQ(*q.start_heading_rad, 0.5);
  EXPECT_EQ(q.seed, 42u);
  ASSERT_EQ(q.poses.size(), 1u);
  EXPECT_EQ(q.poses[0].clip, "walk_left_30");
  EXPECT_EQ(q.poses[0].frame, 10);
  EXPECT_EQ(q.poses[0].tolerance_s, 0.1);
  ASSERT_EQ(q.locations.size(), 1u);
  EXPECT_EQ(q.locations[0].tolerance, 20);
  EXPECT_EQ(*q.locations[0].facing_rad, 1.5);
  EXPECT_EQ(*q.duration_s, 8);
  EXPECT_EQ(q.fps, 60);
  EXPECT_EQ(q.deadline_ms, 500);
  EXPECT_EQ(q.max_expansions, 1000);
  EXPECT_EQ(q.horizon_s, 2);
  EXPECT_EQ(q.commit_s, 0.5);
  EXPECT_FALSE(q.foot_cleanup);
  EXPECT_EQ(r->format, OutputFormat::kJson);
  EXPECT_EQ(r->precision, 9);
  EXPECT_FALSE(r->deadline_capped);
}

TEST(ParseSynthesizeRequest, Defaults) {
  auto r = ParseSynthesizeRequest(R"({"path": [[0, 0], [1, 0]]})");
  ASSERT_TRUE(r.ok());
  const graph::SynthesisRequest defaults;
  EXPECT_EQ(r->format, OutputFormat::kBvh);
  EXPECT_EQ(r->request.deadline_ms, defaults.deadline_ms);
  EXPECT_EQ(r->request.seed, 0u);
  EXPECT_FALSE(r->request.start.has_value());
  EXPECT_TRUE(r->request.foot_cleanup);
}

TEST(ParseSynthesizeRequest, PathErrorsNameTheElement) {
  EXPECT_EQ(ErrorOf(R"({"path": [[0, 0], ["1", 0]]})"), "path[1][0]: expected number, got string");
  EXPECT_EQ(ErrorOf(R"({"path": [[0, 0], [1, null]]})"), "path[1][1]: expected number, got null");
  EXPECT_EQ(ErrorOf(R"({"path": [[0, 0], [1]]})"), "path[1]: expected [x, z] (2 numbers), got 1 values");
  EXPECT_EQ(ErrorOf(R"({"path": "0,0"})"), "path: expected array of [x, z] points, got string");
  EXPECT_NE(ErrorOf(R"({"path": [[0, 0], [1e400, 0]]})").find("finite"), std::string::npos);
}

TEST(ParseSynthesizeRequest, UnknownFieldsAnywhere) {
  EXPECT_EQ(ErrorOf(R"({"path": [], "paht": []})").rfind("paht: unknown field", 0), 0u);
  EXPECT_EQ(ErrorOf(R"({"start": {"clip": "a", "frmae": 1}})").rfind("start.frmae: unknown field", 0), 0u);
  EXPECT_EQ(ErrorOf(R"({"constraints": {"poses": [{"clip": "a", "frame": 1, "time_s": 1, "x": 0}]}})")
                .rfind("constraints.poses[0].x: unknown field", 0),
            0u);
}

// The keys an object of the body accepts, as the parser's unknown-field message for
// "zz" lists them ("...: unknown field (expected one of a, b, c)").
template <class T>
std::set<std::string> AcceptedKeys(const Result<T>& r) {
  EXPECT_FALSE(r.ok());
  if (r.ok()) return {};
  const std::string& e = r.error().message;
  const std::string open = "zz: unknown field (expected one of ";
  const size_t begin = e.find(open);
  EXPECT_NE(begin, std::string::npos) << e;
  if (begin == std::string::npos) return {};
  std::set<std::string> keys;
  std::string list = e.substr(begin + open.size());
  list = list.substr(0, list.rfind(')'));
  for (size_t p = 0; p <= list.size();) {
    const size_t comma = std::min(list.find(", ", p), list.size());
    keys.insert(list.substr(p, comma - p));
    p = comma + 2;
  }
  return keys;
}

std::set<std::string> Properties(const Json& schema) {
  std::set<std::string> keys;
  for (auto it = schema["properties"].begin(); it != schema["properties"].end(); ++it) keys.insert(it.key());
  return keys;
}

// What the parser accepts is what the OpenAPI schema documents, at every level of the
// body: the top level (the path read from the text, and through the tree), start,
// constraints, a pose, a location, matching and its weights.
TEST(ParseSynthesizeRequest, AcceptedKeysAreTheSchemasProperties) {
  const Json& schemas = OpenApiDocument()["components"]["schemas"];
  const Json& top = schemas["SynthesizeRequest"];
  const Json& constraints = top["properties"]["constraints"];
  EXPECT_EQ(AcceptedKeys(ParseSynthesizeRequest(R"({"path": [[0, 0], [1, 0]], "zz": 1})")), Properties(top));
  EXPECT_EQ(AcceptedKeys(SynthesizeCallFromJson(Json::parse(R"({"path": [[0, 0], [1, 0]], "zz": 1})"))),
            Properties(top));
  EXPECT_EQ(AcceptedKeys(ParseSynthesizeRequest(R"({"start": {"clip": "a", "zz": 1}})")),
            Properties(top["properties"]["start"]));
  EXPECT_EQ(AcceptedKeys(ParseSynthesizeRequest(R"({"constraints": {"zz": 1}})")), Properties(constraints));
  EXPECT_EQ(AcceptedKeys(ParseSynthesizeRequest(
                R"({"constraints": {"poses": [{"clip": "a", "frame": 0, "time_s": 1, "zz": 1}]}})")),
            Properties(constraints["properties"]["poses"]["items"]));
  EXPECT_EQ(AcceptedKeys(ParseSynthesizeRequest(
                R"({"constraints": {"locations": [{"position": [0, 0], "time_s": 1, "zz": 1}]}})")),
            Properties(constraints["properties"]["locations"]["items"]));
  EXPECT_EQ(AcceptedKeys(ParseSynthesizeRequest(R"({"matching": {"zz": 1}})")), Properties(schemas["MatchingOptions"]));
  EXPECT_EQ(AcceptedKeys(ParseSynthesizeRequest(R"({"matching": {"weights": {"zz": 1}}})")),
            Properties(schemas["MatchingOptions"]["properties"]["weights"]));
}

// The session start body (POST /v1/graphs/{id}/sessions) is read from its field lists
// too: the keys it accepts are its schema's, at both levels; the fields it reads land in
// the struct, absent ones stay unset; messages name the field.
TEST(ReadSessionStart, FromItsFieldLists) {
  const Json& schemas = OpenApiDocument()["components"]["schemas"];
  const Json& session = schemas["SessionStart"];
  EXPECT_EQ(AcceptedKeys(ReadSessionStart(Json::parse(R"({"zz": 1})"))), Properties(session));
  EXPECT_EQ(AcceptedKeys(ReadSessionStart(Json::parse(R"({"start": {"zz": 1}})"))),
            Properties(session["properties"]["start"]));
  EXPECT_EQ(OpenApiDocument()["paths"]["/v1/graphs/{id}/sessions"]["post"]["requestBody"]["content"]
                             ["application/json"]["schema"]["$ref"],
            "#/components/schemas/SessionStart");
  auto r = ReadSessionStart(Json::parse(
      R"({"start": {"clip": "a", "frame": 3}, "position": [1, 2], "heading_rad": 0.5, "matching": {"halflife_s": 0.2}})"));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->start.clip, "a");
  EXPECT_EQ(r->start.frame, 3);
  ASSERT_TRUE(r->position.has_value());
  EXPECT_EQ(*r->position, Eigen::Vector2d(1, 2));
  EXPECT_EQ(r->heading_rad, 0.5);
  EXPECT_EQ(r->matching.halflife_s, 0.2);
  auto empty = ReadSessionStart(Json::object());
  ASSERT_TRUE(empty.ok());
  EXPECT_FALSE(empty->start.clip || empty->start.frame || empty->position || empty->heading_rad);
  auto bad = ReadSessionStart(Json::parse(R"({"start": {"frame": "x"}})"));
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().message, "start.frame: expected integer, got string");
  bad = ReadSessionStart(Json::parse(R"({"matching": {"search_interval_s": 0}})"));
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().field, "matching.search_interval_s");
  EXPECT_EQ(ReadSessionStart(Json::parse("[1]")).error().message, "body: expected object, got array");
}

// The defaults the schema states inside the body's objects are the structs' own, and
// what the parser leaves in a field that is absent.
TEST(ParseSynthesizeRequest, NestedSchemaDefaultsAreTheStructs) {
  const Json& schemas = OpenApiDocument()["components"]["schemas"];
  const Json& start = schemas["SynthesizeRequest"]["properties"]["start"]["properties"];
  const Json& c = schemas["SynthesizeRequest"]["properties"]["constraints"]["properties"];
  const Json& pose = c["poses"]["items"]["properties"];
  const Json& location = c["locations"]["items"]["properties"];
  const Json& matching = schemas["MatchingOptions"]["properties"];
  auto r = ParseSynthesizeRequest(R"({"start": {"clip": "a"}, "matching": {"weights": {}},
      "constraints": {"poses": [{"clip": "a", "frame": 0, "time_s": 1}], "locations": [{"position": [0, 0], "time_s": 1}]}})");
  ASSERT_TRUE(r.ok()) << r.error().message;
  const graph::SynthesisRequest& q = r->request;
  EXPECT_EQ(start["frame"]["default"], Json(graph::StartSpec{}.frame));
  EXPECT_EQ(start["frame"]["default"], Json(q.start->frame));
  EXPECT_EQ(pose["tolerance_s"]["default"], Json(graph::PoseConstraint{}.tolerance_s));
  EXPECT_EQ(pose["tolerance_s"]["default"], Json(q.poses[0].tolerance_s));
  const graph::LocationConstraint l;
  EXPECT_EQ(location["tolerance"]["default"], Json(l.tolerance));
  EXPECT_EQ(location["tolerance"]["default"], Json(q.locations[0].tolerance));
  EXPECT_EQ(location["facing_tolerance_rad"]["default"], Json(l.facing_tolerance_rad));
  EXPECT_EQ(location["facing_tolerance_rad"]["default"], Json(q.locations[0].facing_tolerance_rad));
  const graph::MotionMatchingOptions mm;
  EXPECT_EQ(matching["search_interval_s"]["default"], Json(mm.search_interval_s));
  EXPECT_EQ(matching["halflife_s"]["default"], Json(mm.halflife_s));
  ASSERT_TRUE(q.matching.weights.has_value());
  for (int g = 0; g < graph::kNumFeatureGroups; ++g) {
    const char* name = graph::GroupInfo(g).name;
    EXPECT_EQ(matching["weights"]["properties"][name]["default"], Json(graph::FeatureWeights{}.w[g])) << name;
    EXPECT_EQ(matching["weights"]["properties"][name]["default"], Json(q.matching.weights->w[g])) << name;
  }
}

// A property's schema with its "$ref" followed (components/schemas/NAME).
const Json& Resolved(const Json& schema) {
  if (!schema.contains("$ref")) return schema;
  const std::string ref = schema.at("$ref");
  return OpenApiDocument().at("components").at("schemas").at(ref.substr(ref.rfind('/') + 1));
}

// Whether `value` is of the type `schema` states (its items' too, and an array's size).
bool HasSchemaType(const Json& schema_in, const Json& value) {
  const Json& schema = Resolved(schema_in);
  const std::string type = schema.value("type", "");
  if (type == "number") return value.is_number();
  if (type == "integer")
    return value.is_number_integer() || (value.is_number_float() && value.get<double>() == std::floor(value.get<double>()));
  if (type == "string") return value.is_string();
  if (type == "boolean") return value.is_boolean();
  if (type == "object") return value.is_object();
  if (type == "array") {
    if (!value.is_array() || value.size() < schema.value("minItems", size_t{0}) ||
        value.size() > schema.value("maxItems", value.size()))
      return false;
    for (const Json& item : value)
      if (!HasSchemaType(schema.at("items"), item)) return false;
    return true;
  }
  ADD_FAILURE() << "no type in the schema " << schema.dump();
  return false;
}

// The keys of every object the schema describes, by its place in the schema: "" (the
// body), "start", "constraints.poses[]" (an item of the array), ...
void SchemaObjects(const Json& schema_in, const std::string& site, std::map<std::string, std::set<std::string>>* out) {
  const Json& schema = Resolved(schema_in);
  if (schema.contains("properties")) {
    std::set<std::string>& keys = (*out)[site];
    for (auto it = schema.at("properties").begin(); it != schema.at("properties").end(); ++it) {
      keys.insert(it.key());
      SchemaObjects(it.value(), site.empty() ? it.key() : site + "." + it.key(), out);
    }
  } else if (schema.contains("items")) {
    SchemaObjects(schema.at("items"), site + "[]", out);
  }
}

// An object of a request body that the schema describes.
struct BodyObject {
  std::string site;             // its place in the schema, as SchemaObjects names it
  std::string path;             // its field path in messages ("constraints.poses[0]"; "" for the body)
  Json::json_pointer pointer;   // where it is in the body
  const Json* schema;           // its schema ("$ref" followed)
};

void FindObjects(const Json& value, const Json& schema_in, const std::string& site, const std::string& path,
                 const Json::json_pointer& pointer, std::vector<BodyObject>* out) {
  const Json& schema = Resolved(schema_in);
  if (value.is_object() && schema.contains("properties")) {
    out->push_back({site, path, pointer, &schema});
    for (auto it = value.begin(); it != value.end(); ++it)
      if (schema.at("properties").contains(it.key()))
        FindObjects(it.value(), schema.at("properties").at(it.key()), site.empty() ? it.key() : site + "." + it.key(),
                    path.empty() ? it.key() : path + "." + it.key(), pointer / it.key(), out);
  } else if (value.is_array() && schema.contains("items")) {
    for (size_t i = 0; i < value.size(); ++i)
      FindObjects(value[i], schema.at("items"), site + "[]", IndexPath(path, i), pointer / i, out);
  }
}

// "<field>: ...", "<field>[0]: ...", "<field>.x: ...".
bool NamesField(const std::string& error, const std::string& field) {
  return error.rfind(field, 0) == 0 && error.size() > field.size() && std::strchr(":[.", error[field.size()]);
}

// What the schema says of each field's type and range is what the parser accepts, at
// every level of the body: each sample body is accepted; in it, each field's value is
// of its schema type; a value of any other JSON type is refused with a message naming
// the field, a fraction accepted where the schema says number; the schema's minimum and
// maximum are accepted and one past them refused.
// The samples give every property of every object the schema describes.
TEST(ParseSynthesizeRequest, SchemaTypesAreWhatTheParserReads) {
  const Json& request = OpenApiDocument()["components"]["schemas"]["SynthesizeRequest"];
  Json weights = Json::object();
  for (int g = 0; g < graph::kNumFeatureGroups; ++g) weights[graph::GroupInfo(g).name] = 1;
  const Json samples[] = {
      {{"path", {{0, 0}, {400, 0}}},
       {"start", {{"clip", "a"}, {"frame", 3}}},
       {"start_position", {1, 2}},
       {"start_heading_rad", 0.5},
       {"seed", 42},
       {"constraints",
        {{"poses", {{{"clip", "a"}, {"frame", 10}, {"time_s", 2}, {"tolerance_s", 0.1}}}},
         {"locations",
          {{{"position", {400, 0}}, {"time_s", 3}, {"tolerance", 20}, {"facing_rad", 1.5}, {"facing_tolerance_rad", 0.4}}}},
         {"duration_s", 8}}},
       {"fps", 60},
       {"deadline_ms", 500},
       {"max_expansions", 1000},
       {"horizon_s", 2},
       {"commit_s", 0.5},
       {"foot_cleanup", false},
       {"method", "graph_search"},
       {"matching", {{"weights", weights}, {"search_interval_s", 0.2}, {"halflife_s", 0.05}}},
       {"transitions", "blend"},
       {"path_fitting", true},
       {"format", "json"},
       {"precision", 9}},
      {{"start", {{"clip", "a"}, {"source_frame", 3}}},
       {"constraints", {{"poses", {{{"clip", "a"}, {"source_frame", 3}, {"time_s", 1}}}}}}},
      {{"start", {{"clip", "a"}, {"source_time_s", 0.5}}},
       {"constraints", {{"poses", {{{"clip", "a"}, {"source_time_s", 0.5}, {"time_s", 1}}}}}}},
      {{"constraints", {{"poses", {{{"bvh", kTwoFrameBvh}, {"frame", 1}, {"time_s", 2}}}}}}},
  };
  const Json probes = Json::parse(R"([null, true, 7, 1.5, "x", [0, 0], [], {}])");
  std::map<std::string, std::set<std::string>> documented, sampled;
  SchemaObjects(request, "", &documented);
  for (const Json& body : samples) {
    ASSERT_EQ(ErrorOf(body.dump()), "ok") << body.dump();
    std::vector<BodyObject> objects;
    FindObjects(body, request, "", "", Json::json_pointer(), &objects);
    for (const BodyObject& o : objects) {
      for (auto it = body.at(o.pointer).begin(); it != body.at(o.pointer).end(); ++it) {
        const std::string field = o.path.empty() ? it.key() : o.path + "." + it.key();
        sampled[o.site].insert(it.key());
        const Json& property = o.schema->at("properties").at(it.key());
        EXPECT_TRUE(HasSchemaType(property, it.value())) << field << ": " << it.value() << " vs " << property;
        const auto with = [&](const Json& value) {
          Json changed = body;
          changed[o.pointer][it.key()] = value;
          return ErrorOf(changed.dump());
        };
        for (const Json& probe : probes) {
          if (!HasSchemaType(property, probe)) {
            EXPECT_TRUE(NamesField(with(probe), field)) << field << " = " << probe;
          }
        }
        const Json& p = Resolved(property);
        if (p.value("type", "") == "number" && it.value().is_number()) {  // a fraction is a number
          EXPECT_EQ(with(it.value().get<double>() + 0.5), "ok") << field;
        }
        if (p.contains("minimum")) {
          EXPECT_EQ(with(p["minimum"]), "ok") << field;
          EXPECT_TRUE(NamesField(with(p["minimum"].get<double>() - 1), field)) << field;
        }
        if (p.contains("maximum")) {
          EXPECT_EQ(with(p["maximum"]), "ok") << field;
          EXPECT_TRUE(NamesField(with(p["maximum"].get<double>() + 1), field)) << field;
        }
      }
    }
  }
  EXPECT_EQ(sampled, documented);
  EXPECT_EQ(documented.size(), 7u);  // the body, start, constraints, a pose, a location, matching, weights
}

// A pose constraint given as BVH text (the walk passes through the graph frame
// nearest it, graph/pose_match.h).
TEST(ParseSynthesizeRequest, PoseGivenAsBvh) {
  const std::string bvh = kTwoFrameBvh;
  const auto body = [&](const std::string& pose) {
    return R"({"constraints": {"poses": [)" + pose + R"(]}})";
  };
  const std::string text = nlohmann::json(bvh).dump();
  auto r = ParseSynthesizeRequest(body(R"({"bvh": )" + text + R"(, "frame": 1, "time_s": 2})"), {});
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->request.poses.size(), 1u);
  const graph::PoseConstraint& pc = r->request.poses[0];
  ASSERT_NE(pc.pose, nullptr);
  EXPECT_EQ(pc.pose->num_frames(), 2);
  EXPECT_EQ(pc.pose_frame, 1);
  EXPECT_TRUE(pc.clip.empty());
  // Errors name the field (and the BVH line).
  EXPECT_EQ(ErrorOf(body(R"({"bvh": )" + text + R"(, "clip": "a", "time_s": 2})")),
            "constraints.poses[0].clip: give either clip (and frame) or bvh, not both");
  EXPECT_EQ(ErrorOf(body(R"({"bvh": )" + text + R"(, "frame": 2, "time_s": 2})")),
            "constraints.poses[0].frame: frame 2 outside the bvh's 2 frames");
  const std::string broken = nlohmann::json("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0\n}\n").dump();
  const std::string e = ErrorOf(body(R"({"bvh": )" + broken + R"(, "time_s": 2})"));
  EXPECT_NE(e.find("constraints.poses[0].bvh"), std::string::npos) << e;
  EXPECT_NE(e.find("line 4"), std::string::npos) << e;
  EXPECT_EQ(ErrorOf(body(R"({"frame": 1, "time_s": 2})")),
            "constraints.poses[0].clip: required (or bvh: a pose as BVH text)");
}

TEST(ParseSynthesizeRequest, TypesAndRanges) {
  EXPECT_EQ(ErrorOf(R"({"seed": -1})"), "seed: expected non-negative integer, got -1");
  EXPECT_EQ(ErrorOf(R"({"deadline_ms": "fast"})"), "deadline_ms: expected integer, got string");
  EXPECT_EQ(ErrorOf(R"({"deadline_ms": 0})"), "deadline_ms: expected 1..2147483647, got 0");
  EXPECT_EQ(ErrorOf(R"({"format": "fbx"})"), "format: expected \"bvh\" or \"json\", got 'fbx'");
  EXPECT_EQ(ErrorOf(R"({"fps": 1000})"), "fps: expected 0 (the graph's) or 1..240, got 1000");
  EXPECT_EQ(ErrorOf(R"({"foot_cleanup": 1})"), "foot_cleanup: expected boolean, got number");
  EXPECT_EQ(ErrorOf(R"({"start": {"frame": 2}})"), "start.clip: required (the clip to start in)");
  EXPECT_EQ(ErrorOf(R"({"constraints": {"locations": [{"time_s": 1}]}})"),
            "constraints.locations[0].position: required ([x, z])");
  EXPECT_EQ(ErrorOf(R"({"horizon_s": 0})"), "horizon_s: expected a duration in (0, 30] seconds, got 0");
  EXPECT_EQ(ErrorOf(R"({"horizon_s": 31})"), "horizon_s: expected a duration in (0, 30] seconds, got 31");
  EXPECT_EQ(ErrorOf("[1, 2]"), "body: expected object, got array");
  EXPECT_NE(ErrorOf("{\"path\": [[0,0],").find("malformed JSON"), std::string::npos);
}

// Motion matching's ranges (ValidateMotionMatchingOptions) name the field by its
// request path, with the error's field set to it.
TEST(ParseSynthesizeRequest, MatchingRangesNameTheField) {
  EXPECT_EQ(ErrorOf(R"({"matching": {"search_interval_s": 0}})"), "matching.search_interval_s: expected (0, 10] s, got 0");
  EXPECT_EQ(ErrorOf(R"({"matching": {"halflife_s": 11}})"), "matching.halflife_s: expected [0, 10] s, got 11");
  auto r = ParseSynthesizeRequest(R"({"matching": {"search_interval_s": -1}})");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().field, "matching.search_interval_s");
}

TEST(ParseSynthesizeRequest, LimitsApplied) {
  SynthesizeLimits limits;
  limits.deadline_cap_ms = 300;
  limits.max_path_points = 3;
  limits.max_expansions_cap = 50;
  auto r = ParseSynthesizeRequest(R"({"deadline_ms": 5000, "max_expansions": 1000})", limits);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->request.deadline_ms, 300);
  EXPECT_TRUE(r->deadline_capped);
  EXPECT_EQ(r->request.max_expansions, 50);
  EXPECT_EQ(ErrorOf(R"({"path": [[0,0],[1,0],[2,0],[3,0]]})", limits), "path: expected at most 3 points, got 4");
  // --max-output-fps: a lower cap is the range; above graph::kMaxOutputFps it stays 240.
  limits.max_fps = 50;
  EXPECT_EQ(ErrorOf(R"({"fps": 60})", limits), "fps: expected 0 (the graph's) or 1..50, got 60");
  EXPECT_TRUE(ParseSynthesizeRequest(R"({"fps": 50})", limits).ok());
  EXPECT_TRUE(ParseSynthesizeRequest(R"({"fps": 0})", limits).ok());
  limits.max_fps = 1000;
  EXPECT_EQ(ErrorOf(R"({"fps": 300})", limits), "fps: expected 0 (the graph's) or 1..240, got 300");
}

}  // namespace
}  // namespace mg::api
