// goniod: the acquisition daemon (docs/reference.md §6.1; docs/config.md, docs/api.md).
//
//   goniod --config goniod.toml [--instrument FILE] [--state-dir DIR] [--port N] [--listen ADDR]
//   goniod --check-config goniod.toml [--instrument FILE] [...the same overrides]
//
// Serving: structured log lines (key=value) on standard error, so that journald keeps them
// under systemd, at the configuration's log_level; the bearer token made or checked
// (<state_dir>/token); the run engine opened (engine::RunEngine: store, devices,
// calibration; it homes when home_on_start); the HTTP API started; then
// <state_dir>/endpoint written atomically with `http://ADDR:PORT`, the readiness signal
// gonioctl and the tests wait for. SIGTERM or SIGINT stops it cleanly: the server stops
// (event streams end), the event bus closes, the endpoint file is removed and the engine is
// destroyed (it stops at a safe point; the interrupted target is measured again next time).
//
// --check-config reads both configuration files without opening any device, prints a
// summary and exits 0, or prints one line per problem (FILE:LINE: key = value: why) on
// standard error and exits 1.
//
// Exit codes: 0 a clean stop (or a valid configuration); 1 a configuration or start-up
// error, with one line saying why; 2 a malformed command line.
#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "gonio/api/server.h"
#include "gonio/api/token.h"
#include "gonio/common/logfmt.h"
#include "gonio/engine/engine.h"
#include "gonio/engine/events.h"
#include "gonio/goniod/daemon_config.h"

namespace {

namespace fs = std::filesystem;
using gonio::ErrorCode;
using gonio::Result;

// Makes the state folder (and its parents) when absent; new folders get mode 0750.
Result<void> make_state_dir(const std::string& dir) {
  std::error_code ec;
  if (fs::is_directory(dir, ec)) return {};
  fs::create_directories(dir, ec);
  if (ec)
    return gonio::make_error(ErrorCode::kIo, "state folder {}: cannot create it: {}", dir,
                             ec.message());
  ::chmod(dir.c_str(), 0750);
  return {};
}

// Holds <state_dir>/goniod.lock (an exclusive flock for the life of the process, released
// by the kernel when it ends, however it ends), so that two daemons never share a state
// folder: the second is refused, naming the first's process id.
Result<int> lock_state_dir(const std::string& dir) {
  const std::string path = (fs::path(dir) / "goniod.lock").string();
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600);
  if (fd < 0)
    return gonio::make_error(ErrorCode::kIo, "{}: cannot open: {}", path, std::strerror(errno));
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    char pid[32] = {};
    [[maybe_unused]] const ssize_t n = ::pread(fd, pid, sizeof pid - 1, 0);
    ::close(fd);
    if (err == EWOULDBLOCK) {
      std::string holder(pid);
      while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' '))
        holder.pop_back();
      return gonio::make_error(ErrorCode::kRefused,
                               "state folder {} is in use by another goniod (pid {}); one daemon "
                               "per state folder",
                               dir, holder.empty() ? "unknown" : holder);
    }
    return gonio::make_error(ErrorCode::kIo, "{}: cannot lock: {}", path, std::strerror(err));
  }
  const std::string me = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, me.data(), me.size(), 0) < 0) {
    // The lock holds without the note of who holds it.
  }
  return fd;
}

// Writes `text` to `path` atomically: a temporary file in the same folder, fsynced, renamed
// over the name, and the folder fsynced.
Result<void> write_atomically(const std::string& path, const std::string& text) {
  const std::string temp = fmt::format("{}.tmp-{}", path, ::getpid());
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0)
    return gonio::make_error(ErrorCode::kIo, "{}: cannot create: {}", temp, std::strerror(errno));
  const bool ok = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size()) &&
                  ::fsync(fd) == 0;
  const int err = errno;
  ::close(fd);
  if (!ok || ::rename(temp.c_str(), path.c_str()) != 0) {
    const int e = ok ? errno : err;
    ::unlink(temp.c_str());
    return gonio::make_error(ErrorCode::kIo, "{}: cannot write: {}", path, std::strerror(e));
  }
  const std::string dir = fs::path(path).parent_path().string();
  if (const int dfd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
      dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return {};
}

void set_up_logging(const std::string& level) {
  auto logger = spdlog::stderr_logger_mt("goniod");
  // ts=2026-12-13T15:01:02.345Z level=info event=… (UTC, one key=value line per record).
  logger->set_pattern("ts=%Y-%m-%dT%H:%M:%S.%eZ level=%l %v", spdlog::pattern_time_type::utc);
  logger->set_level(spdlog::level::from_str(level));
  logger->flush_on(spdlog::level::info);
  spdlog::set_default_logger(logger);
}

int check_config(const std::string& path, const gonio::api::DaemonOverrides& overrides) {
  auto config = gonio::api::load_daemon_config(path, overrides);
  if (!config) {
    for (const gonio::Error& e : config.error())
      std::fprintf(stderr, "%s\n", e.message.c_str());
    std::fprintf(stderr, "goniod: %s: %zu problem%s\n", path.c_str(), config.error().size(),
                 config.error().size() == 1 ? "" : "s");
    return 1;
  }
  int status = 0;
  std::string token_note;
  for (auto [file, kind] : {std::pair{config->token_file, gonio::api::TokenKind::kControl},
                            std::pair{config->read_token_file, gonio::api::TokenKind::kRead}}) {
    if (!fs::exists(file)) continue;
    if (auto t = gonio::api::read_token(file, kind); !t) {
      std::fprintf(stderr, "%s\n", t.error().message.c_str());
      status = 1;
    }
  }
  std::printf("%s: %s\n%s", path.c_str(),
              status == 0 ? "configuration OK" : "configuration has a problem",
              gonio::api::describe(*config).c_str());
  return status;
}

