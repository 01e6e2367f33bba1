// api/limits.h is the one list of the service's limits: every field of Limits is
// described (DescribeLimits), with a distinct flag, and every flag is documented
// in docs/api.md's Limits table (the served /openapi.json lists DescribeLimits
// itself; tests/hostile checks that).
#include "api/limits.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace mg::api {
namespace {

std::string ReadDoc(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(LimitsTest, EveryLimitHasAFlagAStatusAndIsDocumented) {
  const std::vector<LimitInfo> all = DescribeLimits(Limits{});
  // One entry per field: sizeof changes when a field is added without an entry.
  EXPECT_EQ(all.size(), 32u) << "a field of Limits was added or removed: describe it in DescribeLimits";
  std::set<std::string> flags, names;
  const std::string doc =
      ReadDoc(std::filesystem::path(MOGRAPH_SOURCE_DIR) / "docs" / "api.md");  // __FILE__ may be relative (ccache)
  ASSERT_FALSE(doc.empty()) << "docs/api.md not found";
  for (const LimitInfo& l : all) {
    EXPECT_TRUE(flags.insert(l.flag).second) << l.flag;
    EXPECT_TRUE(names.insert(l.name).second) << l.name;
    EXPECT_EQ(l.flag.rfind("--", 0), 0u) << l.flag;
    EXPECT_FALSE(l.value.empty()) << l.name;
    EXPECT_FALSE(l.what.empty()) << l.name;
    EXPECT_TRUE(l.status == "-" || l.status == "400" || l.status == "408" || l.status == "413" ||
                l.status == "429" || l.status == "431" || l.status == "503")
        << l.name << ": " << l.status;
    EXPECT_NE(doc.find("| `" + l.flag + "` | " + l.value + " "), std::string::npos)
        << l.flag << " (default " << l.value << ") missing from docs/api.md's Limits table";
  }
}

}  // namespace
}  // namespace mg::api
