#include "server/http_server.h"

#include <fmt/format.h>
#include <httplib.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <optional>
#include <regex>
#include <exception>
#include <thread>

#include "api/api_error.h"
#include "api/names.h"
#include "api/report_json.h"
#include "server/connection.h"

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
    {"POST", "/v1/graphs/{id}/sessions", &Service::CreateSession},
    {"POST", "/v1/graphs/{id}/sessions/{sid}/step", &Service::StepSession},
    {"DELETE", "/v1/graphs/{id}/sessions/{sid}", &Service::DeleteSession},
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
//
// The subclass also serves each connection itself (server/connection.h): httplib's
// own loop reads through a stream with per-recv timeouts only; ours reads through
// a DeadlineStream (header / body deadlines and byte budgets, shutdown noticed
// within 100 ms) and calls httplib's request processing for each request.
// process_and_close_socket is a private virtual of httplib::Server: overriding
// it is allowed, and process_request, which it calls, is protected.
class ListeningServer : public httplib::Server {
 public:
  bool RaiseBacklog(int backlog) {
    const socket_t sock = svr_sock_;
    return sock != INVALID_SOCKET && ::listen(sock, backlog) == 0;
  }
  const api::Limits* limits = nullptr;
  const std::atomic<bool>* stopping = nullptr;
  std::function<std::string()> shed_response;  // the whole HTTP response for a shed connection

 private:
  bool process_and_close_socket(socket_t sock) override {
    if (ShedCurrentConnection()) {
      WriteAndClose(sock, shed_response());
      return true;
    }
    // Responses are written as headers + body: without TCP_NODELAY the body can wait
    // for the client's delayed ACK of the headers.
    int one = 1;
    ::setsockopt(sock, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    DeadlineStream stream(sock, *limits, stopping);
    Connection conn;
    conn.stream = &stream;
    SetCurrentConnection(&conn);
    bool ret = false;
    bool first = true;
    for (size_t count = std::max<size_t>(1, keep_alive_max_count_); count > 0 && svr_sock_ != INVALID_SOCKET;
         --count) {
      if (first) {
        if (!stream.WaitForRequest(std::chrono::seconds(std::max(1, limits->header_timeout_s)))) break;
      } else {
        if (!stream.WaitForRequest(std::chrono::seconds(std::max(1, limits->keep_alive_timeout_s)))) break;
        stream.StartRequest();
      }
      first = false;
      bool closed = false;
      const bool last = count == 1 || (stopping && stopping->load());
      ret = process_request(stream, last, closed, nullptr);
      if (!ret || closed || conn.close_after_response || stream.failure() != DeadlineStream::Failure::kNone) {
        conn.close_after_response = true;
        break;
      }
    }
    SetCurrentConnection(nullptr);
    if (conn.close_after_response) {
      LingeringClose(sock, std::chrono::milliseconds(2000), stopping);
    } else {
      ::shutdown(sock, SHUT_RDWR);
      ::close(sock);
    }
    return ret;
  }
};

// Marks the request "Connection: close" (httplib then says so in the response and
// ends the connection) and the connection to be closed after it.
void CloseAfterResponse(const httplib::Request& req) {
  auto& headers = const_cast<httplib::Request&>(req).headers;
  headers.erase("Connection");
  headers.emplace("Connection", "close");
  if (Connection* c = CurrentConnection()) c->close_after_response = true;
}

bool IEquals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i]))) return false;
  return true;
}

std::string Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return std::string(s);
}

std::string SizeText(size_t bytes) {
  return bytes >= (size_t{1} << 20) && bytes % (size_t{1} << 20) == 0 ? std::to_string(bytes >> 20) + " MiB"
                                                                        : std::to_string(bytes) + " bytes";
}

