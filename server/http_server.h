// `mograph serve`: the Service's routes over HTTP/1.1 with cpp-httplib.
//
// One route table (kRoutes in http_server.cc) both registers the handlers and is
// what RegisteredRoutes() returns; tests compare it with the OpenAPI document.
// Around every route:
// - auth: with a token, POST and DELETE need "Authorization: Bearer <token>"
//   (401 otherwise); reads are open;
// - CORS: Access-Control-Allow-Origin: <cors_origin> (and the X-Mograph-* report
//   headers exposed) on every response, OPTIONS preflight for any path;
// - limits (api/limits.h, ServiceOptions::limits): connections served one thread
//   each with header / body deadlines and byte budgets (server/connection.h);
//   bodies over max_body_bytes get 413 whatever their framing, compressed bodies
//   415, transfer codings other than chunked 411; a full server answers 503;
// - errors: every error response, including httplib's own (404 no route, 413,
//   400), carries the JSON envelope; an exception in a handler becomes a 500
//   envelope, never a crash;
// - an access log line per request: "http <METHOD> <route pattern> <status> <ms>ms",
//   and the metrics of GET /metrics.
#pragma once

#include <atomic>
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "core/result.h"
#include "server/service.h"

namespace mg::server {

struct ServerOptions {
  std::string host = "127.0.0.1";
  int port = 8080;                          // 0 = any free port (Bind reports it)
  ServiceOptions service;
  std::string token;                        // empty = no auth
  std::string cors_origin = "*";            // empty = no CORS headers
  bool access_log = true;
  // Limits (body size, connections, timeouts, ...) are service.limits (api/limits.h).
};

struct RouteInfo {
  std::string method;   // "GET", "POST", "DELETE"
  std::string pattern;  // OpenAPI-style path template: "/v1/graphs/{id}/synthesize"
};

// Every route the server registers, in table order (OPTIONS preflight not included).
std::vector<RouteInfo> RegisteredRoutes();

class HttpServer {
 public:
  // Opens the store (ServiceOptions::data_dir); does not bind or start the default graph.
  static Result<std::unique_ptr<HttpServer>> Create(ServerOptions options);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Binds host:port (port 0: any free port); returns the bound port.
  Result<int> Bind();
  // Serves until Stop(); then finishes requests in flight and shuts the service down
  // (builds cancelled). Call Bind() first.
  Status Run();
  // Thread-safe, idempotent, callable before or during Run(): stop accepting,
  // let Run() return once requests in flight are answered.
  void Stop();

  Service& service();
  int port() const;
  int max_connections() const;

 private:
  struct Impl;
  explicit HttpServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace mg::server
