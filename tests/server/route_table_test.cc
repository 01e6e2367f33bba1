// The OpenAPI document lists exactly the routes the server registers.
#include <gtest/gtest.h>

#include <algorithm>

#include "api/openapi.h"
#include "server/http_server.h"

namespace mg::server {
namespace {

TEST(RouteTable, OpenApiListsExactlyTheRegisteredRoutes) {
  std::vector<std::pair<std::string, std::string>> registered;
  for (const RouteInfo& r : RegisteredRoutes()) registered.emplace_back(r.method, r.pattern);
  std::sort(registered.begin(), registered.end());
  const auto documented = api::OpenApiOperations(api::OpenApiDocument());
  EXPECT_EQ(registered, documented);
  // No duplicates in the table.
  EXPECT_EQ(std::adjacent_find(registered.begin(), registered.end()), registered.end());
  EXPECT_EQ(registered.size(), 19u);
}

}  // namespace
}  // namespace mg::server
