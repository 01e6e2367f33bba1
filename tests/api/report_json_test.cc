// The build report's one field list: the JSON keys are the graph file's report
// records, every field survives the file, and the OpenAPI schema lists the same keys.
#include "api/report_json.h"

#include <gtest/gtest.h>

#include <cstring>
#include <set>
#include <string>
#include <type_traits>

#include "api/openapi.h"
#include "graph/generated_graph.h"
#include "graph/graph_file.h"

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

// The record keys of the file's report section ("STAT"), read from the bytes
// (graph_file.h's layout: sections of tag, u64 size, payload; key/value records).
std::set<std::string> ReportRecordKeys(const std::string& file) {
  std::set<std::string> keys;
  for (size_t at = graph::kGraphFileHeaderSize; at + 12 <= file.size();) {
    const std::string tag = file.substr(at, 4);
    const size_t size = U64(file, at + 4);
    const size_t begin = at + 12;
    at = begin + size;
    if (tag != "STAT") continue;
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
  std::set<std::string> records = ReportRecordKeys(file);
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

}  // namespace
}  // namespace mg::api
