// GET / and GET /index.html serve the embedded web page (server/web_page.h).
#include "server/web_page.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "core/file_io.h"
#include "http_test_support.h"
#include "test_data.h"

namespace mg::server {
namespace {

using testing::TestServer;

constexpr const char* kTitle = "<title>mograph — motion graph synthesis</title>";

class WebPageTest : public testing::SuiteServerTest<WebPageTest> {
 public:
  static constexpr bool kStartDefault = false;  // the page needs no graph
  static ServerOptions Options() {
    ServerOptions options;
    options.service.data_dir = test::TempDir() / "http_web_page";
    return options;
  }
};

TEST_F(WebPageTest, RootServesTheHtmlPage) {
  auto r = server_->Client()->Get("/");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_EQ(r->get_header_value("Cache-Control"), "no-cache");
  EXPECT_NE(r->body.find(kTitle), std::string::npos);
  EXPECT_EQ(r->body.rfind("<!doctype html>", 0), 0u);
  EXPECT_NE(r->body.find("</html>"), std::string::npos);
  EXPECT_EQ(r->body, std::string(WebPageHtml()));
}

TEST_F(WebPageTest, IndexHtmlIsTheSamePage) {
  auto c = server_->Client();
  auto root = c->Get("/");
  auto index = c->Get("/index.html");
  ASSERT_TRUE(root);
  ASSERT_TRUE(index);
  EXPECT_EQ(index->status, 200);
  EXPECT_EQ(index->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_EQ(index->body, root->body);
}

TEST_F(WebPageTest, EmbeddedBytesAreTheSourceFile) {
  // The source tree's page (MOGRAPH_SOURCE_DIR: __FILE__ is relative under ccache, which
  // made this test skip); the embed must be byte-exact (UTF-8 in the title, no lost
  // trailing newline).
  const std::filesystem::path page = std::filesystem::path(MOGRAPH_SOURCE_DIR) / "clients" / "web" / "index.html";
  ASSERT_TRUE(std::filesystem::exists(page)) << page << " not found";
  auto bytes = core::ReadFileToString(page);
  ASSERT_TRUE(bytes.ok()) << bytes.error().message;
  EXPECT_EQ(std::string(WebPageHtml()), bytes.value());
}

TEST_F(WebPageTest, OtherPathsStillGetTheJsonNotFound) {
  auto r = server_->Client()->Get("/index.htm");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 404);
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/json");
}

}  // namespace
}  // namespace mg::server
