// FakeDaemon, StateDir, run_split (client_fake_daemon.h).
#include "client_fake_daemon.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cinttypes>
#include <cstdio>
#include <cstring>

extern char** environ;

namespace gonio::testing {

FakeDaemon::FakeDaemon() : server_(std::make_unique<httplib::Server>()) {
  server_->Get("/api/v1/events", [this](const httplib::Request& req, httplib::Response& res) {
    record(req);
    bool scripted = false;
    {
      std::lock_guard lock(mutex_);
      scripted = routes_.count("GET /api/v1/events") > 0;
    }
    if (scripted)
      dispatch(req, res);
    else
      serve_events(req, res);
  });
  server_->Get(R"(/.*)", [this](const httplib::Request& req, httplib::Response& res) {
    record(req);
    dispatch(req, res);
  });
  server_->Post(R"(/.*)", [this](const httplib::Request& req, httplib::Response& res) {
    record(req);
    dispatch(req, res);
  });
  port_ = server_->bind_to_any_port("127.0.0.1");
  if (port_ <= 0) {
    ADD_FAILURE() << "FakeDaemon: cannot bind 127.0.0.1";
    return;
  }
  thread_ = std::thread([this] { server_->listen_after_bind(); });
  if (!wait_until([this] { return server_->is_running(); }, std::chrono::seconds(10)))
    ADD_FAILURE() << "FakeDaemon: the server did not start";
}

FakeDaemon::~FakeDaemon() {
  stop();
}

void FakeDaemon::stop() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  changed_.notify_all();
  server_->stop();
  if (thread_.joinable()) thread_.join();
}

void FakeDaemon::record(const httplib::Request& req) {
  RecordedRequest r;
  r.method = req.method;
  r.path = req.path;
  for (const auto& [k, v] : req.params)
    r.query[k] = v;
  r.authorization = req.get_header_value("Authorization");
  r.last_event_id = req.get_header_value("Last-Event-ID");
  r.content_type = req.get_header_value("Content-Type");
  r.body = req.body;
  std::lock_guard lock(mutex_);
  requests_.push_back(std::move(r));
}

void FakeDaemon::dispatch(const httplib::Request& req, httplib::Response& res) {
  Handler handler;
  {
    std::lock_guard lock(mutex_);
    const auto it = routes_.find(req.method + " " + req.path);
    if (it != routes_.end()) handler = it->second;
  }
  if (handler) {
    handler(req, res);
    return;
  }
  res.status = 404;
  res.set_content(nlohmann::json{{"error",
                                  {{"code", "not_found"},
                                   {"message", "no route " + req.method + " " + req.path}}}}
                      .dump(),
                  "application/json");
}

void FakeDaemon::answer(const std::string& method, const std::string& path, int status,
                        const nlohmann::json& body) {
  answer_raw(method, path, status, body.dump(), "application/json");
}

void FakeDaemon::answer_raw(const std::string& method, const std::string& path, int status,
                            std::string body, std::string content_type) {
  handle(method, path,
         [status, body = std::move(body), content_type = std::move(content_type)](
             const httplib::Request&, httplib::Response& res) {
           res.status = status;
           res.set_content(body, content_type.c_str());
         });
}

void FakeDaemon::answer_error(const std::string& method, const std::string& path, int status,
                              const std::string& code, const std::string& message) {
  answer(method, path, status, {{"error", {{"code", code}, {"message", message}}}});
}

void FakeDaemon::handle(const std::string& method, const std::string& path, Handler handler) {
  std::lock_guard lock(mutex_);
  routes_[method + " " + path] = std::move(handler);
}

std::uint64_t FakeDaemon::publish(const std::string& kind, const nlohmann::json& data,
                                  std::optional<std::int64_t> run, const std::string& message) {
  std::uint64_t seq = 0;
  {
    std::lock_guard lock(mutex_);
    seq = next_seq_++;
    nlohmann::json event = {{"seq", seq}, {"utc", "2026-12-13T15:00:00.000Z"}, {"kind", kind}};
    if (run) event["run"] = *run;
    event["message"] = message;
    event["data"] = data;
    log_.push_back("id: " + std::to_string(seq) + "\nevent: " + kind + "\ndata: " + event.dump() +
                   "\n\n");
  }
  changed_.notify_all();
  return seq;
}

void FakeDaemon::publish_raw(const std::string& bytes) {
  {
    std::lock_guard lock(mutex_);
    log_.push_back(bytes);
  }
  changed_.notify_all();
}

void FakeDaemon::on_stream_connect(std::function<void(int)> hook) {
  std::lock_guard lock(mutex_);
  hook_ = std::move(hook);
}

void FakeDaemon::set_backlog_for_new_streams(bool backlog) {
  std::lock_guard lock(mutex_);
  backlog_ = backlog;
}

void FakeDaemon::cut_streams_after(int events) {
  std::lock_guard lock(mutex_);
  cut_after_ = events;
}

int FakeDaemon::stream_connections() const {
  std::lock_guard lock(mutex_);
  return connections_;
}

std::vector<RecordedRequest> FakeDaemon::requests() const {
  std::lock_guard lock(mutex_);
  return requests_;
}

std::vector<RecordedRequest> FakeDaemon::requests_to(const std::string& method,
                                                     const std::string& path) const {
  std::vector<RecordedRequest> out;
  for (auto& r : requests())
    if (r.method == method && r.path == path) out.push_back(r);
  return out;
}

