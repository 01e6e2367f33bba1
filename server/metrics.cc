#include "server/metrics.h"

#include "core/format.h"

namespace mg::server {
namespace {

// Label values: escape backslash, quote and newline as the format requires.
std::string Escape(std::string_view s) {
  std::string out;
  for (char c : s) {
    if (c == '\\' || c == '"') {
      out += '\\';
      out += c;
    } else if (c == '\n') {
      out += "\\n";
    } else {
      out += c;
    }
  }
  return out;
}

std::string Number(double v) { return core::General(v, 10); }

}  // namespace

void Metrics::Record(std::string_view method, std::string_view route, int status, double seconds) {
  std::lock_guard<std::mutex> lock(mu_);
  ++requests_[{std::string(method), std::string(route), status}];
  Histogram& h = latency_[{std::string(method), std::string(route)}];
  size_t b = 0;
  while (b < kBuckets.size() && seconds > kBuckets[b]) ++b;
  if (b < kBuckets.size()) ++h.buckets[b];
  ++h.count;
  h.sum += seconds;
}

long long Metrics::Count(std::string_view method, std::string_view route, int status) const {
  std::lock_guard<std::mutex> lock(mu_);
  const auto it = requests_.find({std::string(method), std::string(route), status});
  return it == requests_.end() ? 0 : it->second;
}

std::string Metrics::Render(const std::vector<Gauge>& gauges) const {
  std::string out;
  {
    std::lock_guard<std::mutex> lock(mu_);
    out += "# HELP mograph_http_requests_total HTTP requests by method, route pattern and status.\n";
    out += "# TYPE mograph_http_requests_total counter\n";
    for (const auto& [key, n] : requests_) {
      const auto& [method, route, status] = key;
      out += "mograph_http_requests_total{method=\"" + Escape(method) + "\",route=\"" + Escape(route) +
             "\",status=\"" + std::to_string(status) + "\"} " + std::to_string(n) + "\n";
    }
    out += "# HELP mograph_http_request_duration_seconds Time from the request being read to the response being ready.\n";
    out += "# TYPE mograph_http_request_duration_seconds histogram\n";
    for (const auto& [key, h] : latency_) {
      const std::string labels = "method=\"" + Escape(key.first) + "\",route=\"" + Escape(key.second) + "\"";
      long long cumulative = 0;
      for (size_t b = 0; b < kBuckets.size(); ++b) {
        cumulative += h.buckets[b];
        out += "mograph_http_request_duration_seconds_bucket{" + labels + ",le=\"" + Number(kBuckets[b]) + "\"} " +
               std::to_string(cumulative) + "\n";
      }
      out += "mograph_http_request_duration_seconds_bucket{" + labels + ",le=\"+Inf\"} " + std::to_string(h.count) +
             "\n";
      out += "mograph_http_request_duration_seconds_sum{" + labels + "} " + Number(h.sum) + "\n";
      out += "mograph_http_request_duration_seconds_count{" + labels + "} " + std::to_string(h.count) + "\n";
    }
  }
  std::string last_name;
  for (const Gauge& g : gauges) {
    if (g.name != last_name) {
      out += "# HELP " + g.name + " " + g.help + "\n";
      out += "# TYPE " + g.name + " gauge\n";
      last_name = g.name;
    }
    out += g.name + (g.labels.empty() ? std::string() : "{" + g.labels + "}") + " " + Number(g.value) + "\n";
  }
  return out;
}

}  // namespace mg::server
