// api::Client: a client of goniod's HTTP API (docs/api.md), the one gonioctl is built on and
// any C++ program can use.
//
// Where the daemon is, and the token that lets a client drive it:
//   - the address: ClientOptions::url when given (http://HOST:PORT, or https://HOST[:PORT]
//     for a TLS proxy in front of goniod, its certificate checked against the system's CAs
//     and ClientOptions::ca_cert_file), else the one line `http://HOST:PORT` that goniod
//     writes to <state dir>/endpoint once it listens (read anew for every request, so a
//     daemon restarted on another port is found);
//   - the token (sent with every request, as `Authorization: Bearer …`): the file
//     ClientOptions::token_file when given, else for a call that changes something
//     <state dir>/token (the control token), for one that only reads <state dir>/read-token
//     (or the control token when the read token cannot be read); 64 hexadecimal digits;
//   - the state dir: ClientOptions::state_dir, else $GONIOD_STATE_DIR, else /var/lib/goniod.
//
// Every call returns the daemon's answer or an ApiError. An answer of the daemon that is an
// error (4xx/5xx with {"error": {"code", "message"}}) keeps the daemon's message, its code
// and the HTTP status; when no answer came (nothing listening, no endpoint file, a time-out,
// the connection cut) http_status is 0 and the code kIo, with a message that names the
// address, e.g. "goniod at http://127.0.0.1:8470: connection refused (is it running? see
// `systemctl status goniod`)".
//
// A Client holds no connection between calls and may be used from one thread at a time.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <tl/expected.hpp>

#include "gonio/api/client_sse.h"
#include "gonio/common/error.h"
#include "gonio/kinematics/direction.h"
#include "gonio/kinematics/geometry.h"

