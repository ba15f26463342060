// api::Client: discovery of the daemon and its token, the typed calls of docs/api.md, the
// mapping of answers and transport failures to ApiError (client.h).
#include "gonio/api/client.h"
#include "client_errors.h"

#include <fmt/format.h>
#include <httplib.h>

#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>
#include <utility>

#include "gonio/common/text.h"

namespace gonio::api {

using detail::fail;

namespace {

using nlohmann::json;

constexpr std::string_view kRunning = "is it running? see `systemctl status goniod`";
constexpr std::size_t kTokenDigits = 64;
constexpr std::size_t kErrorBodyKept = 64 * 1024;

ApiError api_error(ErrorCode code, std::string message, int http_status = 0,
                   std::string api_code = "") {
  ApiError e;
  e.code = code;
  e.message = std::move(message);
  e.http_status = http_status;
  e.api_code = std::move(api_code);
  return e;
}



// The whole of a small file, or why it cannot be read.
Result<std::string> slurp(const std::string& path, ErrorCode code, std::string_view hint) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const int err = errno;
    return make_error(code, "cannot read {}: {}{}", path, std::strerror(err), hint);
  }
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

double seconds(std::chrono::milliseconds d) {
  return static_cast<double>(d.count()) / 1000.0;
}

std::string first_line(std::string_view text, std::size_t max) {
  const auto end = text.find_first_of("\r\n");
  std::string line(text.substr(0, std::min(end, max)));
  if (line.size() < text.size() && end > max) line += "…";
  return line;
}

// RFC 3986 unreserved characters stay, everything else is percent-encoded.
std::string query_escape(std::string_view s) {
  std::string out;
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (std::isalnum(c) || c == '-' || c == '.' || c == '_' || c == '~')
      out.push_back(ch);
    else
      out += fmt::format("%{:02X}", c);
  }
  return out;
}

ErrorCode code_for_status(int status) {
  switch (status) {
    case 400:
    case 404:
    case 405:
    case 413:
      return ErrorCode::kInvalidArgument;
    case 401:
    case 403:
      return ErrorCode::kRefused;
    case 409:
      return ErrorCode::kNotReady;
    case 503:
      return ErrorCode::kTimeout;
    default:
      return status >= 500 ? ErrorCode::kInternal : ErrorCode::kRefused;
  }
}

ApiError transport_error(httplib::Error error, const std::string& url, std::string_view request,
                         const ClientOptions& options, std::chrono::milliseconds read_timeout) {
  switch (error) {
    case httplib::Error::Connection:
      return api_error(ErrorCode::kIo,
                       fmt::format("goniod at {}: connection refused ({})", url, kRunning));
    case httplib::Error::ConnectionTimeout:
      return api_error(ErrorCode::kTimeout,
                       fmt::format("goniod at {}: no connection within {:g} s ({})", url,
                                   seconds(options.connect_timeout), kRunning));
    case httplib::Error::Read:
      return api_error(ErrorCode::kTimeout,
                       fmt::format("goniod at {}: {}: no answer within {:g} s, or the "
                                   "connection was cut",
                                   url, request, seconds(read_timeout)));
    case httplib::Error::Write:
      return api_error(ErrorCode::kIo, fmt::format("goniod at {}: {}: the connection was cut "
                                                   "while sending the request",
                                                   url, request));
    case httplib::Error::SSLServerVerification:
      return api_error(
          ErrorCode::kIo,
          fmt::format("goniod at {}: the server's TLS certificate is not one this "
                      "host trusts{} (give the lab's CA with --ca-cert FILE)",
                      url,
                      options.ca_cert_file.empty() ? std::string()
                                                   : " nor signed by " + options.ca_cert_file));
    case httplib::Error::SSLConnection:
      return api_error(
          ErrorCode::kIo,
          fmt::format("goniod at {}: {}: the TLS handshake failed (is it https?)", url, request));
    default:
      return api_error(ErrorCode::kIo, fmt::format("goniod at {}: {}: {}", url, request,
                                                   httplib::to_string(error)));
  }
}

}  // namespace

std::string_view to_string(ExportFormat format) {
  switch (format) {
    case ExportFormat::kCsv:
      return "csv";
    case ExportFormat::kFit:
      return "fit";
    case ExportFormat::kMerl:
      return "merl";
  }
  return "?";
}

std::string state_dir_of(const ClientOptions& options) {
  if (!options.state_dir.empty()) return options.state_dir;
  const char* env = std::getenv(std::string(kStateDirVariable).c_str());
  if (env != nullptr && *env != '\0') return env;
  return std::string(kDefaultStateDir);
}

