// Request metrics in the Prometheus text exposition format (version 0.0.4):
//   mograph_http_requests_total{method,route,status}            counter
//   mograph_http_request_duration_seconds{method,route}         histogram
// plus gauges supplied at render time (builds running / queued, graphs by status,
// clips stored). `route` is the route pattern ("/v1/graphs/{id}"), never the raw
// path, so the label set stays bounded; unmatched requests count as "unmatched".
// Thread-safe.
#pragma once

#include <array>
#include <map>
#include <mutex>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

namespace mg::server {

struct Gauge {
  std::string name;     // metric name, e.g. "mograph_builds_running"
  std::string help;
  std::string labels;   // already formatted, e.g. status="ready" (may be empty)
  double value = 0;
};

class Metrics {
 public:
  // Upper bounds of the latency histogram buckets, seconds (+Inf implied).
  static constexpr std::array<double, 14> kBuckets = {0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1,
                                                      0.25,  0.5,    1,     2.5,  5,    10,   30};

  void Record(std::string_view method, std::string_view route, int status, double seconds);
  std::string Render(const std::vector<Gauge>& gauges) const;
  // Requests counted so far for (method, route, status) - for tests.
  long long Count(std::string_view method, std::string_view route, int status) const;

 private:
  struct Histogram {
    std::array<long long, kBuckets.size()> buckets{};  // non-cumulative counts
    long long count = 0;
    double sum = 0;
  };
  mutable std::mutex mu_;
  std::map<std::tuple<std::string, std::string, int>, long long> requests_;
  std::map<std::pair<std::string, std::string>, Histogram> latency_;
};

}  // namespace mg::server
