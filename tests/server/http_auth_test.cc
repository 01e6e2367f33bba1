// Token auth, CORS origin and preflight.
#include <gtest/gtest.h>

#include "http_test_support.h"
#include "test_data.h"

namespace mg::server {
namespace {

using api::Json;
using testing::ExpectError;
using testing::GeneratedBvh;
using testing::JsonOf;
using testing::TestServer;

class HttpAuthTest : public testing::SuiteServerTest<HttpAuthTest> {
 public:
  static constexpr bool kStartDefault = false;
  static ServerOptions Options() {
    ServerOptions options;
    options.service.data_dir = test::TempDir() / "http_auth";
    options.service.default_graph = false;
    options.token = "s3cret-token";
    options.cors_origin = "https://studio.example";
    return options;
  }
};

TEST_F(HttpAuthTest, WritesNeedTheToken) {
  auto c = server_->Client();
  const std::string bvh = GeneratedBvh("auth_walk");
  auto r = c->Post("/v1/clips?name=auth_walk", bvh, "text/plain");
  EXPECT_NE(ExpectError(r, 401, "unauthenticated").find("missing Authorization"), std::string::npos);
  EXPECT_EQ(r->get_header_value("WWW-Authenticate"), "Bearer realm=\"mograph\"");

  httplib::Headers wrong = {{"Authorization", "Bearer nope"}};
  EXPECT_EQ(ExpectError(c->Post("/v1/clips?name=auth_walk", wrong, bvh, "text/plain"), 401, "unauthenticated"),
            "wrong token in Authorization header");
  httplib::Headers not_bearer = {{"Authorization", "Basic czNjcmV0LXRva2Vu"}};
  ExpectError(c->Post("/v1/clips?name=auth_walk", not_bearer, bvh, "text/plain"), 401, "unauthenticated");
  ExpectError(c->Post("/v1/graphs", "{}", "application/json"), 401, "unauthenticated");
  ExpectError(c->Post("/v1/graphs/default/synthesize", "{}", "application/json"), 401, "unauthenticated");

  httplib::Headers right = {{"Authorization", "Bearer s3cret-token"}};
  r = c->Post("/v1/clips?name=auth_walk", right, bvh, "text/plain");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string id = JsonOf(r)["id"];

  // Reads are open.
  r = c->Get(("/v1/clips/" + id).c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  r = c->Get("/v1/clips");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);

  ExpectError(c->Delete(("/v1/clips/" + id).c_str()), 401, "unauthenticated");
  r = c->Delete(("/v1/clips/" + id).c_str(), right);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
}

TEST_F(HttpAuthTest, CorsOriginAndPreflight) {
  auto c = server_->Client();
  auto r = c->Get("/healthz");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->get_header_value("Access-Control-Allow-Origin"), "https://studio.example");
  EXPECT_EQ(r->get_header_value("Vary"), "Origin");
  // Error responses carry it too (a browser must be able to read the envelope).
  r = c->Post("/v1/graphs", "{}", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->get_header_value("Access-Control-Allow-Origin"), "https://studio.example");

  httplib::Headers preflight = {{"Origin", "https://studio.example"},
                                {"Access-Control-Request-Method", "POST"},
                                {"Access-Control-Request-Headers", "authorization, content-type"}};
  r = c->Options("/v1/graphs/default/synthesize", preflight);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 204);
  EXPECT_EQ(r->get_header_value("Access-Control-Allow-Origin"), "https://studio.example");
  EXPECT_NE(r->get_header_value("Access-Control-Allow-Methods").find("POST"), std::string::npos);
  EXPECT_NE(r->get_header_value("Access-Control-Allow-Headers").find("Authorization"), std::string::npos);
}

TEST_F(HttpAuthTest, PortInUseIsAnError) {
  ServerOptions options;
  options.host = "127.0.0.1";
  options.port = server_->port();
  options.service.data_dir = test::TempDir() / "http_auth_second";
  options.service.default_graph = false;
  options.service.log = [](std::string_view) {};
  auto second = HttpServer::Create(options);
  ASSERT_TRUE(second.ok());
  auto port = (*second)->Bind();
  ASSERT_FALSE(port.ok());
  EXPECT_NE(port.error().message.find("cannot bind 127.0.0.1:" + std::to_string(server_->port())), std::string::npos)
      << port.error().message;
}

}  // namespace
}  // namespace mg::server