Result<std::string> parse_base_url(std::string_view text, std::string_view where) {
  const std::string given(text);
  // http:// (goniod itself, on loopback) or https:// (a TLS proxy in front of it).
  const std::string_view scheme = text.substr(0, 8) == "https://" ? "https://" : "http://";
  if (text.substr(0, scheme.size()) != scheme)
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: \"{}\": not an address of the form http://HOST:PORT or "
                      "https://HOST[:PORT]",
                      where, given);
  std::string_view rest = text.substr(scheme.size());
  if (!rest.empty() && rest.back() == '/') rest.remove_suffix(1);
  if (rest.find_first_of("/?#@ \t\r\n") != std::string_view::npos)
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: \"{}\": only http://HOST:PORT, without a path", where, given);
  std::string_view host = rest, port;
  bool has_port = false;
  if (!rest.empty() && rest.front() == '[') {  // [IPv6]
    const auto close = rest.find(']');
    if (close == std::string_view::npos || close == 1)
      return make_error(ErrorCode::kInvalidArgument, "{}: \"{}\": a malformed [IPv6] host", where,
                        given);
    host = rest.substr(0, close + 1);
    const std::string_view after = rest.substr(close + 1);
    if (!after.empty()) {
      if (after.front() != ':')
        return make_error(ErrorCode::kInvalidArgument,
                          "{}: \"{}\": only http://HOST:PORT, without a path", where, given);
      port = after.substr(1);
      has_port = true;
    }
  } else if (const auto colon = rest.find(':'); colon != std::string_view::npos) {
    host = rest.substr(0, colon);
    port = rest.substr(colon + 1);
    has_port = true;
  }
  if (host.empty() || (host.front() != '[' && host.find_first_of("[]") != std::string_view::npos))
    return make_error(ErrorCode::kInvalidArgument, "{}: \"{}\": no host", where, given);
  if (has_port) {
    bool digits = !port.empty() && port.size() <= 5;
    for (const char c : port)
      digits = digits && c >= '0' && c <= '9';
    const long number = digits ? std::stol(std::string(port)) : 0;
    if (number < 1 || number > 65535)
      return make_error(ErrorCode::kInvalidArgument,
                        "{}: \"{}\": port \"{}\" must be a number in [1, 65535]", where, given,
                        std::string(port));
  }
  return std::string(scheme) + std::string(rest);
}

Result<std::string> read_endpoint(const std::string& state_dir) {
  const std::string path = state_dir + "/endpoint";
  auto text = slurp(path, ErrorCode::kIo,
                    " (is goniod running? see `systemctl status goniod`; or give --url, or "
                    "--state-dir for another daemon)");
  if (!text) return make_error(std::move(text).error());
  const std::string line(trim(first_line(*text, 4096)));
  if (line.empty())
    return make_error(ErrorCode::kIo,
                      "{}: empty (goniod writes its address there once it "
                      "listens)",
                      path);
  auto url = parse_base_url(line, path);
  if (!url) return make_error(ErrorCode::kIo, "{}", url.error().message);
  return url;
}

Result<std::string> read_client_token(const std::string& path, bool read_token) {
  auto text =
      slurp(path, ErrorCode::kRefused,
            read_token ? " (the read token lets its readers watch: goniod's user, and the group "
                         "its owner opens it to with chmod 640 and chgrp)"
                       : " (only who can read the token may drive the instrument, and goniod "
                         "keeps it readable by its own user alone (mode 0600): run gonioctl as "
                         "that user, e.g. `sudo -u goniod gonioctl ...`, or give --token-file)");
  if (!text) return make_error(std::move(text).error());
  const std::string token(trim(*text));
  if (token.size() != kTokenDigits)
    return make_error(ErrorCode::kRefused,
                      "{}: not a token: expected {} hexadecimal digits, found {} characters", path,
                      kTokenDigits, token.size());
  for (std::size_t i = 0; i < token.size(); ++i) {
    if (!std::isxdigit(static_cast<unsigned char>(token[i])))
      return make_error(ErrorCode::kRefused,
                        "{}: not a token: character {} is not a hexadecimal digit", path, i + 1);
  }
  return token;
}