std::vector<FakeDaemon::Query> FakeDaemon::queries_to(const std::string& method,
                                                      const std::string& path) const {
  std::vector<Query> out;
  for (const RecordedRequest& r : requests_to(method, path))
    out.push_back(r.query);
  return out;
}

void FakeDaemon::serve_events(const httplib::Request& req, httplib::Response& res) {
  // Which log entry this stream starts at. Entries are events and raw bytes alike; an event
  // number is found by its "id: N" line.
  std::unique_lock guard(mutex_);
  std::size_t start = log_.size();
  std::uint64_t after = 0;
  bool resume = false;
  if (req.has_header("Last-Event-ID")) {
    after = std::stoull(req.get_header_value("Last-Event-ID"));
    resume = true;
  } else if (req.has_param("since")) {
    after = std::stoull(req.get_param_value("since"));
    resume = true;
  } else if (backlog_) {
    start = 0;
  }
  if (resume) {
    start = 0;
    for (std::size_t i = 0; i < log_.size(); ++i) {
      std::uint64_t id = 0;
      if (std::sscanf(log_[i].c_str(), "id: %" SCNu64, &id) == 1 && id <= after) start = i + 1;
    }
  }
  const int connection = ++connections_;
  const int cut_after = cut_after_;
  guard.unlock();
  res.set_header("Cache-Control", "no-cache");
  res.set_chunked_content_provider(
      "text/event-stream", [this, next = start, connection, cut_after, sent = 0, first = true](
                               std::size_t, httplib::DataSink& sink) mutable {
        if (first) {
          first = false;
          std::function<void(int)> hook;
          {
            std::lock_guard lock(mutex_);
            hook = hook_;
          }
          if (hook) hook(connection);
        }
        std::unique_lock lock(mutex_);
        changed_.wait_for(lock, std::chrono::milliseconds(50),
                          [&] { return stopping_ || next < log_.size(); });
        if (stopping_) {
          lock.unlock();
          sink.done();
          return true;
        }
        while (next < log_.size()) {
          const std::string bytes = log_[next++];
          const bool is_event = bytes.rfind("id: ", 0) == 0;
          lock.unlock();
          if (!sink.write(bytes.data(), bytes.size())) return false;
          lock.lock();
          if (is_event && cut_after > 0 && ++sent >= cut_after) {
            lock.unlock();
            sink.done();
            return true;
          }
        }
        return true;
      });
}

StateDir::StateDir(const std::string& url) {
  token = "0123456789abcdef0123456789abcdef0123456789abcdef0123456789ABCDEF";
  write_file(dir.file("endpoint"), url + "\n");
  write_file(dir.file("token"), token + "\n");
  ::chmod(dir.file("token").c_str(), 0600);
  read_token = "fedcba9876543210fedcba9876543210fedcba9876543210fedcba9876543210";
  write_file(dir.file("read-token"), read_token + "\n");
  ::chmod(dir.file("read-token").c_str(), 0640);
}

int unused_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof addr;
  int port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0)
    port = ntohs(addr.sin_port);
  ::close(fd);
  if (port == 0) ADD_FAILURE() << "unused_port: cannot bind 127.0.0.1";
  return port;
}

SplitResult run_split(const std::vector<std::string>& argv,
                      const std::map<std::string, std::string>& env,
                      std::chrono::milliseconds timeout) {
  SplitResult result;
  // Everything the child needs is made before fork: the test process has threads.
  std::vector<std::string> env_text;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string entry = *e;
    const std::string name = entry.substr(0, entry.find('='));
    if (env.count(name) == 0) env_text.push_back(entry);
  }
  for (const auto& [k, v] : env)
    env_text.push_back(k + "=" + v);
  std::vector<char*> envp, args;
  for (auto& e : env_text)
    envp.push_back(e.data());
  envp.push_back(nullptr);
  std::vector<std::string> argv_copy = argv;
  for (auto& a : argv_copy)
    args.push_back(a.data());
  args.push_back(nullptr);
  int out[2], err[2];
  if (::pipe2(out, O_CLOEXEC) != 0) return result;
  if (::pipe2(err, O_CLOEXEC) != 0) return result;
  const int null_fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(null_fd, 0);
    ::dup2(out[1], 1);
    ::dup2(err[1], 2);
    ::execve(args[0], args.data(), envp.data());
    ::_exit(127);
  }
  ::close(null_fd);
  ::close(out[1]);
  ::close(err[1]);
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  pollfd fds[2] = {{out[0], POLLIN, 0}, {err[0], POLLIN, 0}};
  std::string* sinks[2] = {&result.out, &result.err};
  int open_fds = 2;
  char buf[4096];
  while (open_fds > 0) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      ::kill(pid, SIGKILL);
      result.err += "\n[killed: time limit]";
      break;
    }
    if (::poll(fds, 2, static_cast<int>(left.count())) <= 0) continue;
    for (int i = 0; i < 2; ++i) {
      if (fds[i].fd < 0 || (fds[i].revents & (POLLIN | POLLHUP | POLLERR)) == 0) continue;
      const ssize_t n = ::read(fds[i].fd, buf, sizeof buf);
      if (n <= 0) {
        ::close(fds[i].fd);
        fds[i].fd = -1;
        --open_fds;
      } else {
        sinks[i]->append(buf, static_cast<std::size_t>(n));
      }
    }
  }
  for (auto& f : fds)
    if (f.fd >= 0) ::close(f.fd);
  int status = 0;
  ::waitpid(pid, &status, 0);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return result;
}

}  // namespace gonio::testing