// Decides, from the headers alone, how much body a request may send, before any
// of it is read. An error when the body is refused outright: compressed (415), a
// transfer coding other than chunked (411), ambiguous framing (400), a declared
// length over the limit (413). Otherwise the byte budget for the body: its
// Content-Length, or for chunked bodies the limit plus room for the chunk framing
// (the decoded body is checked against the limit itself in Dispatch).
std::optional<api::ApiError> CheckBodyFraming(const httplib::Request& req, size_t max_body, uint64_t* budget) {
  const size_t encodings = req.get_header_value_count("Content-Encoding");
  for (size_t i = 0; i < encodings; ++i) {
    const std::string v = Trim(req.get_header_value("Content-Encoding", i));
    if (!v.empty() && !IEquals(v, "identity"))
      return api::MakeApiError(415, "unsupported_media_type",
                               "Content-Encoding: " + api::Printable(v) +
                                   " is not accepted; send the body uncompressed (the body limit of " +
                                   SizeText(max_body) + " applies to the bytes sent)");
  }
  const bool has_te = req.has_header("Transfer-Encoding");
  const bool has_cl = req.has_header("Content-Length");
  if (has_te) {
    const std::string te = Trim(req.get_header_value("Transfer-Encoding"));
    if (req.get_header_value_count("Transfer-Encoding") != 1 || !IEquals(te, "chunked"))
      return api::MakeApiError(411, "length_required",
                               "Transfer-Encoding: " + api::Printable(te) +
                                   " is not supported; send the body with a Content-Length (or "
                                   "Transfer-Encoding: chunked alone)");
    if (has_cl)
      return api::MakeApiError(400, "invalid_argument",
                               "both Transfer-Encoding and Content-Length given; send one of them");
    *budget = max_body + max_body / 8 + (64 << 10);
    return std::nullopt;
  }
  if (!has_cl) {
    *budget = 0;
    return std::nullopt;
  }
  std::string first;
  for (size_t i = 0; i < req.get_header_value_count("Content-Length"); ++i) {
    const std::string v = Trim(req.get_header_value("Content-Length", i));
    bool digits = !v.empty() && v.size() <= 19;
    for (char c : v) digits = digits && c >= '0' && c <= '9';
    if (!digits || (i > 0 && v != first))
      return api::MakeApiError(400, "invalid_argument",
                               "Content-Length: expected one non-negative integer, got '" + api::Printable(v) + "'");
    first = v;
  }
  const uint64_t length = std::stoull(first);
  if (length > max_body)
    return api::MakeApiError(413, "payload_too_large",
                             "request body of " + std::to_string(length) + " bytes is larger than the limit of " +
                                 SizeText(max_body) + " (--max-body-mib)");
  *budget = length;
  return std::nullopt;
}

constexpr int kListenBacklog = 1024;

// The route table's patterns as whole-path regexes, compiled once: for requests
// no handler took (a wrong method: 405 with Allow; a body refused before routing:
// its route in the log and metrics).
struct RouteMatcher {
  std::vector<std::pair<const RouteDef*, std::regex>> routes;
  RouteMatcher() {
    for (const RouteDef& r : kRoutes) routes.emplace_back(&r, std::regex(PatternToRegex(r.pattern)));
  }
  // The pattern of the route with this method and path; else of any route with
  // this path; nullptr when no route has the path.
  const char* Pattern(const std::string& method, const std::string& path) const {
    const char* any = nullptr;
    for (const auto& [r, re] : routes) {
      if (!std::regex_match(path, re)) continue;
      if (method == r->method || (method == "HEAD" && std::string_view(r->method) == "GET")) return r->pattern;
      if (!any) any = r->pattern;
    }
    return any;
  }
  // "GET, DELETE, OPTIONS": the methods of the routes matching the path (HEAD with
  // GET, as httplib answers it); empty when none does.
  std::string Allow(const std::string& path) const {
    std::vector<std::string> methods;
    for (const auto& [r, re] : routes)
      if (std::regex_match(path, re) && std::find(methods.begin(), methods.end(), r->method) == methods.end())
        methods.push_back(r->method);
    if (methods.empty()) return "";
    if (std::find(methods.begin(), methods.end(), "GET") != methods.end()) methods.push_back("HEAD");
    methods.push_back("OPTIONS");
    std::string out;
    for (const std::string& m : methods) out += (out.empty() ? "" : ", ") + m;
    return out;
  }
};