ApiError error_from_answer(int http_status, std::string_view body, std::string_view request,
                           std::string_view url) {
  const json parsed = json::parse(body, nullptr, /*allow_exceptions=*/false);
  if (parsed.is_object() && parsed.contains("error") && parsed["error"].is_object()) {
    const json& e = parsed["error"];
    if (e.contains("message") && e["message"].is_string()) {
      const std::string code =
          e.contains("code") && e["code"].is_string() ? e["code"].get<std::string>() : "";
      return api_error(code_for_status(http_status), e["message"].get<std::string>(), http_status,
                       code);
    }
  }
  std::string message = fmt::format("goniod at {}: {} answered HTTP {} without an error object",
                                    url, request, http_status);
  const std::string start = first_line(trim(body), 200);
  if (!start.empty()) message += ": " + start;
  return api_error(code_for_status(http_status), std::move(message), http_status);
}

Client::Client(ClientOptions options) : options_(std::move(options)) {}

ApiResult<std::string> Client::url() const {
  if (!options_.url.empty()) {
    auto url = parse_base_url(options_.url, "--url");
    if (!url) return fail(std::move(url).error());
    return *url;
  }
  auto url = read_endpoint(state_dir_of(options_));
  if (!url) return fail(std::move(url).error());
  return *url;
}

ApiResult<std::string> Client::token(bool control) const {
  if (!options_.token_file.empty()) {
    auto token = read_client_token(options_.token_file);
    if (!token) return fail(std::move(token).error());
    return *token;
  }
  // A call that changes something needs the control token; one that reads takes the read
  // token (the least that will do, as it crosses a proxy), else the control token.
  const std::string dir = state_dir_of(options_);
  if (control) {
    auto token = read_client_token(dir + "/token");
    if (!token) return fail(std::move(token).error());
    return *token;
  }
  auto read = read_client_token(dir + "/read-token", true);
  if (read) return *read;
  auto token = read_client_token(dir + "/token");
  if (!token)
    return fail(Error{read.error().code,
                      fmt::format("{}; and {}", read.error().message, token.error().message)});
  return *token;
}

ApiResult<Client::Reply> Client::send(const std::string& method, const std::string& path,
                                      const std::optional<std::string>& body, bool long_call) {
  auto base = url();
  if (!base) return fail(std::move(base).error());
  const std::string request = method + " " + path;
  const auto read_timeout = long_call ? options_.long_read_timeout : options_.read_timeout;
  httplib::Client http(*base);
  if (!options_.ca_cert_file.empty()) http.set_ca_cert_path(options_.ca_cert_file);
  http.set_connection_timeout(options_.connect_timeout);
  http.set_read_timeout(read_timeout);
  // httplib writes the headers and the body separately: without this a POST with a body waits
  // for the server's delayed ACK (Nagle), about 40 ms.
  http.set_tcp_nodelay(true);
  http.set_write_timeout(options_.read_timeout);
  httplib::Headers headers = {{"Accept", "application/json"}};
  // A call that changes something needs the control token before it is sent; a reading call
  // without a readable token is sent without one, so that a daemon that is down says so, and
  // the daemon's 401 then says what the token's file did.
  auto token = this->token(method == "POST");
  if (!token && method == "POST") return fail(std::move(token).error());
  if (token) http.set_bearer_token_auth(*token);
  httplib::Result result = method != "POST" ? http.Get(path, headers)
                           : body           ? http.Post(path, headers, *body, "application/json")
                                            : http.Post(path, headers);
  if (!result) return fail(transport_error(result.error(), *base, request, options_, read_timeout));
  if (result->status >= 400) {
    ApiError e = error_from_answer(result->status, result->body, request, *base);
    if (result->status == 401 && !token) e.message += " (" + token.error().message + ")";
    return fail(std::move(e));
  }
  return Reply{result->status, result->get_header_value("Content-Type"), result->body};
}

ApiResult<json> Client::get_json(const std::string& path, bool long_call) {
  auto reply = send("GET", path, std::nullopt, long_call);
  if (!reply) return fail(std::move(reply).error());
  if (reply->body.empty()) return json();
  json parsed = json::parse(reply->body, nullptr, false);
  if (parsed.is_discarded())
    return fail(api_error(ErrorCode::kProtocol,
                          fmt::format("GET {}: the daemon's answer is not JSON: {}", path,
                                      first_line(reply->body, 200)),
                          reply->status));
  return parsed;
}

ApiResult<json> Client::post_json(const std::string& path, const std::optional<json>& body,
                                  bool long_call) {
  std::optional<std::string> text;
  if (body) {
    try {
      text = body->dump();
    } catch (const json::exception& e) {  // a string that is not UTF-8: JSON cannot carry it
      return fail(api_error(
          ErrorCode::kInvalidArgument,
          fmt::format("POST {}: the request holds text that is not UTF-8 ({})", path, e.what())));
    }
  }
  auto reply = send("POST", path, text, long_call);
  if (!reply) return fail(std::move(reply).error());
  if (reply->body.empty()) return json();
  json parsed = json::parse(reply->body, nullptr, false);
  if (parsed.is_discarded())
    return fail(api_error(ErrorCode::kProtocol,
                          fmt::format("POST {}: the daemon's answer is not JSON: {}", path,
                                      first_line(reply->body, 200)),
                          reply->status));
  return parsed;
}

