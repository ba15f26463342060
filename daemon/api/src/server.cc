// ApiServer: the route table, authentication, request bodies, errors, logging, start, stop.
#include "gonio/api/server.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <exception>

#include "gonio/api/token.h"
#include "server_impl.h"

namespace gonio::api {

std::string endpoint_url(const std::string& listen, int port) {
  std::string host = listen;
  if (host == "0.0.0.0") host = "127.0.0.1";
  if (host == "::" || host == "[::]") host = "::1";
  if (host.find(':') != std::string::npos && host.front() != '[') host = "[" + host + "]";
  return fmt::format("http://{}:{}", host, port);
}
namespace {

using Clock = std::chrono::steady_clock;

// When the request being handled on this thread began (httplib serves one connection, and
// so one request at a time, per thread); set before routing, read by the logger.
thread_local Clock::time_point t_request_start{};

}  // namespace

Result<void> ServerOptions::validate() const {
  if (token.size() != kTokenHexDigits)
    return make_error(ErrorCode::kInvalidArgument,
                      "server: token: {} characters, expected {} hex digits", token.size(),
                      kTokenHexDigits);
  if (read_token.size() != kTokenHexDigits)
    return make_error(ErrorCode::kInvalidArgument,
                      "server: read token: {} characters, expected {} hex digits",
                      read_token.size(), kTokenHexDigits);
  if (token_matches(token, read_token))
    return make_error(ErrorCode::kInvalidArgument,
                      "server: the read token is the control token; they must differ");
  if (port < 0 || port > 65535)
    return make_error(ErrorCode::kInvalidArgument, "server: port = {}: must be in [0, 65535]",
                      port);
  if (max_request_bytes < 1024)
    return make_error(ErrorCode::kInvalidArgument,
                      "server: max_request_bytes = {}: must be at least 1024", max_request_bytes);
  if (threads < 2 || threads > 256)
    return make_error(ErrorCode::kInvalidArgument, "server: threads = {}: must be in [2, 256]",
                      threads);
  if (max_event_streams < 1 || max_event_streams >= threads)
    return make_error(ErrorCode::kInvalidArgument,
                      "server: max_event_streams = {}: must be in [1, threads - 1 = {}]",
                      max_event_streams, threads - 1);
  if (keep_alive.count() < 10)
    return make_error(ErrorCode::kInvalidArgument,
                      "server: keep_alive = {} ms: must be at least 10 ms", keep_alive.count());
  if (read_timeout.count() < 1)
    return make_error(ErrorCode::kInvalidArgument, "server: read_timeout: must be at least 1 s");
  if (fit_threads < 0)
    return make_error(ErrorCode::kInvalidArgument, "server: fit_threads = {}: must be >= 0",
                      fit_threads);
  for (const std::string& name : host_names)
    if (name.empty())
      return make_error(ErrorCode::kInvalidArgument, "server: host_names: an empty name");
  if (max_fits < 1 || max_fits_waiting < 0)
    return make_error(ErrorCode::kInvalidArgument,
                      "server: max_fits = {} must be at least 1, max_fits_waiting = {} at least 0",
                      max_fits, max_fits_waiting);
  // Each event stream and each fit (running or waiting) holds a thread; one is left for the
  // rest (status, control).
  if (max_event_streams + max_fits + max_fits_waiting >= threads)
    return make_error(ErrorCode::kInvalidArgument,
                      "server: max_event_streams + max_fits + max_fits_waiting = {}: must be below "
                      "threads = {}",
                      max_event_streams + max_fits + max_fits_waiting, threads);
  return {};
}

// ---- routing ---------------------------------------------------------------------------

const std::vector<ApiServer::Impl::Route>& ApiServer::Impl::routes() {
  static const std::vector<Route> kRoutes = {
      {"GET", "/api/v1/status", {}, &Impl::get_status},
      {"GET", "/api/v1/devices", {}, &Impl::get_devices},
      {"GET", "/api/v1/events", {"since"}, &Impl::get_events},
      {"GET", "/api/v1/runs", {}, &Impl::get_runs},
      {"POST", "/api/v1/runs", {}, &Impl::post_submit},
      {"GET", "/api/v1/runs/{}", {"targets"}, &Impl::get_run},
      {"GET", "/api/v1/runs/{}/export", {"format", "model", "loss", "rejected"}, &Impl::get_export},
      {"POST", "/api/v1/runs/{}/fit", {}, &Impl::post_fit},
      {"POST", "/api/v1/runs/{}/abort", {}, &Impl::post_run_abort},
      {"POST", "/api/v1/pause", {}, &Impl::post_pause},
      {"POST", "/api/v1/resume", {}, &Impl::post_resume},
      {"POST", "/api/v1/abort", {}, &Impl::post_abort},
      {"POST", "/api/v1/continue", {}, &Impl::post_continue},
      {"POST", "/api/v1/estop", {}, &Impl::post_estop},
      {"POST", "/api/v1/reset", {}, &Impl::post_reset},
      {"POST", "/api/v1/home", {}, &Impl::post_home},
      {"POST", "/api/v1/move", {}, &Impl::post_move},
      {"POST", "/api/v1/capture", {"format"}, &Impl::post_capture},
      {"POST", "/api/v1/calibrate", {}, &Impl::post_calibrate},
  };
  return kRoutes;
}

std::vector<std::pair<std::string, std::string>> ApiServer::route_table() {
  std::vector<std::pair<std::string, std::string>> out;
  for (const Impl::Route& r : Impl::routes())
    out.emplace_back(std::string(r.method), std::string(r.pattern));
  return out;
}

ApiServer::Impl::Access ApiServer::Impl::access(const httplib::Request& req,
                                                std::string* why) const {
  const std::string header = req.get_header_value("Authorization");
  if (header.empty()) {
    *why = "missing Authorization header (Bearer token)";
    return Access::kNone;
  }
  constexpr std::string_view kScheme = "bearer ";
  if (header.size() < kScheme.size() ||
      !std::equal(kScheme.begin(), kScheme.end(), header.begin(), [](char a, char b) {
        return a == std::tolower(static_cast<unsigned char>(b));
      })) {
    *why = "Authorization is not a Bearer token";
    return Access::kNone;
  }
  std::string_view given = std::string_view(header).substr(kScheme.size());
  while (!given.empty() && given.front() == ' ')
    given.remove_prefix(1);
  while (!given.empty() && given.back() == ' ')
    given.remove_suffix(1);
  // Both compared, whichever matches, so that the time taken says nothing of which it was.
  const bool is_control = token_matches(options.token, given);
  const bool is_read = token_matches(options.read_token, given);
  if (is_control) return Access::kControl;
  if (is_read) return Access::kRead;
  *why = "wrong token";
  return Access::kNone;
}

namespace {

// The host part of a Host header: "[::1]:8470" → "::1", "lab:8470" → "lab", lower case.
std::string host_of(std::string_view header) {
  std::string_view host = header;
  if (!host.empty() && host.front() == '[') {
    const auto close = host.find(']');
    host = close == std::string_view::npos ? host.substr(1) : host.substr(1, close - 1);
  } else if (const auto colon = host.rfind(':'); colon != std::string_view::npos) {
    host = host.substr(0, colon);
  }
  std::string out(host);
  for (char& c : out)
    c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

}  // namespace

bool ApiServer::Impl::host_allowed(const httplib::Request& req, std::string* why) const {
  if (!req.has_header("Host")) {
    *why = "no Host header";
    return false;
  }
  const std::string host = host_of(req.get_header_value("Host"));
  const auto named = [&](std::string_view name) {
    return host == host_of(name.find(':') != std::string_view::npos && name.front() != '['
                               ? "[" + std::string(name) + "]"
                               : std::string(name));
  };
  if (named("localhost") || named("127.0.0.1") || named("::1") || named(options.listen))
    return true;
  for (const std::string& name : options.host_names)
    if (named(name)) return true;
  *why = fmt::format("Host \"{}\" is not a name of this server", logfmt_value(host));
  return false;
}

bool ApiServer::Impl::admitted(const httplib::Request& req, httplib::Response& res,
                               const Route& route, const httplib::ContentReader* reader,
                               bool* read_only) const {
  std::string why;
  if (!host_allowed(req, &why)) {
    discard_body(req, res, reader);
    spdlog::warn("event=misdirected method={} path={} remote={} reason={}", req.method,
                 logfmt_value(req.path), logfmt_value(req.remote_addr), logfmt_value(why));
    send_error(res, 421, "misdirected_request",
               fmt::format("{}; goniod answers to localhost, its listen address and the names "
                           "of [daemon] host_names",
                           why));
    return false;
  }
  const Access granted = access(req, &why);
  if (granted == Access::kNone) {
    discard_body(req, res, reader);
    spdlog::warn("event=unauthorized method={} path={} remote={} reason={}", req.method,
                 logfmt_value(req.path), logfmt_value(req.remote_addr), logfmt_value(why));
    res.set_header("WWW-Authenticate", "Bearer realm=\"goniod\"");
    send_error(res, 401, "unauthorized",
               fmt::format("{} {}: {}; requests need \"Authorization: Bearer <token>\" with the "
                           "read token (<state_dir>/read-token) or, to change anything, the "
                           "control token (<state_dir>/token)",
                           req.method, logfmt_value(req.path), why));
    return false;
  }
  if (route.method == "POST" && granted != Access::kControl) {
    discard_body(req, res, reader);
    spdlog::warn("event=forbidden method={} path={} remote={} reason=\"read token\"", req.method,
                 logfmt_value(req.path), logfmt_value(req.remote_addr));
    send_error(res, 403, "forbidden",
               fmt::format("{} {}: the read token may only read; this needs the control token "
                           "(<state_dir>/token)",
                           req.method, logfmt_value(req.path)));
    return false;
  }
  *read_only = granted == Access::kRead;
  return true;
}

void ApiServer::Impl::dispatch(const httplib::Request& req, httplib::Response& res,
                               const httplib::ContentReader* reader) {
  const std::string method = req.method == "HEAD" ? "GET" : req.method;
  std::vector<std::string> params;
  const Route* route = nullptr;
  std::string allow;
  for (const Route& r : routes()) {
    if (!match(r.pattern, req.path, &params)) continue;
    if (r.method == method) {
      route = &r;
      break;
    }
    allow += (allow.empty() ? "" : ", ") + std::string(r.method);
  }
  const std::size_t limit = options.max_request_bytes;
  if (route == nullptr) {
    discard_body(req, res, reader);
    if (allow.empty()) {
      send_error(res, 404, "not_found",
                 fmt::format("no such route: {} {}", req.method, logfmt_value(req.path)));
    } else {
      if (allow.find("GET") != std::string::npos) allow += ", HEAD";
      res.set_header("Allow", allow);
      send_error(res, 405, "method_not_allowed",
                 fmt::format("{} {}: method not allowed (allowed: {})", req.method,
                             logfmt_value(req.path), allow));
    }
    return;
  }

  bool read_only = false;
  if (!admitted(req, res, *route, reader, &read_only)) return;

  Call call{req, res, std::move(params), {}, {}, read_only};
  auto query = parse_query(req.target);
  if (!query) {
    discard_body(req, res, reader);
    return send_error(res, query.error());
  }
  call.query = std::move(*query);
  for (std::size_t i = 0; i < call.query.size(); ++i) {
    const std::string& key = call.query[i].first;
    std::string known;
    for (std::string_view k : route->query)
      known += (known.empty() ? "" : ", ") + std::string(k);
    const bool ok = std::find(route->query.begin(), route->query.end(), key) != route->query.end();
    const bool repeated = std::any_of(call.query.begin(), call.query.begin() + static_cast<long>(i),
                                      [&](const auto& kv) { return kv.first == key; });
    if (!ok || repeated) {
      discard_body(req, res, reader);
      return send_error(res, 400, "invalid_argument",
                        repeated ? fmt::format("query.{}: given more than once", logfmt_value(key))
                                 : fmt::format("query.{}: unknown parameter (known: {})",
                                               logfmt_value(key), known.empty() ? "none" : known));
    }
  }

  if (route->method == "POST") {
    if (req.is_multipart_form_data()) {
      discard_body(req, res, reader);
      return send_error(res, 400, "invalid_argument",
                        "body: multipart/form-data is not accepted; bodies are JSON "
                        "(application/json)");
    }
    if (reader != nullptr && has_body(req)) {
      // Over the limit, the rest is read and dropped (up to kDrainBytes), so that the client,
      // still sending, gets to read the 413 instead of a reset connection.
      bool too_large = false;
      std::size_t dropped = 0;
      const bool read = (*reader)([&](const char* data, std::size_t n) {
        if (!too_large && call.body.size() + n <= limit) {
          call.body.append(data, n);
          return true;
        }
        too_large = true;
        call.body.clear();
        return (dropped += n) <= kDrainBytes;
      });
      if (too_large || res.status == 413) {
        if (!read) res.set_header("Connection", "close");
        return send_error(
            res, 413, "too_large",
            fmt::format("body: over the limit of {} bytes (daemon.max_request_bytes)", limit));
      }
      if (!read)
        return send_error(res, 400, "invalid_argument", "body: could not be read (cut short?)");
      res.status = -1;
    }
  }
  (this->*(route->handler))(call);
}

namespace {

// httplib's own refusals (a malformed request line or header, a URI over its limit, a method
// it does not route) get the API's error body too; handlers' errors have theirs.
httplib::Server::HandlerResponse refusal_as_api_error(const httplib::Request& req,
                                                      httplib::Response& res) {
  if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
  std::string message;
  if (res.status == 413) {
    message = "body: over the size limit (daemon.max_request_bytes)";
  } else if (res.status == 414) {
    message = "the request target is too long";
  } else if (res.status == 400 && !req.method.empty() && req.method != "GET" &&
             req.method != "HEAD" && req.method != "POST") {
    res.status = 405;
    message = fmt::format("{}: method not allowed", req.method);
  } else {
    message = fmt::format("malformed request (HTTP status {})", res.status);
  }
  send_error(res, res.status, default_code_of(res.status), message);
  return httplib::Server::HandlerResponse::Handled;
}

void exception_as_api_error(const httplib::Request& req, httplib::Response& res,
                            std::exception_ptr ep) {
  std::string what = "unknown exception";
  try {
    if (ep) std::rethrow_exception(ep);
  } catch (const std::exception& e) {
    what = e.what();
  } catch (...) {
  }
  spdlog::error("event=exception method={} path={} what={}", logfmt_value(req.method),
                logfmt_value(req.path), logfmt_value(what));
  res.headers.clear();
  send_error(res, 500, "internal",
             fmt::format("{} {}: internal error (a bug of goniod, which carries on): {}",
                         req.method, req.path, what));
}

}  // namespace

// ---- start and stop --------------------------------------------------------------------

Result<void> ApiServer::Impl::start() {
  std::lock_guard lock(lifecycle);
  if (started) return make_error(ErrorCode::kNotReady, "server: already started");
  GONIO_TRY(options.validate());
  configure_transport();
  install_handlers();
  GONIO_TRY(bind());
  thread = std::thread([this] { http.listen_after_bind(); });
  // httplib's stop() does nothing until its accept loop runs (is_running()): wait for it, so
  // that a stop() right after start() is never lost.
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  while (!http.is_running() && Clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  started = true;
  return {};
}

// Threads, limits, timeouts and socket options.
void ApiServer::Impl::configure_transport() {
  const int threads = options.threads;
  http.new_task_queue = [threads] {
    return new httplib::ThreadPool(static_cast<std::size_t>(threads));
  };
  http.set_payload_max_length(options.max_request_bytes);
  http.set_read_timeout(options.read_timeout);
  http.set_keep_alive_timeout(5);
  // SO_REUSEADDR only: a restarted daemon may bind while old connections linger in
  // TIME_WAIT. httplib's default adds SO_REUSEPORT, which would let a second daemon share
  // the port and the kernel split the clients between the two.
  http.set_socket_options([](socket_t sock) {
    int yes = 1;
    ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  // httplib writes a response's head and body separately: without TCP_NODELAY, Nagle's
  // algorithm holds the body until the client's delayed ACK (40 ms on Linux).
  http.set_tcp_nodelay(true);
}

// The request log, httplib's own refusals and exceptions in the API's error body, and every
// method and path to dispatch().
void ApiServer::Impl::install_handlers() {
  http.set_pre_routing_handler([](const httplib::Request&, httplib::Response&) {
    t_request_start = Clock::now();
    return httplib::Server::HandlerResponse::Unhandled;
  });
  http.set_logger([](const httplib::Request& req, const httplib::Response& res) {
    std::string ms = "-";
    if (t_request_start != Clock::time_point{})
      ms = fmt::format(
          "{:.1f}",
          std::chrono::duration<double, std::milli>(Clock::now() - t_request_start).count());
    t_request_start = {};
    spdlog::info("event=request method={} path={} status={} ms={} remote={}", logfmt_value(req.method),
                 logfmt_value(req.path), res.status, ms, logfmt_value(req.remote_addr));
  });
  http.set_error_handler(httplib::Server::HandlerWithResponse(&refusal_as_api_error));
  http.set_exception_handler(&exception_as_api_error);
  const auto without_body = [this](const httplib::Request& req, httplib::Response& res) {
    dispatch(req, res, nullptr);
  };
  const auto with_body = [this](const httplib::Request& req, httplib::Response& res,
                                const httplib::ContentReader& reader) {
    dispatch(req, res, &reader);
  };
  http.Get(".*", without_body);
  http.Options(".*", without_body);
  http.Post(".*", with_body);
  http.Put(".*", with_body);
  http.Patch(".*", with_body);
  http.Delete(".*", with_body);
}

Result<void> ApiServer::Impl::bind() {
  errno = 0;
  if (options.port == 0) {
    bound_port = http.bind_to_any_port(options.listen);
  } else {
    bound_port = http.bind_to_port(options.listen, options.port) ? options.port : -1;
  }
  if (bound_port > 0) return {};
  const int err = errno;
  return make_error(ErrorCode::kIo, "server: cannot listen on {}: {}",
                    endpoint_url(options.listen, options.port),
                    err != 0 ? std::strerror(err) : "bind failed");
}

void ApiServer::Impl::stop() {
  std::lock_guard lock(lifecycle);
  if (!started || stopped) return;
  stopped = true;
  // Event streams see the flag within a poll and end with their final chunk; then the
  // listener stops and httplib's pool finishes the requests it is handling.
  stopping = true;
  {
    std::lock_guard fits(fit_mutex);  // fits waiting for their turn leave
  }
  fit_done.notify_all();
  const auto deadline = Clock::now() + std::chrono::seconds(5);
  while (streams.load() > 0 && Clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  http.stop();
  if (thread.joinable()) thread.join();
}

// ---- ApiServer -------------------------------------------------------------------------

ApiServer::ApiServer(engine::Control& control, ServerOptions options)
    : impl_(std::make_unique<Impl>(control, std::move(options))) {}

ApiServer::~ApiServer() {
  stop();
}

Result<void> ApiServer::start() {
  return impl_->start();
}
int ApiServer::port() const {
  return impl_->bound_port;
}
std::string ApiServer::url() const {
  return endpoint_url(impl_->options.listen, impl_->bound_port);
}
void ApiServer::stop() {
  impl_->stop();
}

}  // namespace gonio::api