int serve(const std::string& path, const gonio::api::DaemonOverrides& overrides) {
  auto fail = [](const std::string& why) {
    spdlog::error("event=start_failed reason={}", gonio::logfmt_quoted(why));
    return 1;
  };
  auto config = gonio::api::load_daemon_config(path, overrides);
  if (!config) {
    // No logger configured yet: the plain lines, then the summary through spdlog.
    for (const gonio::Error& e : config.error())
      std::fprintf(stderr, "%s\n", e.message.c_str());
    std::fprintf(stderr, "goniod: %s: configuration refused (%zu problem%s)\n", path.c_str(),
                 config.error().size(), config.error().size() == 1 ? "" : "s");
    return 1;
  }
  set_up_logging(config->log_level);

  // Signals are taken by sigwait() in this thread only: block them before any thread
  // (the engine's, the server's) starts, so that those inherit the mask.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  ::signal(SIGPIPE, SIG_IGN);

  spdlog::info("event=starting config={} instrument={} state_dir={} listen={}", path,
               config->instrument_path, config->state_dir(),
               gonio::api::endpoint_url(config->listen, config->port));
  if (auto made = make_state_dir(config->state_dir()); !made) return fail(made.error().message);
  auto lock = lock_state_dir(config->state_dir());
  if (!lock) return fail(lock.error().message);
  auto token = gonio::api::ensure_token(config->token_file);
  if (!token) return fail(token.error().message);
  auto read_token = gonio::api::ensure_token(config->read_token_file, gonio::api::TokenKind::kRead);
  if (!read_token) return fail(read_token.error().message);

  const std::string endpoint = config->endpoint_file();
  std::error_code ec;
  fs::remove(endpoint, ec);  // a stale one (the lock says no daemon serves this folder)
  const std::string store_path = config->engine.store_path;
  auto engine = gonio::engine::RunEngine::open(std::move(config->engine));
  if (!engine) return fail("run engine: " + engine.error().message);

  gonio::api::ServerOptions so;
  so.listen = config->listen;
  so.port = config->port;
  so.token = *token;
  so.read_token = *read_token;
  so.host_names = config->host_names;
  so.max_request_bytes = config->max_request_bytes;
  so.store_path = (*engine)->store_path().empty() ? store_path : (*engine)->store_path();
  auto server = std::make_unique<gonio::api::ApiServer>(**engine, so);
  if (auto started = server->start(); !started) return fail(started.error().message);
  if (!gonio::api::loopback_address(config->listen))
    spdlog::warn(
        "event=listen_not_loopback listen={} note=\"the API is reachable from other "
        "hosts, and its tokens travel in clear text without TLS in front (docs/api.md)\"",
        config->listen);
  if (auto written = write_atomically(endpoint, server->url() + "\n"); !written) {
    server->stop();
    return fail(written.error().message);
  }
  spdlog::info("event=ready url={} endpoint={} store={}", server->url(), endpoint, so.store_path);

  int signal_number = 0;
  while (sigwait(&stop_signals, &signal_number) != 0) {
  }
  spdlog::info("event=stopping signal={}", signal_number == SIGTERM ? "SIGTERM" : "SIGINT");
  server->stop();
  (*engine)->events().close();
  fs::remove(endpoint, ec);
  server.reset();
  engine->reset();
  spdlog::info("event=stopped");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"goniod: the goniophotometer's acquisition daemon (docs/config.md, docs/api.md)"};
  std::string config_path, check_path, instrument, state_dir, listen;
  int port = 0;
  auto* config_opt =
      app.add_option("--config", config_path, "the daemon configuration (goniod.toml)");
  auto* check_opt =
      app.add_option("--check-config", check_path,
                     "validate this configuration and the instrument's, print a summary, exit");
  config_opt->excludes(check_opt);
  app.add_option("--instrument", instrument,
                 "the instrument configuration (overrides daemon.instrument)");
  app.add_option("--state-dir", state_dir, "the state folder (overrides daemon.state_dir)");
  auto* port_opt =
      app.add_option("--port", port, "the port (overrides daemon.port; 0: a free one)");
  app.add_option("--listen", listen, "the address (overrides daemon.listen)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help is a ParseError that exits 0; every other one is a malformed command line.
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (config_path.empty() && check_path.empty()) {
    std::fprintf(stderr, "goniod: --config FILE (or --check-config FILE) is needed\n");
    return 2;
  }
  gonio::api::DaemonOverrides overrides;
  if (!instrument.empty()) overrides.instrument = instrument;
  if (!state_dir.empty()) overrides.state_dir = state_dir;
  if (!listen.empty()) overrides.listen = listen;
  if (port_opt->count() > 0) overrides.port = port;
  if (!check_path.empty()) return check_config(check_path, overrides);
  return serve(config_path, overrides);
}