ApiResult<json> Client::status() {
  return get_json("/api/v1/status");
}
ApiResult<json> Client::devices() {
  return get_json("/api/v1/devices");
}
ApiResult<json> Client::runs() {
  return get_json("/api/v1/runs");
}

ApiResult<json> Client::run(std::int64_t id, bool with_targets) {
  return get_json(fmt::format("/api/v1/runs/{}{}", id, with_targets ? "?targets=1" : ""));
}

ApiResult<json> Client::submit(const SubmitRequest& request) {
  json body = {{"plan", request.plan},
               {"plan_name", request.plan_name},
               {"allow_uncalibrated", request.allow_uncalibrated}};
  if (!request.files.empty()) body["files"] = request.files;
  return post_json("/api/v1/runs", body);
}

ApiResult<std::string> Client::export_run(std::int64_t id, const ExportRequest& request) {
  std::string path = fmt::format("/api/v1/runs/{}/export?format={}", id, to_string(request.format));
  if (!request.model.empty()) path += "&model=" + query_escape(request.model);
  if (request.rejected) path += "&rejected=1";
  auto reply = send("GET", path, std::nullopt, /*long_call=*/true);
  if (!reply) return fail(std::move(reply).error());
  return std::move(reply->body);
}

ApiResult<json> Client::fit(std::int64_t id, const std::string& model, const std::string& loss) {
  json body = {{"model", model}};
  if (!loss.empty()) body["loss"] = loss;
  return post_json(fmt::format("/api/v1/runs/{}/fit", id), body, /*long_call=*/true);
}

ApiResult<json> Client::abort_run(std::int64_t id) {
  return post_json(fmt::format("/api/v1/runs/{}/abort", id), std::nullopt);
}

ApiResult<json> Client::pause(PauseMode mode) {
  return post_json("/api/v1/pause", json{{"mode", mode == PauseMode::kNow ? "now" : "boundary"}});
}
ApiResult<json> Client::resume() {
  return post_json("/api/v1/resume", std::nullopt);
}
ApiResult<json> Client::abort() {
  return post_json("/api/v1/abort", std::nullopt);
}
ApiResult<json> Client::estop() {
  return post_json("/api/v1/estop", std::nullopt);
}
ApiResult<json> Client::reset() {
  return post_json("/api/v1/reset", std::nullopt);
}
ApiResult<json> Client::home() {
  return post_json("/api/v1/home", std::nullopt);
}

ApiResult<json> Client::continue_request(const std::string& request_id) {
  return post_json("/api/v1/continue", json{{"request", request_id}});
}

ApiResult<json> Client::calibrate(const std::string& instrument_name, const json& white_standard) {
  json body = json::object();
  if (!instrument_name.empty()) body["instrument_name"] = instrument_name;
  if (!white_standard.is_null()) body["white_standard"] = white_standard;
  if (body.empty()) return post_json("/api/v1/calibrate", std::nullopt);
  return post_json("/api/v1/calibrate", body);
}

ApiResult<json> Client::move(const kinematics::DirectionPair& pair) {
  return post_json("/api/v1/move",
                   json{{"theta_i", pair.in.theta_deg},
                        {"phi_i", pair.in.phi_deg},
                        {"theta_o", pair.out.theta_deg},
                        {"phi_o", pair.out.phi_deg}},
                   /*long_call=*/true);
}

ApiResult<json> Client::move(const kinematics::Joints& joints) {
  return post_json("/api/v1/move",
                   json{{"joints",
                         {{"light", joints.light_deg},
                          {"detector", joints.detector_deg},
                          {"tilt", joints.tilt_deg},
                          {"azimuth", joints.azimuth_deg}}}},
                   /*long_call=*/true);
}

namespace {
json capture_body(const CaptureRequest& request) {
  json body = {{"dark", request.dark}};
  if (request.exposure_us) body["exposure_us"] = *request.exposure_us;
  return body;
}
}  // namespace

ApiResult<json> Client::capture(const CaptureRequest& request) {
  return post_json("/api/v1/capture", capture_body(request), /*long_call=*/true);
}