const RouteMatcher& Routes() {
  static const RouteMatcher m;
  return m;
}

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
  std::atomic<bool> stop_requested{false};
  ConnectionPool* pool = nullptr;  // owned by httplib while it listens
  std::mutex pool_mu;

  void Dispatch(const RouteDef& route, const httplib::Request& req, httplib::Response& res);
  // Configure's steps: connection limits, timeouts and CORS headers; the pre-routing
  // check of each request's body framing; the routes; error envelopes; the access log.
  void Configure();
  void ConfigureConnections();
  void ConfigurePreRouting();
  void ConfigureRoutes();
  void ConfigureErrors();
  void ConfigureLogger();
  // The envelope of an error response no handler described (Configure's error handler).
  httplib::Server::HandlerResponse DescribeError(const httplib::Request& req, httplib::Response& res);
};

void HttpServer::Impl::Dispatch(const RouteDef& route, const httplib::Request& req, httplib::Response& res) {
  t_request.route = route.pattern;
  if (Connection* c = CurrentConnection()) c->stream->StartHandler();
  const size_t max_body = options.service.limits.max_body_bytes;
  if (req.body.size() > max_body) {  // a chunked body, decoded
    CloseAfterResponse(req);
    WriteError(res, api::MakeApiError(413, "payload_too_large",
                                      "request body of " + std::to_string(req.body.size()) +
                                          " bytes is larger than the limit of " + SizeText(max_body) +
                                          " (--max-body-mib)"));
    return;
  }
  const std::string_view method = route.method;
  if (!options.token.empty() && (method == "POST" || method == "DELETE")) {
    const std::string auth = req.get_header_value("Authorization");
    // RFC 7235: the scheme is case-insensitive ("bearer", "BEARER"); blanks after it.
    const std::string_view prefix = "Bearer";
    std::string_view credentials;
    const bool scheme = auth.size() > prefix.size() && IEquals(std::string_view(auth).substr(0, prefix.size()), prefix) &&
                        (auth[prefix.size()] == ' ' || auth[prefix.size()] == '\t');
    if (scheme) {
      credentials = std::string_view(auth).substr(prefix.size());
      while (!credentials.empty() && (credentials.front() == ' ' || credentials.front() == '\t')) credentials.remove_prefix(1);
      while (!credentials.empty() && (credentials.back() == ' ' || credentials.back() == '\t')) credentials.remove_suffix(1);
    }
    const bool ok = scheme && ConstantTimeEquals(credentials, options.token);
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
    // The details (which may name files of the server) go to the log only.
    service->log()(std::string("http: internal error in ") + route.method + " " + route.pattern + ": " + e.what());
    out = ErrorResponse(api::MakeApiError(500, "internal", "internal error (the server log has the details)"));
  } catch (...) {
    out = ErrorResponse(api::MakeApiError(500, "internal", "internal error"));
  }
  if (out.status >= 500 && out.status != 503) {
    // A 500's message may name the server's files (the store's paths, an I/O
    // error): the log gets it, the client the code and a generic message.
    service->log()(std::string("http: ") + route.method + " " + route.pattern + ": " + std::to_string(out.status) +
                   ": " + out.body);
    std::string code = "internal";
    if (auto j = api::ParseJson(out.body); j.ok() && j->contains("error") && (*j)["error"].contains("code") &&
                                            (*j)["error"]["code"].is_string())
      code = (*j)["error"]["code"].get<std::string>();
    out.body = api::ErrorEnvelope(code, "internal error (the server log has the details)");
    out.content_type = "application/json";
  }
  res.status = out.status;
  for (auto& [k, v] : out.headers) res.set_header(k, v);
  res.set_content(std::move(out.body), out.content_type);
}

void HttpServer::Impl::Configure() {
  ConfigureConnections();
  ConfigurePreRouting();
  ConfigureRoutes();
  ConfigureErrors();
  ConfigureLogger();
}