namespace gonio::api {

inline constexpr std::string_view kDefaultStateDir = "/var/lib/goniod";
inline constexpr std::string_view kStateDirVariable = "GONIOD_STATE_DIR";

struct ClientOptions {
  std::string url;         // "http://127.0.0.1:8470"; empty: <state dir>/endpoint
  std::string token_file;  // empty: <state dir>/token, or read-token for reading calls
  std::string ca_cert_file;  // https: the CA (or certificate) to trust besides the system's
  std::string state_dir;   // empty: $GONIOD_STATE_DIR, else /var/lib/goniod
  std::chrono::milliseconds connect_timeout{5000};
  // For the answer of a quick call (status, runs, pause, …) and of one that takes
  // instrument time (move, capture, fit, export: the daemon answers when it is done).
  std::chrono::milliseconds read_timeout{30'000};
  std::chrono::milliseconds long_read_timeout{600'000};
};

// The state dir the options mean (the rule above).
std::string state_dir_of(const ClientOptions& options);

// "http://HOST[:PORT]" (a trailing "/" allowed, no path), normalised without the slash;
// `where` names the text's origin in the error ("--url", "/var/lib/goniod/endpoint").
Result<std::string> parse_base_url(std::string_view text, std::string_view where);
// The address in <state_dir>/endpoint.
Result<std::string> read_endpoint(const std::string& state_dir);
// The token in `path` as the client reads it: 64 hexadecimal digits, surrounding white
// space ignored (the daemon's own, stricter reading is token.h's read_token); `read_token`:
// the read token's file, for the advice when it cannot be read.
Result<std::string> read_client_token(const std::string& path, bool read_token = false);

struct ApiError : Error {
  int http_status = 0;   // 0: no answer came
  std::string api_code;  // the daemon's error.code ("not_ready", …); empty without an answer
  bool answered() const { return http_status != 0; }
};
template <typename T = void>
using ApiResult = tl::expected<T, ApiError>;

// POST /api/v1/runs
struct SubmitRequest {
  std::string plan;                          // the plan file's text
  std::string plan_name;                     // its file name, for the daemon's messages
  std::map<std::string, std::string> files;  // files the plan names, by the name it uses
  bool allow_uncalibrated = false;
};

enum class PauseMode { kBoundary, kNow };
enum class ExportFormat { kCsv, kFit, kMerl };
std::string_view to_string(ExportFormat format);  // "csv", "fit", "merl"

struct ExportRequest {
  ExportFormat format = ExportFormat::kCsv;
  std::string model;      // fit and merl: a model name or "auto"; empty: not sent
  bool rejected = false;  // csv: with the rejected samples
};

// POST /api/v1/capture; unset fields are not sent (the daemon's defaults apply).
struct CaptureRequest {
  std::optional<double> exposure_us;
  bool dark = false;
};

// Following GET /api/v1/events.
struct EventStreamOptions {
  // The first connection asks for the events after this number (?since=); unset: only the
  // events from now on. Reconnections send Last-Event-ID, the last id seen.
  std::optional<std::uint64_t> since;
  // Wait this long before reconnecting (unless the daemon sent `retry:`); give up when no
  // connection succeeded for `give_up_after`.
  std::chrono::milliseconds reconnect_delay{1000};
  std::chrono::milliseconds give_up_after{120'000};
  // No byte for this long (goniod sends a keep-alive comment every 15 s): the connection
  // is taken for dead and made again.
  std::chrono::milliseconds read_timeout{45'000};
};

// Why the stream's tick handler is called: a new connection answered, bytes came (an
// event or a keep-alive), or the connection was lost (before the reconnection delay).
enum class StreamTick { kConnected, kData, kDisconnected };

class Client {
 public:
  explicit Client(ClientOptions options = {});

  const ClientOptions& options() const { return options_; }
  // The daemon's address as the options find it now.
  ApiResult<std::string> url() const;

  // docs/api.md, route by route.
  ApiResult<nlohmann::json> status();
  ApiResult<nlohmann::json> devices();
  ApiResult<nlohmann::json> submit(const SubmitRequest& request);
  ApiResult<nlohmann::json> runs();
  ApiResult<nlohmann::json> run(std::int64_t id, bool with_targets = false);
  // The exported bytes: a sample file (csv), the fit result JSON's text (fit), a MERL table.
  ApiResult<std::string> export_run(std::int64_t id, const ExportRequest& request);
  ApiResult<nlohmann::json> fit(std::int64_t id, const std::string& model,
                                const std::string& loss = "");
  ApiResult<nlohmann::json> abort_run(std::int64_t id);
  // Run control: each answers the daemon's new status.
  ApiResult<nlohmann::json> pause(PauseMode mode);
  ApiResult<nlohmann::json> resume();
  ApiResult<nlohmann::json> abort();
  ApiResult<nlohmann::json> continue_request(const std::string& request_id);
  ApiResult<nlohmann::json> estop();
  ApiResult<nlohmann::json> reset();
  ApiResult<nlohmann::json> home();
  // white_standard: body.white_standard of POST /calibrate (docs/api.md); null: none sent.
  ApiResult<nlohmann::json> calibrate(const std::string& instrument_name = "",
                                      const nlohmann::json& white_standard = nullptr);
  // {"joints": {…}} once there.
  ApiResult<nlohmann::json> move(const kinematics::DirectionPair& pair);
  ApiResult<nlohmann::json> move(const kinematics::Joints& joints);
  // The frame's figures, or the frame itself as a 16-bit PNG.
  ApiResult<nlohmann::json> capture(const CaptureRequest& request);
  ApiResult<std::string> capture_png(const CaptureRequest& request);

  // Any route: the answer's body as JSON (an empty body is null).
  ApiResult<nlohmann::json> get_json(const std::string& path, bool long_call = false);
  ApiResult<nlohmann::json> post_json(const std::string& path,
                                      const std::optional<nlohmann::json>& body,
                                      bool long_call = false);

  // Follows the event stream: every event to `on_event`, the ticks to `on_tick` (either
  // returns false to stop, and then this returns success). A lost connection is made again
  // with Last-Event-ID, so that nothing is missed that the daemon still keeps; when no
  // connection succeeds for options.give_up_after, the error says why (http_status 0). An
  // error answer of the daemon (a 4xx/5xx) ends it at once.
  using EventHandler = std::function<bool(const SseEvent&)>;
  using TickHandler = std::function<bool(StreamTick)>;
  ApiResult<void> follow_events(const EventStreamOptions& options, const EventHandler& on_event,
                                const TickHandler& on_tick = {});

 private:
  struct Reply {
    int status = 0;
    std::string content_type;
    std::string body;
  };
  ApiResult<Reply> send(const std::string& method, const std::string& path,
                        const std::optional<std::string>& body, bool long_call);
  // The token of a call that changes something (`control`), or only reads.
  ApiResult<std::string> token(bool control) const;

  ClientOptions options_;
};

// The ApiError of a daemon's error answer: its {"error": {"code", "message"}} when the body
// has one, else a message naming the request, the status and the start of the body.
ApiError error_from_answer(int http_status, std::string_view body, std::string_view request,
                           std::string_view url);

}  // namespace gonio::api
