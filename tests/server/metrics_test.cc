#include "server/metrics.h"

#include <gtest/gtest.h>

namespace mg::server {
namespace {

TEST(Metrics, CountersAndCumulativeHistogram) {
  Metrics m;
  m.Record("GET", "/healthz", 200, 0.0005);
  m.Record("GET", "/healthz", 200, 0.003);
  m.Record("POST", "/v1/graphs/{id}/synthesize", 409, 0.2);
  m.Record("GET", "/healthz", 500, 100);
  EXPECT_EQ(m.Count("GET", "/healthz", 200), 2);
  EXPECT_EQ(m.Count("GET", "/healthz", 404), 0);
  const std::string text = m.Render({{"mograph_builds_running", "Builds.", "", 2},
                                     {"mograph_graphs_stored", "Graphs.", "status=\"ready\"", 3},
                                     {"mograph_graphs_stored", "Graphs.", "status=\"failed\"", 1}});
  EXPECT_NE(text.find("mograph_http_requests_total{method=\"GET\",route=\"/healthz\",status=\"200\"} 2\n"),
            std::string::npos);
  EXPECT_NE(text.find("mograph_http_requests_total{method=\"POST\",route=\"/v1/graphs/{id}/synthesize\",status=\"409\"} 1\n"),
            std::string::npos);
  const std::string h = "mograph_http_request_duration_seconds_bucket{method=\"GET\",route=\"/healthz\",";
  EXPECT_NE(text.find(h + "le=\"0.001\"} 1\n"), std::string::npos) << text;
  EXPECT_NE(text.find(h + "le=\"0.005\"} 2\n"), std::string::npos) << text;
  EXPECT_NE(text.find(h + "le=\"30\"} 2\n"), std::string::npos) << text;  // the 100 s one only in +Inf
  EXPECT_NE(text.find(h + "le=\"+Inf\"} 3\n"), std::string::npos) << text;
  EXPECT_NE(text.find("mograph_http_request_duration_seconds_count{method=\"GET\",route=\"/healthz\"} 3\n"),
            std::string::npos);
  EXPECT_NE(text.find("mograph_builds_running 2\n"), std::string::npos);
  EXPECT_NE(text.find("mograph_graphs_stored{status=\"ready\"} 3\n"), std::string::npos);
  // One HELP/TYPE block per metric name.
  size_t count = 0;
  for (size_t p = text.find("# TYPE mograph_graphs_stored gauge"); p != std::string::npos;
       p = text.find("# TYPE mograph_graphs_stored gauge", p + 1))
    ++count;
  EXPECT_EQ(count, 1u);
}

}  // namespace
}  // namespace mg::server