void HttpServer::Impl::ConfigureConnections() {
  const api::Limits& limits = options.service.limits;
  http.limits = &options.service.limits;
  http.stopping = &stop_requested;
  http.new_task_queue = [this] {
    auto* pool = new ConnectionPool(options.service.limits.max_connections, options.service.limits.max_queued_connections);
    std::lock_guard<std::mutex> lock(pool_mu);
    this->pool = pool;
    return pool;
  };
  http.shed_response = [this] {
    const std::string body = api::ErrorEnvelope(api::MakeApiError(
        503, "unavailable",
        "the server is at its limit of " + std::to_string(options.service.limits.max_connections) +
            " connections (--max-connections) and " + std::to_string(options.service.limits.max_queued_connections) +
            " waiting (--max-queued-connections); retry shortly"));
    std::string r = "HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/json\r\nRetry-After: 1\r\n";
    if (!options.cors_origin.empty()) r += "Access-Control-Allow-Origin: " + options.cors_origin + "\r\n";
    r += "Connection: close\r\nContent-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
    return r;
  };
  http.set_payload_max_length(limits.max_body_bytes);
  http.set_read_timeout(std::max(1, limits.read_timeout_s), 0);
  http.set_write_timeout(std::max(1, limits.write_timeout_s), 0);
  http.set_keep_alive_timeout(std::max(1, limits.keep_alive_timeout_s));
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
}

void HttpServer::Impl::ConfigurePreRouting() {
  http.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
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
    // The body's framing, decided before a byte of it is read (httplib reads
    // chunked and compressed bodies without its limit, and a POST without a length
    // until the client closes: HTTP/1.1 says such a request has no body).
    uint64_t budget = 0;
    if (auto refused = CheckBodyFraming(req, options.service.limits.max_body_bytes, &budget)) {
      CloseAfterResponse(req);
      WriteError(res, *refused);
      return httplib::Server::HandlerResponse::Handled;
    }
    if (!req.has_header("Transfer-Encoding") && !req.has_header("Content-Length"))
      headers.emplace("Content-Length", "0");
    if (Connection* c = CurrentConnection()) c->stream->StartBody(budget);
    return httplib::Server::HandlerResponse::Unhandled;
  });
}

void HttpServer::Impl::ConfigureRoutes() {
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
}

