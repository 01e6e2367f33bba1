#include "api/openapi.h"

#include <gtest/gtest.h>

#include <functional>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "api/names.h"
#include "api/report_json.h"

namespace mg::api {
namespace {

// The documented report is the report the service sends: same top-level keys
// (deadline_ms is added by the service after the cap, not by the serializer).
TEST(OpenApi, SynthesisReportSchemaListsExactlyTheSerializedKeys) {
  const Json& props = OpenApiDocument()["components"]["schemas"]["SynthesisReport"]["properties"];
  std::set<std::string> documented, sent;
  for (auto it = props.begin(); it != props.end(); ++it) documented.insert(it.key());
  const Json j = SynthesisReportToJson(graph::SynthesisReport{});
  for (auto it = j.begin(); it != j.end(); ++it) sent.insert(it.key());
  sent.insert("deadline_ms");
  EXPECT_EQ(documented, sent);
}

TEST(OpenApi, DocumentIsOpenApi3WithOperations) {
  const Json& doc = OpenApiDocument();
  EXPECT_EQ(doc["openapi"].get<std::string>().rfind("3.", 0), 0u);
  const auto ops = OpenApiOperations(doc);
  EXPECT_GE(ops.size(), 14u);
  EXPECT_NE(std::find(ops.begin(), ops.end(), std::make_pair(std::string("POST"), std::string("/v1/graphs/{id}/synthesize"))),
            ops.end());
}

TEST(OpenApi, EveryRefResolves) {
  const Json& doc = OpenApiDocument();
  int refs = 0;
  std::function<void(const Json&)> walk = [&](const Json& v) {
    if (v.is_object()) {
      for (auto it = v.begin(); it != v.end(); ++it) {
        if (it.key() == "$ref") {
          ++refs;
          const std::string ref = it.value().get<std::string>();
          ASSERT_EQ(ref.rfind("#/", 0), 0u) << ref;
          const Json::json_pointer pointer(ref.substr(1));
          EXPECT_TRUE(doc.contains(pointer)) << "unresolved " << ref;
        } else {
          walk(it.value());
        }
      }
    } else if (v.is_array()) {
      for (const Json& e : v) walk(e);
    }
  };
  walk(doc);
  EXPECT_GT(refs, 20);
}

TEST(OpenApi, EveryPathParameterDeclared) {
  const Json& doc = OpenApiDocument();
  for (auto it = doc["paths"].begin(); it != doc["paths"].end(); ++it) {
    if (it.key().find('{') == std::string::npos) continue;
    EXPECT_TRUE(it.value().contains("parameters")) << it.key();
  }
}

}  // namespace
}  // namespace mg::api

namespace mg::api {
namespace {

// The path parameters' patterns accept what the server accepts (ids and names,
// the docs' "07_01" and "walks" among them) and refuse what it refuses.
TEST(OpenApi, ClipAndGraphRefPatternsAgreeWithTheServersNames) {
  const Json& params = OpenApiDocument()["components"]["parameters"];
  for (const char* ref : {"ClipRef", "GraphRef"}) {
    SCOPED_TRACE(ref);
    ASSERT_TRUE(params.contains(ref));
    const std::regex pattern(params[ref]["schema"]["pattern"].get<std::string>(), std::regex::ECMAScript);
    const std::vector<std::string> samples = {"07_01", "walks", "default", "791u42s5x2v7", "a", "A.b-c_d",
                                              std::string(64, 'x'), "", ".hidden", "a b", "x/y",
                                              std::string(65, 'x'), "caf\xc3\xa9"};
    for (const std::string& s : samples) {
      const bool server = IsValidId(s) || ValidateName(s, "name").ok();
      EXPECT_EQ(std::regex_search(s, pattern), server) << "'" << s << "'";
    }
  }
  EXPECT_FALSE(params.contains("ClipId"));
}

}  // namespace
}  // namespace mg::api
