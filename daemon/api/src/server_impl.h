// Inside ApiServer (server.h): the route table, the per-request context and the handlers,
// split over server.cc (routing, authentication, bodies, logging, start and stop),
// server_http.cc (queries, route matching, unwanted bodies, error bodies),
// server_control.cc (status, devices, run control, submit), server_runs.cc (the store's
// runs, exports and fits) and server_events.cc (the server-sent event stream).
#pragma once

#include <httplib.h>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "gonio/api/api_json.h"
#include "gonio/api/server.h"
#include "gonio/common/logfmt.h"
#include "gonio/store/store.h"

namespace gonio::api {

using json = nlohmann::ordered_json;

// A request as a handler sees it: the path's parameters ({} in the route), the query
// (checked against the route's list), the body (read within the limit).
struct Call {
  const httplib::Request& req;
  httplib::Response& res;
  std::vector<std::string> params;
  std::vector<std::pair<std::string, std::string>> query;

  std::string body;
  bool read_only = false;  // the request carries the read token, not the control token

  // The query parameter's value, if given.
  std::optional<std::string> query_value(std::string_view name) const;
};

// ---- server_http.cc ---------------------------------------------------------------------

// The most of an unwanted body read and dropped to keep a connection in step.
inline constexpr std::size_t kDrainBytes = std::size_t{64} << 20;

// The query of the request target, in order, percent-decoded. Read from the target itself
// rather than httplib's params, which also hold the fields of a form-encoded body.
Result<std::vector<std::pair<std::string, std::string>>> parse_query(const std::string& target);
// The route's segments against the path's; "{}" takes one segment, into `params`.
bool match(std::string_view pattern, std::string_view path, std::vector<std::string>* params);
// Whether the request has a body (a Content-Length above 0, or chunked).
bool has_body(const httplib::Request& req);
// Reads and forgets a body the request will not use, so that the connection stays in step
// and the client reads the answer; stops (and closes the connection) beyond kDrainBytes.
void discard_body(const httplib::Request& req, httplib::Response& res,
                  const httplib::ContentReader* reader);
// The API's error code for an HTTP status httplib itself set.
std::string_view default_code_of(int status);

// The HTTP status and code of docs/api.md for an error of the engine, the store or a parser.
struct HttpError {
  int status = 500;
  std::string_view code = "internal";
};
HttpError http_error_of(ErrorCode code);

void send_json(httplib::Response& res, int status, const json& body);
void send_error(httplib::Response& res, int status, std::string_view code,
                std::string_view message);
// By the error's code (http_error_of).
void send_error(httplib::Response& res, const Error& error);

struct ApiServer::Impl {
  using Handler = void (Impl::*)(Call&);
  struct Route {
    std::string_view method;              // "GET" (serves HEAD too) or "POST"
    std::string_view pattern;             // "/api/v1/runs/{}/export": {} is one path segment
    std::vector<std::string_view> query;  // the parameters it takes
    Handler handler;
  };

  Impl(engine::Control& c, ServerOptions o) : control(c), options(std::move(o)) {}

  engine::Control& control;
  ServerOptions options;
  httplib::Server http;
  std::thread thread;
  std::mutex lifecycle;  // start() and stop()
  bool started = false, stopped = false;
  int bound_port = 0;
  std::atomic<bool> stopping{false};
  std::atomic<int> streams{0};       // event streams being served
  std::atomic<int> read_streams{0};  // of them, on the read token

  // The fits (exports as fit or MERL, POST fit): at most options.max_fits at once, at most
  // options.max_fits_waiting more waiting for one of them.
  std::mutex fit_mutex;
  std::condition_variable fit_done;
  int fits_running = 0, fits_waiting = 0;
  // A fit's turn: false (and the 503 sent) when too many are running and waiting, or when the
  // server stops while this one waits.
  bool take_fit_turn(Call& call);
  void end_fit_turn();

  Result<void> start();
  void configure_transport();
  void install_handlers();
  Result<void> bind();
  void stop();
  static const std::vector<Route>& routes();
  // Every request of every method comes here (`reader` null for those without a body).
  void dispatch(const httplib::Request& req, httplib::Response& res,
                const httplib::ContentReader* reader);
  // What the request's bearer token allows (kNone, with the reason in `why`).
  enum class Access { kNone, kRead, kControl };
  Access access(const httplib::Request& req, std::string* why) const;
  // Whether the Host header names this server (a listen name, a loopback name or one of
  // options.host_names): a page of another site that rebinds its name to this address
  // sends its own name.
  bool host_allowed(const httplib::Request& req, std::string* why) const;
  // The checks before a route runs: the Host, then the token the route needs; false when a
  // response was sent.
  bool admitted(const httplib::Request& req, httplib::Response& res, const Route& route,
                const httplib::ContentReader* reader, bool* read_only) const;

  // server_control.cc
  void get_status(Call& call);
  void get_devices(Call& call);
  void post_submit(Call& call);
  void post_run_abort(Call& call);
  void post_pause(Call& call);
  void post_resume(Call& call);
  void post_abort(Call& call);
  void post_continue(Call& call);
  void post_estop(Call& call);
  void post_reset(Call& call);
  void post_home(Call& call);
  void post_move(Call& call);
  void post_capture(Call& call);
  void post_calibrate(Call& call);
  // Answers 200 with the status after `done` succeeded, or the error.
  void reply_status(Call& call, const Result<void>& done);

  // server_runs.cc
  void get_runs(Call& call);
  void get_run(Call& call);
  void get_export(Call& call);
  void post_fit(Call& call);
  // The store read-only; nullopt (and a 404 sent) when it does not exist yet.
  std::optional<store::Store> open_store(Call& call);
  // The run named by the path's first parameter (an id or a uuid); nullopt with the error
  // sent when there is none.
  std::optional<store::RunInfo> find_run(Call& call, store::Store& store);

  // server_events.cc
  void get_events(Call& call);
};

}  // namespace gonio::api