// Envelope for every error response our handlers did not already describe:
// httplib's own 404 (no route), 413 (body over the limit), 400 (bad request line).
httplib::Server::HandlerResponse HttpServer::Impl::DescribeError(const httplib::Request& req, httplib::Response& res) {
  if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
  api::ApiError e;
  // A read our stream refused: say why (httplib reports every failed read as 400).
  const Connection* conn = CurrentConnection();
  const auto failure = conn ? conn->stream->failure() : DeadlineStream::Failure::kNone;
  if (failure != DeadlineStream::Failure::kNone) CloseAfterResponse(req);
  const api::Limits& lim = options.service.limits;
  switch (failure) {
    case DeadlineStream::Failure::kHeaderTimeout:
      res.status = 408;
      e = api::MakeApiError(408, "request_timeout",
                            "request headers not received within " + std::to_string(lim.header_timeout_s) +
                                " s (--header-timeout-s) or a pause longer than " +
                                std::to_string(lim.read_timeout_s) + " s (--read-timeout-s)");
      break;
    case DeadlineStream::Failure::kHeaderTooLarge:
      res.status = 431;
      e = api::MakeApiError(431, "headers_too_large",
                            "request line and headers larger than the limit of " +
                                std::to_string(lim.max_header_bytes >> 10) + " KiB (--max-header-kb)");
      break;
    case DeadlineStream::Failure::kBodyTimeout:
      res.status = 408;
      e = api::MakeApiError(408, "request_timeout",
                            "request body not received within " + std::to_string(lim.body_timeout_s) +
                                " s (--body-timeout-s) or a pause longer than " +
                                std::to_string(lim.read_timeout_s) + " s (--read-timeout-s)");
      break;
    case DeadlineStream::Failure::kBodyTooLarge:
      res.status = 413;
      e = api::MakeApiError(413, "payload_too_large",
                            "request body larger than the limit of " + SizeText(lim.max_body_bytes) +
                                " (--max-body-mib)");
      break;
    case DeadlineStream::Failure::kStopping:
      res.status = 503;
      e = api::MakeApiError(503, "unavailable", "the server is shutting down");
      break;
    case DeadlineStream::Failure::kNone: break;
  }
  if (failure != DeadlineStream::Failure::kNone) {
    res.set_content(api::ErrorEnvelope(e), "application/json");
    return httplib::Server::HandlerResponse::Handled;
  }
  switch (res.status) {
    case 404:
      if (const std::string allow = Routes().Allow(req.path); !allow.empty()) {
        // The path exists, the method does not (RFC 9110: 405 with Allow).
        res.status = 405;
        res.set_header("Allow", allow);
        t_request.route = Routes().Pattern(req.method, req.path);
        e = api::MakeApiError(405, "method_not_allowed",
                              api::Printable(req.method) + " is not allowed on " + api::Printable(req.path) +
                                  "; allowed: " + allow + " (see GET /openapi.json)");
        break;
      }
      e = api::MakeApiError(404, "not_found", "no route for " + api::Printable(req.method) + " " + api::Printable(req.path) +
                                                  " (see GET /openapi.json)");
      break;
    case 413:
      e = api::MakeApiError(413, "payload_too_large",
                            "request body larger than the server's limit of " +
                                SizeText(options.service.limits.max_body_bytes) + " (--max-body-mib)");
      break;
    case 414:
      CloseAfterResponse(req);  // what follows on the connection cannot be trusted
      e = api::MakeApiError(414, "uri_too_long", "request URI too long");
      break;
    case 400:
      CloseAfterResponse(req);
      e = api::MakeApiError(400, "invalid_argument", "malformed HTTP request");
      break;
    case 500: e = api::MakeApiError(500, "internal", "internal error"); break;
    default:
      e = api::MakeApiError(res.status, "http_" + std::to_string(res.status), "HTTP error " + std::to_string(res.status));
  }
  e.status = res.status;
  res.set_content(api::ErrorEnvelope(e), "application/json");
  return httplib::Server::HandlerResponse::Handled;
}

void HttpServer::Impl::ConfigureErrors() {
  httplib::Server::HandlerWithResponse describe = [this](const httplib::Request& req, httplib::Response& res) {
    return DescribeError(req, res);
  };
  http.set_error_handler(std::move(describe));
  // Backstop: Dispatch already catches, so this only sees exceptions thrown by httplib itself.
  http.set_exception_handler([this](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
    try {
      if (ep) std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      service->log()(std::string("http: internal error: ") + e.what());
    } catch (...) {
    }
    WriteError(res, api::MakeApiError(500, "internal", "internal error (the server log has the details)"));
  });
}

void HttpServer::Impl::ConfigureLogger() {
  http.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
    // A request refused before its handler ran (413, 408, 415, ...) is logged with
    // the route its path names; "unmatched" only when no route has that path.
    const char* route = t_request.route ? t_request.route : Routes().Pattern(req.method, req.path);
    if (!route) route = "unmatched";
    const double seconds =
        t_request.started ? std::chrono::duration<double>(std::chrono::steady_clock::now() - t_request.start).count() : 0;
    const char* method = MethodLabel(req.method);
    service->metrics().Record(method, route, res.status, seconds);
    if (options.access_log) {
      service->log()(fmt::format("http {} {} {} {:.2f}ms", method, route, res.status, seconds * 1000));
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
  if (impl_->service) impl_->service->BeginShutdown();  // syntheses in flight: 503 now
  if (impl_->http.is_running()) impl_->http.stop();
}

Service& HttpServer::service() { return *impl_->service; }
int HttpServer::port() const { return impl_->bound_port; }
int HttpServer::max_connections() const { return impl_->options.service.limits.max_connections; }

}  // namespace mg::server
