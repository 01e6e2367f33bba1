// One field list per field set: the build report's and the build params' JSON keys
// are the graph file's records and the OpenAPI schema's properties, the synthesis
// report's JSON has its schema's keys at every level, and every list names every
// member of its struct.
#include "api/report_json.h"

#include <gtest/gtest.h>

#include <cstring>
#include <set>
#include <string>
#include <type_traits>

#include "api/build_params_json.h"
#include "api/openapi.h"
#include "api/synthesize_request_json.h"
#include "graph/generated_graph.h"
#include "graph/graph_file.h"
#include "graph/synthesis_report_fields.h"

namespace mg::api {
namespace {

// Every field of a report set to a value of its own (so a field the file drops, or
// two fields swapped, show).
graph::BuildReport DistinctReport() {
  graph::BuildReport r;
  int i = 1;
  graph::VisitBuildReport(r, [&i](const char*, auto& value, const char*) {
    using T = std::decay_t<decltype(value)>;
    if constexpr (std::is_same_v<T, std::vector<graph::StageTime>>) {
      value = {{"hygiene", 0.25 * i}, {"graph", 0.5 * i}};
    } else if constexpr (std::is_same_v<T, std::vector<std::string>>) {
      value = {"line " + std::to_string(i), "another " + std::to_string(i)};
    } else if constexpr (std::is_same_v<T, std::string>) {
      value = "text " + std::to_string(i);
    } else if constexpr (std::is_integral_v<T>) {
      value = static_cast<T>(1000 + i);
    } else {
      value = i + 0.125;
    }
    ++i;
  });
  return r;
}

uint32_t U32(const std::string& b, size_t at) {
  uint32_t v = 0;
  for (int k = 0; k < 4; ++k) v |= uint32_t(uint8_t(b[at + k])) << (8 * k);
  return v;
}
uint64_t U64(const std::string& b, size_t at) { return U32(b, at) | uint64_t(U32(b, at + 4)) << 32; }

// The record keys of one key/value section of the file ("STAT": the report, "PARM":
// the params), read from the bytes (graph_file.h's layout: sections of tag, u64 size,
// payload; key/value records).
std::set<std::string> SectionRecordKeys(const std::string& file, const std::string& wanted) {
  std::set<std::string> keys;
  for (size_t at = graph::kGraphFileHeaderSize; at + 12 <= file.size();) {
    const std::string tag = file.substr(at, 4);
    const size_t size = U64(file, at + 4);
    const size_t begin = at + 12;
    at = begin + size;
    if (tag != wanted) continue;
    size_t p = begin + 4;
    for (uint32_t n = U32(file, begin), q = 0; q < n; ++q) {
      const uint32_t len = U32(file, p);
      keys.insert(file.substr(p + 4, len));
      p += 4 + len;
      const uint8_t type = static_cast<uint8_t>(file[p++]);
      if (type == 0 || type == 1) {
        p += 8;
      } else if (type == 2) {
        p += 4 + U32(file, p);
      } else if (type == 3) {
        const uint32_t c = U32(file, p);
        p += 4;
        for (uint32_t k = 0; k < c; ++k) p += 4 + U32(file, p);
      } else {
        p += 4 + 8 * size_t{U32(file, p)};
      }
    }
  }
  return keys;
}

TEST(BuildReportFields, JsonKeysAreTheGraphFilesRecords) {
  ASSERT_NE(test::GeneratedGraph(), nullptr);
  const graph::BuildReport report = DistinctReport();
  const std::string file = graph::SerializeGraph(*test::GeneratedGraph(), graph::BuildParams{}, report);
  std::set<std::string> records = SectionRecordKeys(file, "STAT");
  ASSERT_FALSE(records.empty());
  // The file keeps the stage times as two parallel lists.
  ASSERT_EQ(records.erase("stage_names"), 1u);
  ASSERT_EQ(records.erase("stage_seconds"), 1u);
  records.insert("stages");
  std::set<std::string> json_keys;
  const Json json = BuildReportToJson(report);
  for (const auto& [key, value] : json.items()) json_keys.insert(key);
  EXPECT_EQ(json_keys, records);
  for (const char* k : {"local_minima", "dropped_by_contacts", "notes"}) EXPECT_TRUE(json_keys.count(k)) << k;

  // Every field comes back from the file as written.
  auto loaded = graph::ParseGraph(file);
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  EXPECT_EQ(BuildReportToJson(loaded->report), BuildReportToJson(report));
}

TEST(BuildReportFields, OpenApiSchemaListsTheSameKeys) {
  const Json& doc = OpenApiDocument();
  const Json& schema = doc["components"]["schemas"]["BuildReport"];
  std::set<std::string> schema_keys, json_keys;
  for (const auto& [key, value] : schema["properties"].items()) {
    schema_keys.insert(key);
    EXPECT_TRUE(value.contains("type")) << key;
    EXPECT_FALSE(value.value("description", "").empty()) << key;
  }
  const Json json = BuildReportToJson(graph::BuildReport{});
  for (const auto& [key, value] : json.items()) json_keys.insert(key);
  EXPECT_EQ(schema_keys, json_keys);
  EXPECT_EQ(schema["properties"]["nodes"]["type"], "integer");
  EXPECT_EQ(schema["properties"]["scc_share"]["type"], "number");
  EXPECT_EQ(doc["components"]["schemas"]["Graph"]["properties"]["stats"]["$ref"], "#/components/schemas/BuildReport");
}

// Counts the members of an aggregate (brace-initialisable from that many values).
struct AnyValue {
  template <class T>
  operator T() const;
};
template <class T, class... A>
constexpr int CountMembers() {
  if constexpr (requires { T{A{}..., AnyValue{}}; }) return CountMembers<T, A..., AnyValue>();
  else return sizeof...(A);
}
template <class T, class Visit>
int CountVisited(Visit visit) {
  T value{};
  int n = 0;
  visit(value, [&n](const char*, const auto&, const char*) { ++n; });
  return n;
}

// A member added to a struct and not to its field list (or the other way round) fails here.
TEST(FieldLists, ListEveryMemberOfTheirStruct) {
  auto report = [](auto& r, auto v) { graph::VisitBuildReport(r, v); };
  auto params = [](auto& p, auto v) { graph::VisitBuildParams(p, v); };
  auto fields = [](auto& x, auto v) { graph::VisitFields(x, v); };
  // On a failure: add the new member to its list (graph/build_report.h, build_params.h,
  // synthesis_report_fields.h), which writes the JSON, the file and the schema.
  EXPECT_EQ(CountVisited<graph::BuildReport>(report), CountMembers<graph::BuildReport>());
  EXPECT_EQ(CountVisited<graph::BuildParams>(params), CountMembers<graph::BuildParams>());
  EXPECT_EQ(CountVisited<graph::StageTime>(fields), CountMembers<graph::StageTime>());
  EXPECT_EQ(CountVisited<graph::SynthesisReport>(fields), CountMembers<graph::SynthesisReport>());
  EXPECT_EQ(CountVisited<graph::SegmentInfo>(fields), CountMembers<graph::SegmentInfo>());
  EXPECT_EQ(CountVisited<graph::SearchStats>(fields), CountMembers<graph::SearchStats>());
  EXPECT_EQ(CountVisited<graph::ConstraintError>(fields), CountMembers<graph::ConstraintError>());
  EXPECT_EQ(CountVisited<graph::PathFittingReport>(fields), CountMembers<graph::PathFittingReport>());
}

std::set<std::string> KeysOf(const Json& object) {
  std::set<std::string> keys;
  for (const auto& [key, value] : object.items()) keys.insert(key);
  return keys;
}

TEST(BuildParamsFields, JsonKeysAreTheGraphFilesRecordsAndTheSchemasProperties) {
  ASSERT_NE(test::GeneratedGraph(), nullptr);
  graph::BuildParams params;
  params.threshold = 0.05;  // an automatic threshold has no record
  const std::string file = graph::SerializeGraph(*test::GeneratedGraph(), params, graph::BuildReport{});
  const std::set<std::string> records = SectionRecordKeys(file, "PARM");
  ASSERT_FALSE(records.empty());
  EXPECT_EQ(KeysOf(BuildParamsToJson(params)), records);
  const Json& schema = OpenApiDocument()["components"]["schemas"]["BuildParams"];
  EXPECT_EQ(KeysOf(schema["properties"]), records);
  EXPECT_EQ(schema["additionalProperties"], false);
  // The schema's defaults are BuildParams' own: read back, they give the defaults.
  Json defaults = Json::object();
  for (const auto& [key, value] : schema["properties"].items()) {
    EXPECT_FALSE(value.value("description", "").empty()) << key;
    ASSERT_TRUE(value.contains("default")) << key;
    defaults[key] = value["default"];
  }
  auto read = BuildParamsFromJson(defaults);
  ASSERT_TRUE(read.ok()) << read.error().message;
  EXPECT_EQ(graph::SerializeBuildParams(*read), graph::SerializeBuildParams(graph::BuildParams{}));
  EXPECT_EQ(schema["properties"]["mode"]["enum"], Json::parse(R"(["auto", "dense", "candidates"])"));
  EXPECT_EQ(schema["properties"]["min_clip_frames"]["default"], 0);
}

// Keys of `value` (objects, arrays of objects, nested) equal the schema's properties.
void ExpectSameShape(const Json& value, const Json& schema, const std::string& where) {
  if (schema.value("type", "") == "object") {
    ASSERT_TRUE(value.is_object()) << where;
    EXPECT_EQ(KeysOf(value), KeysOf(schema["properties"])) << where;
    for (const auto& [key, sub] : schema["properties"].items())
      if (value.contains(key)) ExpectSameShape(value[key], sub, where + "." + key);
  } else if (schema.value("type", "") == "array") {
    ASSERT_TRUE(value.is_array()) << where;
    for (const Json& item : value) ExpectSameShape(item, schema["items"], where + "[]");
  }
}

TEST(SynthesisReportFields, JsonKeysAreTheSchemasProperties) {
  graph::SynthesisReport r;
  r.segments.push_back({"walk", 0, 30, false});
  r.constraints.push_back({graph::ConstraintKind::kPath, 0, 0.1, true, "progress 0.9"});
  r.warnings.push_back("stopped short");
  const Json json = SynthesisResponseReport(r, 2000);
  EXPECT_EQ(json["deadline_ms"], 2000);
  EXPECT_EQ(json["segments"][0]["end"], 30);
  EXPECT_EQ(json["constraints"][0]["kind"], "path");  // the enum as its name
  EXPECT_EQ(json["search"]["expanded"], 0);
  EXPECT_TRUE(json["fitting"].contains("max_offset_bl")) << json.dump();
  ExpectSameShape(json, OpenApiDocument()["components"]["schemas"]["SynthesisReport"], "report");
}

// The request's fields: the schema's properties are the parser's keys, its defaults
// are the request's own, and the parser reads every value back into its member.
TEST(SynthesizeRequestFields, SchemaDefaultsAreTheRequestsAndParseBack) {
  const Json& properties = OpenApiDocument()["components"]["schemas"]["SynthesizeRequest"]["properties"];
  std::set<std::string> keys, documented;
  for (std::string_view k : SynthesizeRequestKeys()) keys.insert(std::string(k));
  for (auto it = properties.begin(); it != properties.end(); ++it) documented.insert(it.key());
  EXPECT_EQ(keys, documented);
  EXPECT_EQ(keys.size(), 18u);
  const Json defaults = SynthesizeCallValues(SynthesizeCall{});
  EXPECT_EQ(defaults.size(), 12u) << defaults.dump();
  for (auto it = defaults.begin(); it != defaults.end(); ++it) {
    const Json& p = properties[it.key()];
    EXPECT_EQ(p["default"], it.value()) << it.key();
    EXPECT_TRUE(p.contains("type")) << it.key();
    EXPECT_FALSE(p.value("description", "").empty()) << it.key();
  }
  EXPECT_EQ(properties["deadline_ms"]["default"], 2000);
  EXPECT_EQ(properties["precision"]["maximum"], 17);
  EXPECT_EQ(properties["method"]["enum"], Json::array({"graph_search", "motion_matching"}));
  EXPECT_EQ(properties["format"]["default"], "bvh");
  auto parsed = SynthesizeCallFromJson(defaults);
  ASSERT_TRUE(parsed.ok()) << parsed.error().message;
  EXPECT_EQ(SynthesizeCallValues(parsed.value()), defaults);
  // Every value off its default: each reader sets its own member.
  const Json other = {{"seed", 7},           {"fps", 60},
                      {"deadline_ms", 500},  {"max_expansions", 1000},
                      {"horizon_s", 2.0},    {"commit_s", 0.5},
                      {"foot_cleanup", false}, {"method", "motion_matching"},
                      {"transitions", "inertialize"}, {"path_fitting", false},
                      {"format", "json"},    {"precision", 9}};
  for (auto it = other.begin(); it != other.end(); ++it) EXPECT_NE(it.value(), defaults[it.key()]) << it.key();
  auto read = SynthesizeCallFromJson(other);
  ASSERT_TRUE(read.ok()) << read.error().message;
  EXPECT_EQ(SynthesizeCallValues(read.value()), other);
}

}  // namespace
}  // namespace mg::api
