// A stand-in for goniod in the client's tests (api::Client, gonioctl): a cpp-httplib server on
// 127.0.0.1, on a free port, that answers the routes a test scripts exactly as docs/api.md
// says, serves an event stream from a log the test publishes to, and records every request
// (method, path, query, Authorization, Last-Event-ID, body). It is not goniod: the end-to-end
// test against goniod and gonio-sim is a separate one.
//
// Also here: a state dir for it (endpoint + token files) and a runner of a program that
// keeps its stdout and stderr apart.
#pragma once

#include <sys/types.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "test_env.h"

namespace httplib {
class Server;
struct Request;
struct Response;
}  // namespace httplib

namespace gonio::testing {

struct RecordedRequest {
  std::string method;
  std::string path;                          // without the query
  std::map<std::string, std::string> query;  // decoded
  std::string authorization;                 // the header, "" when absent
  std::string last_event_id;                 // the header, "" when absent
  std::string content_type;
  std::string body;
};

class FakeDaemon {
 public:
  using Handler = std::function<void(const httplib::Request&, httplib::Response&)>;

  FakeDaemon();  // listening when it returns
  ~FakeDaemon();
  FakeDaemon(const FakeDaemon&) = delete;
  FakeDaemon& operator=(const FakeDaemon&) = delete;

  int port() const { return port_; }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }

  // A fixed answer to METHOD PATH (the path without its query).
  void answer(const std::string& method, const std::string& path, int status,
              const nlohmann::json& body);
  void answer_raw(const std::string& method, const std::string& path, int status, std::string body,
                  std::string content_type);
  // An error answer of docs/api.md: {"error": {"code", "message"}}.
  void answer_error(const std::string& method, const std::string& path, int status,
                    const std::string& code, const std::string& message);
  void handle(const std::string& method, const std::string& path, Handler handler);

  // The event stream (GET /api/v1/events): publishes an event (numbered from 1) to every
  // stream, as goniod would: `id: N`, `event: KIND`, `data: {"seq", "utc", "kind", "run",
  // "target", "message", "data"}`.
  std::uint64_t publish(const std::string& kind, const nlohmann::json& data,
                        std::optional<std::int64_t> run = {}, const std::string& message = "");
  // Raw bytes into every stream from now on (keep-alive comments, odd framing).
  void publish_raw(const std::string& bytes);
  // Called once for each stream that connects (1, 2, …), after the stream's answer has
  // started: the place to publish what that connection should see.
  void on_stream_connect(std::function<void(int connection)> hook);
  // A connection without Last-Event-ID or ?since gets the events kept so far (true) or only
  // those published after it connected (false, the default).
  void set_backlog_for_new_streams(bool backlog);
  // End each stream after it has sent this many events (0: never).
  void cut_streams_after(int events);
  int stream_connections() const;

  std::vector<RecordedRequest> requests() const;
  std::vector<RecordedRequest> requests_to(const std::string& method,
                                           const std::string& path) const;
  // The decoded queries of the requests to METHOD PATH, in the order they came.
  using Query = std::map<std::string, std::string>;
  std::vector<Query> queries_to(const std::string& method, const std::string& path) const;

  void stop();

 private:
  void dispatch(const httplib::Request& req, httplib::Response& res);
  void record(const httplib::Request& req);
  void serve_events(const httplib::Request& req, httplib::Response& res);

  std::unique_ptr<httplib::Server> server_;
  std::thread thread_;
  int port_ = 0;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::map<std::string, Handler> routes_;
  std::vector<RecordedRequest> requests_;
  std::vector<std::string> log_;  // rendered events and raw bytes, in order
  std::uint64_t next_seq_ = 1;
  std::function<void(int)> hook_;
  bool backlog_ = false;
  int cut_after_ = 0;
  int connections_ = 0;
  bool stopping_ = false;
};

// A state dir as goniod leaves it: `endpoint` with the daemon's address, `token` with 64
// hexadecimal digits (mode 0600), `read-token` with others (mode 0640, opened to a group).
struct StateDir {
  explicit StateDir(const std::string& url);
  TempDir dir;
  std::string token, read_token;
  const std::string& path() const { return dir.path(); }
};

// A loopback port that nothing listens on (bound without listening, then closed), for "the
// daemon is not running".
int unused_port();

struct SplitResult {
  int exit_code = -1;
  std::string out, err;
};
// Runs `argv` (no shell; argv[0] a path) with `env` added to the environment and standard
// input from /dev/null; kills it after `timeout`.
SplitResult run_split(const std::vector<std::string>& argv,
                      const std::map<std::string, std::string>& env = {},
                      std::chrono::milliseconds timeout = std::chrono::seconds(60));

}  // namespace gonio::testing