ApiResult<std::string> Client::capture_png(const CaptureRequest& request) {
  const std::string path = "/api/v1/capture?format=png";
  auto reply = send("POST", path, capture_body(request).dump(), /*long_call=*/true);
  if (!reply) return fail(std::move(reply).error());
  if (reply->content_type.rfind("image/png", 0) != 0)
    return fail(
        api_error(ErrorCode::kProtocol,
                  fmt::format("POST {}: the daemon answered {} ({}), not image/png", path,
                              reply->content_type.empty() ? "no content type" : reply->content_type,
                              first_line(reply->body, 120)),
                  reply->status));
  return std::move(reply->body);
}

ApiResult<void> Client::follow_events(const EventStreamOptions& options,
                                      const EventHandler& on_event, const TickHandler& on_tick) {
  using Clock = std::chrono::steady_clock;
  bool stop = false;
  SseParser parser([&](const SseEvent& e) { return on_event(e) || (stop = true, false); });
  std::optional<Clock::time_point> failing_since;
  for (;;) {
    ApiError failure;
    auto base = url();
    if (!base) {
      failure = std::move(base).error();
    } else {
      std::string path = "/api/v1/events";
      httplib::Headers headers = {{"Accept", "text/event-stream"}, {"Cache-Control", "no-cache"}};
      if (!parser.last_event_id().empty())
        headers.emplace("Last-Event-ID", parser.last_event_id());
      else if (options.since)
        path += fmt::format("?since={}", *options.since);
      const std::string request = "GET " + path;
      auto token = this->token(false);
      httplib::Client http(*base);
      if (!options_.ca_cert_file.empty()) http.set_ca_cert_path(options_.ca_cert_file);
      http.set_connection_timeout(options_.connect_timeout);
      http.set_read_timeout(options.read_timeout);
      if (token) http.set_bearer_token_auth(*token);
      int status = 0;
      std::string content_type, error_body;
      bool overflow = false;
      parser.restart();
      auto result = http.Get(
          path, headers,
          [&](const httplib::Response& response) {
            status = response.status;
            content_type = response.get_header_value("Content-Type");
            if (status != 200 || content_type.rfind("text/event-stream", 0) != 0) return true;
            failing_since.reset();
            if (on_tick && !on_tick(StreamTick::kConnected)) return stop = true, false;
            return true;
          },
          [&](const char* data, std::size_t size) {
            if (status != 200 || content_type.rfind("text/event-stream", 0) != 0) {
              if (error_body.size() < kErrorBodyKept) error_body.append(data, size);
              return true;
            }
            switch (parser.feed(std::string_view(data, size))) {
              case SseParser::Feed::kStopped:
                return false;
              case SseParser::Feed::kOverflow:
                overflow = true;
                return false;
              case SseParser::Feed::kMore:
                break;
            }
            if (on_tick && !on_tick(StreamTick::kData)) return stop = true, false;
            return true;
          });
      if (stop) return {};
      if (overflow)
        return fail(api_error(ErrorCode::kProtocol,
                              fmt::format("goniod at {}: {}: a line or an event of over 16 MiB: "
                                          "not an event stream",
                                          *base, request),
                              status));
      if (status >= 400) {
        ApiError e = error_from_answer(status, error_body, request, *base);
        if (status == 401 && !token) e.message += " (" + token.error().message + ")";
        return fail(std::move(e));
      }
      if (status != 0 && (status != 200 || content_type.rfind("text/event-stream", 0) != 0))
        return fail(api_error(
            ErrorCode::kProtocol,
            fmt::format("goniod at {}: {}: HTTP {} with {}, not an event stream", *base, request,
                        status, content_type.empty() ? "no content type" : content_type),
            status));
      if (status == 0)
        failure = transport_error(result.error(), *base, request, options_, options.read_timeout);
      else
        failure = api_error(ErrorCode::kIo, fmt::format("goniod at {}: the event stream ended ({})",
                                                        *base, kRunning));
    }
    const auto now = Clock::now();
    if (!failing_since) failing_since = now;
    if (now - *failing_since >= options.give_up_after) {
      failure.message += fmt::format(
          " (no connection for {:g} s)",
          seconds(std::chrono::duration_cast<std::chrono::milliseconds>(now - *failing_since)));
      failure.http_status = 0;
      return fail(std::move(failure));
    }
    if (on_tick && !on_tick(StreamTick::kDisconnected)) return {};
    std::this_thread::sleep_for(
        std::max(parser.retry().value_or(options.reconnect_delay), std::chrono::milliseconds(10)));
  }
}

}  // namespace gonio::api
