// goniod's HTTP API (docs/api.md is the contract): every route, served over the run
// engine's Control interface (engine/control.h) and, for the runs and their exports, over a
// read-only store::Store of its own (StoreOptions::read_only; the engine owns the writer).
//
//   engine::RunEngine engine = …;
//   api::ApiServer server(engine, {.listen = "127.0.0.1", .port = 0, .token = token, …});
//   GONIO_TRY(server.start());       // bound and listening when it returns
//   … server.port() …
//   server.stop();                   // event streams end cleanly, handlers finish
//
// What it promises:
// - Every route needs `Authorization: Bearer <token>` (compared in constant time): a GET
//   the read token or the control token, a POST the control token. A missing or wrong one
//   gets 401, the read token on a POST 403; both are logged. Before that, the Host header
//   must name this server (localhost, 127.0.0.1, ::1, the listen address or one of
//   host_names), else 421: a page of another site whose name was rebound to this address
//   (DNS rebinding) sends its own name and reads nothing.
// - Bodies over max_request_bytes get 413 (the body is not kept); unknown routes 404, a
//   known route with another method 405 (with Allow); a bad body or query 400 naming the
//   field; an engine error its status by ErrorCode (docs/api.md, "Requests and errors");
//   an exception inside a handler 500 with its message. None of these changes anything or
//   stops the server.
// - GET /events is a server-sent event stream of the engine's EventBus: Last-Event-ID or
//   ?since=SEQ resumes after that event, a `lost` event says what is gone, a comment line
//   is sent every keep_alive without events, and stop() ends each stream with its final
//   chunk. Each stream holds one of the server's threads; beyond max_event_streams a
//   stream request gets 503, and the read token may hold all of them but two (kept for the
//   control token).
// - Fits and exports that fit take turns: max_fits at once, max_fits_waiting queued, beyond
//   that 503 with Retry-After (a burst of exports never takes every core and every thread).
// - Each request logs one line through spdlog: `event=request method=POST
//   path=/api/v1/pause status=409 ms=0.4 remote=127.0.0.1`.
#pragma once

#include <chrono>
#include <cstddef>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "gonio/common/error.h"
#include "gonio/engine/control.h"

namespace gonio::api {

struct ServerOptions {
  std::string listen = "127.0.0.1";  // an address; another than loopback only when configured
  int port = 8470;                   // 0: a free port (port() says which)
  std::string token;                 // the control token (every route); required
  std::string read_token;            // the read token (the GETs); required, not the control token
  std::vector<std::string> host_names;  // more names the Host header may give

  std::size_t max_request_bytes = std::size_t{16} << 20;
  // The store the engine writes, read here for runs, show, export and fit; empty or absent
  // file: no runs yet.
  std::string store_path;
  int threads = 16;           // the server's thread pool (each event stream holds one)
  int max_event_streams = 8;  // at most this many at once
  std::chrono::milliseconds keep_alive{15000};  // SSE comment interval without events
  std::chrono::seconds read_timeout{10};        // a request's headers and body
  int fit_threads = 0;                          // Ceres threads of a fit or export (0: every core)
  // Fits (export format=fit|merl, POST fit) run this many at once; this many more wait for a
  // turn; beyond, 503 with Retry-After.
  int max_fits = 1;
  int max_fits_waiting = 4;

  // The first option out of its domain, by name and value.
  Result<void> validate() const;
};

class ApiServer {
 public:
  ApiServer(engine::Control& control, ServerOptions options);
  ~ApiServer();  // stop()
  ApiServer(const ApiServer&) = delete;
  ApiServer& operator=(const ApiServer&) = delete;

  // Binds (the error names the address and why) and serves on a thread of its own.
  Result<void> start();
  int port() const;         // the bound port, once started
  std::string url() const;  // "http://127.0.0.1:PORT"
  // Ends the event streams (each with its final chunk), stops accepting, waits for the
  // requests being handled. Idempotent.
  void stop();

  // Every route served: its method ("GET" or "POST") and path pattern, `{}` for one path
  // segment ("/api/v1/runs/{}/export").
  static std::vector<std::pair<std::string, std::string>> route_table();

  struct Impl;  // api/src/server_impl.h

 private:
  std::unique_ptr<Impl> impl_;
};

// "http://127.0.0.1:8470" for a listen address and port: a wildcard address (0.0.0.0, ::)
// is given as the loopback address of its family, an IPv6 address in brackets.
std::string endpoint_url(const std::string& listen, int port);

}  // namespace gonio::api
