#include "server/http_server.h"

#include <httplib.h>
#include <sys/socket.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <thread>

#include "api/api_error.h"
#include "api/names.h"
#include "api/report_json.h"

namespace mg::server {
namespace {

using RouteHandler = HttpResponse (Service::*)(const HttpRequest&);

struct RouteDef {
  const char* method;
  const char* pattern;  // OpenAPI path template; {name} matches one path segment
  RouteHandler handler;
};

// THE route table: registered below and returned by RegisteredRoutes().
const RouteDef kRoutes[] = {
    {"GET", "/healthz", &Service::Healthz},
    {"GET", "/metrics", &Service::MetricsText},
    {"GET", "/openapi.json", &Service::OpenApi},
    {"GET", "/", &Service::WebPage},
    {"GET", "/index.html", &Service::WebPage},
    {"POST", "/v1/clips", &Service::CreateClip},
    {"GET", "/v1/clips", &Service::ListClips},
    {"GET", "/v1/clips/{id}", &Service::GetClip},
    {"GET", "/v1/clips/{id}/bvh", &Service::GetClipBvh},
    {"DELETE", "/v1/clips/{id}", &Service::DeleteClip},
    {"POST", "/v1/graphs", &Service::CreateGraph},
    {"GET", "/v1/graphs", &Service::ListGraphs},
    {"GET", "/v1/graphs/{id}", &Service::GetGraph},
    {"DELETE", "/v1/graphs/{id}", &Service::DeleteGraph},
    {"GET", "/v1/graphs/{id}/distance.png", &Service::GetDistancePng},
    {"POST", "/v1/graphs/{id}/synthesize", &Service::Synthesize},
};

// "/v1/graphs/{id}/distance.png" -> "/v1/graphs/([^/]+)/distance\.png" (httplib matches the whole path).
std::string PatternToRegex(const std::string& pattern) {
  std::string out;
  for (size_t i = 0; i < pattern.size(); ++i) {
    const char c = pattern[i];
    if (c == '{') {
      const size_t close = pattern.find('}', i);
      out += "([^/]+)";
      i = close;
    } else if (std::string_view(".^$|()[]*+?\\").find(c) != std::string_view::npos) {
      out += '\\';
      out += c;
    } else {
      out += c;
    }
  }
  return out;
}

// Per-request bookkeeping for the access log: httplib runs a request's
// pre-routing handler, route handler and logger on one thread.
struct RequestContext {
  const char* route = nullptr;  // pattern of the matched route; nullptr = unmatched
  bool started = false;
  std::chrono::steady_clock::time_point start;
};
thread_local RequestContext t_request;

bool ConstantTimeEquals(std::string_view a, std::string_view b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  const size_t n = std::min(a.size(), b.size());
  for (size_t i = 0; i < n; ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

// Methods as metric labels: a bounded set.
const char* MethodLabel(const std::string& m) {
  static const char* kKnown[] = {"GET", "HEAD", "POST", "PUT", "DELETE", "OPTIONS", "PATCH"};
  for (const char* k : kKnown)
    if (m == k) return k;
  return "OTHER";
}

void WriteError(httplib::Response& res, const api::ApiError& e) {
  res.status = e.status;
  res.set_content(api::ErrorEnvelope(e), "application/json");
}

// httplib 0.11 listens with a backlog of 5: a burst of connections (32 clients at
// once, a load generator) overflows the kernel's accept queue and clients see
// dropped / reset connections. Linux lets listen() be called again on a listening
// socket to change the backlog; svr_sock_ is protected, hence the subclass.
class ListeningServer : public httplib::Server {
 public:
  bool RaiseBacklog(int backlog) {
    const socket_t sock = svr_sock_;
    return sock != INVALID_SOCKET && ::listen(sock, backlog) == 0;
  }
};

constexpr int kListenBacklog = 1024;

}  // namespace

std::vector<RouteInfo> RegisteredRoutes() {
  std::vector<RouteInfo> out;
  for (const RouteDef& r : kRoutes) out.push_back({r.method, r.pattern});
  return out;
}

struct HttpServer::Impl {
  ServerOptions options;
  std::unique_ptr<Service> service;
  ListeningServer http;
  int bound_port = -1;
  int threads = 1;
  std::atomic<bool> stop_requested{false};

  void Dispatch(const RouteDef& route, const httplib::Request& req, httplib::Response& res);
  void Configure();
};

void HttpServer::Impl::Dispatch(const RouteDef& route, const httplib::Request& req, httplib::Response& res) {
  t_request.route = route.pattern;
  const std::string_view method = route.method;
  if (!options.token.empty() && (method == "POST" || method == "DELETE")) {
    const std::string auth = req.get_header_value("Authorization");
    const std::string_view prefix = "Bearer ";
    const bool ok = auth.size() > prefix.size() && auth.compare(0, prefix.size(), prefix) == 0 &&
                    ConstantTimeEquals(std::string_view(auth).substr(prefix.size()), options.token);
    if (!ok) {
      WriteError(res, api::MakeApiError(401, "unauthenticated",
                                        auth.empty() ? "missing Authorization: Bearer <token> (writes need the server's token)"
                                                     : "wrong token in Authorization header"));
      res.set_header("WWW-Authenticate", "Bearer realm=\"mograph\"");
      return;
    }
  }
  HttpRequest r;
  r.method = req.method;
  for (size_t i = 1; i < req.matches.size(); ++i) r.params.push_back(req.matches[i].str());
  for (const auto& [k, v] : req.params) r.query.emplace_back(k, v);
  r.body = req.body;
  HttpResponse out;
  try {
    out = (service.get()->*route.handler)(r);
  } catch (const std::exception& e) {
    out = ErrorResponse(api::MakeApiError(500, "internal", std::string("internal error: ") + e.what()));
  } catch (...) {
    out = ErrorResponse(api::MakeApiError(500, "internal", "internal error"));
  }
  res.status = out.status;
  for (auto& [k, v] : out.headers) res.set_header(k, v);
  res.set_content(std::move(out.body), out.content_type);
}

void HttpServer::Impl::Configure() {
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  threads = options.threads > 0 ? options.threads : std::max(8, 2 * hw);
  const int n = threads;
  http.new_task_queue = [n] { return new httplib::ThreadPool(static_cast<size_t>(n)); };
  http.set_payload_max_length(options.max_body_bytes);
  // httplib's default also sets SO_REUSEPORT, which lets a second server bind the
  // same port silently and share its connections; keep only SO_REUSEADDR so that
  // "address in use" is reported.
  http.set_socket_options([](socket_t sock) {
    int yes = 1;
    ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  http.set_keep_alive_max_count(100);

  if (!options.cors_origin.empty()) {
    httplib::Headers headers = {
        {"Access-Control-Allow-Origin", options.cors_origin},
        {"Access-Control-Expose-Headers",
         api::ReportHeaderNames() + ", X-Mograph-Deadline-Ms, Location, Content-Disposition"},
    };
    if (options.cors_origin != "*") headers.emplace("Vary", "Origin");
    http.set_default_headers(headers);
  }

  http.set_pre_routing_handler([](const httplib::Request& req, httplib::Response&) {
    t_request.route = nullptr;
    t_request.started = true;
    t_request.start = std::chrono::steady_clock::now();
    // Bodies here are BVH text or JSON, whatever the client labels them. `curl -d` /
    // `--data-binary` label them application/x-www-form-urlencoded, which httplib
    // caps at 8 KB (413) and parses into query parameters. Relabel before the body is
    // read: the Request is httplib's own non-const object, handed out as const.
    auto& headers = const_cast<httplib::Request&>(req).headers;
    const auto ct = headers.find("Content-Type");
    if (ct != headers.end() && ct->second.rfind("application/x-www-form-urlencoded", 0) == 0)
      ct->second = "application/octet-stream";
    return httplib::Server::HandlerResponse::Unhandled;
  });

  for (const RouteDef& route : kRoutes) {
    const std::string regex = PatternToRegex(route.pattern);
    auto handler = [this, &route](const httplib::Request& req, httplib::Response& res) { Dispatch(route, req, res); };
    const std::string_view m = route.method;
    if (m == "GET") {
      http.Get(regex, handler);
    } else if (m == "POST") {
      http.Post(regex, handler);
    } else if (m == "DELETE") {
      http.Delete(regex, handler);
    }
  }
  // CORS preflight for every path.
  http.Options(R"(.*)", [this](const httplib::Request&, httplib::Response& res) {
    t_request.route = "*";
    res.status = 204;
    res.set_header("Allow", "GET, POST, DELETE, OPTIONS");
    if (!options.cors_origin.empty()) {
      res.set_header("Access-Control-Allow-Methods", "GET, POST, DELETE, OPTIONS");
      res.set_header("Access-Control-Allow-Headers", "Authorization, Content-Type");
      res.set_header("Access-Control-Max-Age", "600");
    }
  });

  // Envelope for every error response our handlers did not already describe:
  // httplib's own 404 (no route), 413 (body over the limit), 400 (bad request line).
  const size_t max_mb = std::max<size_t>(1, options.max_body_bytes >> 20);
  httplib::Server::HandlerWithResponse error_handler = [max_mb, this](const httplib::Request& req,
                                                                      httplib::Response& res) {
    if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
    api::ApiError e;
    switch (res.status) {
      case 404:
        e = api::MakeApiError(404, "not_found", "no route for " + api::Printable(req.method) + " " + api::Printable(req.path) +
                                                    " (see GET /openapi.json)");
        break;
      case 413:
        e = api::MakeApiError(413, "payload_too_large",
                              "request body larger than the server's limit of " +
                                  (options.max_body_bytes >= (size_t{1} << 20) ? std::to_string(max_mb) + " MB"
                                                                               : std::to_string(options.max_body_bytes) + " bytes") +
                                  " (--max-body-mb)");
        break;
      case 414: e = api::MakeApiError(414, "uri_too_long", "request URI too long"); break;
      case 400: e = api::MakeApiError(400, "invalid_argument", "malformed HTTP request"); break;
      case 500: e = api::MakeApiError(500, "internal", "internal error"); break;
      default:
        e = api::MakeApiError(res.status, "http_" + std::to_string(res.status), "HTTP error " + std::to_string(res.status));
    }
    e.status = res.status;
    res.set_content(api::ErrorEnvelope(e), "application/json");
    return httplib::Server::HandlerResponse::Handled;
  };
  http.set_error_handler(std::move(error_handler));
  // Backstop: Dispatch already catches, so this only sees exceptions thrown by httplib itself.
  http.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
    std::string what = "internal error";
    try {
      if (ep) std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what += std::string(": ") + e.what();
    } catch (...) {
    }
    WriteError(res, api::MakeApiError(500, "internal", what));
  });

  http.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
    const char* route = t_request.route ? t_request.route : "unmatched";
    const double seconds =
        t_request.started ? std::chrono::duration<double>(std::chrono::steady_clock::now() - t_request.start).count() : 0;
    const char* method = MethodLabel(req.method);
    service->metrics().Record(method, route, res.status, seconds);
    if (options.access_log) {
      char line[256];
      std::snprintf(line, sizeof line, "http %s %s %d %.2fms", method, route, res.status, seconds * 1000);
      service->log()(line);
    }
    t_request = RequestContext{};
  });
}

HttpServer::HttpServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

HttpServer::~HttpServer() {
  Stop();
  if (impl_->service) impl_->service->Shutdown();
}

Result<std::unique_ptr<HttpServer>> HttpServer::Create(ServerOptions options) {
  auto impl = std::make_unique<Impl>();
  impl->options = std::move(options);
  auto service = Service::Create(impl->options.service);
  if (!service.ok()) return service.error();
  impl->service = std::move(service.value());
  impl->Configure();
  return std::unique_ptr<HttpServer>(new HttpServer(std::move(impl)));
}

Result<int> HttpServer::Bind() {
  Impl& s = *impl_;
  if (s.options.port == 0) {
    const int port = s.http.bind_to_any_port(s.options.host);
    if (port <= 0) return MakeError(ErrorCode::kIo, "serve: cannot bind " + s.options.host + " to any port");
    s.bound_port = port;
  } else {
    if (s.options.port < 0 || s.options.port > 65535)
      return MakeError(ErrorCode::kInvalidArgument, "--port: expected 0..65535, got " + std::to_string(s.options.port));
    if (!s.http.bind_to_port(s.options.host, s.options.port))
      return MakeError(ErrorCode::kIo, "serve: cannot bind " + s.options.host + ":" + std::to_string(s.options.port) +
                                           " (address in use, or not a local address?)");
    s.bound_port = s.options.port;
  }
  if (!s.http.RaiseBacklog(kListenBacklog))
    s.service->log()("serve: could not raise the listen backlog (bursts of connections may be refused)");
  return s.bound_port;
}

Status HttpServer::Run() {
  Impl& s = *impl_;
  if (s.bound_port < 0) return MakeError(ErrorCode::kFailedPrecondition, "serve: Run() before Bind()");
  // httplib's stop() only acts once the server is listening: a watchdog re-issues a
  // stop requested earlier (e.g. a signal during start-up) as soon as it can.
  std::atomic<bool> done{false};
  std::thread watchdog([&s, &done] {
    bool issued = false;
    while (!done.load()) {
      if (!issued && s.stop_requested.load() && s.http.is_running()) {
        s.http.stop();
        issued = true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  const bool ok = s.http.listen_after_bind();
  done.store(true);
  watchdog.join();
  s.service->Shutdown();
  if (!ok && !s.stop_requested.load()) return MakeError(ErrorCode::kIo, "serve: the listening socket failed");
  return Status::Ok();
}

void HttpServer::Stop() {
  impl_->stop_requested.store(true);
  if (impl_->http.is_running()) impl_->http.stop();
}

Service& HttpServer::service() { return *impl_->service; }
int HttpServer::port() const { return impl_->bound_port; }
int HttpServer::threads() const { return impl_->threads; }

}  // namespace mg::server
