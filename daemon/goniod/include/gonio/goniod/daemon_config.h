// goniod's configuration (docs/config.md is its contract): a TOML file `goniod.toml` with a
// [daemon] table, which names the instrument configuration (instrument/instrument_config.h)
// and holds the server's settings, the store's, the run engine's, the suspenders' and the
// pixel pipeline's.
//
//   [daemon]
//   instrument = "ref4-sim.toml"   # relative to this file
//   state_dir = "/var/lib/goniod"
//   listen = "127.0.0.1"
//   port = 8470
//   [daemon.store]
//   retention = "all"
//
// Reading it checks every key on its own and reports every problem it finds, one Error
// each, in the form `FILE:LINE: daemon.port = 70000: must be in [0, 65535]`; an unknown key
// is a problem too (a typo is never a silent default). The instrument configuration is
// then loaded and checked as a whole (its first problem is reported, with its own file and
// line). Nothing here opens a device.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <tl/expected.hpp>
#include <vector>

#include "gonio/common/error.h"
#include "gonio/common/toml_reader.h"
#include "gonio/engine/engine.h"

namespace gonio::api {

inline constexpr int kDefaultPort = 8470;
inline constexpr std::size_t kDefaultMaxRequestBytes = std::size_t{16} << 20;  // 16 MiB

// What the command line may override (goniod --instrument, --state-dir, --port, --listen).
// Relative paths given here are relative to the current folder, not to the file.
struct DaemonOverrides {
  std::optional<std::string> instrument;
  std::optional<std::string> state_dir;
  std::optional<std::string> listen;
  std::optional<int> port;
};

struct DaemonConfig {
  std::string origin;           // the configuration file
  std::string instrument_path;  // the instrument configuration, resolved
  std::string listen = "127.0.0.1";
  // Whether a listen address beyond loopback is allowed (plain HTTP on a network: the tokens
  // in clear text); without it such an address is refused.
  bool plain_http_beyond_loopback = false;
  int port = kDefaultPort;  // 0: a free port
  std::string token_file;   // the control token, resolved: <state_dir>/token by default
  std::string read_token_file;  // the read token, resolved: <state_dir>/read-token by default
  // Names besides localhost and the listen address that clients reach the daemon by (the
  // Host header of a request must give one of them), e.g. the host's name when listening on
  // all addresses behind a TLS proxy.
  std::vector<std::string> host_names;
  std::size_t max_request_bytes = kDefaultMaxRequestBytes;
  // "trace", "debug", "info", "warn", "error", "critical" or "off" (spdlog's names).
  std::string log_level = "info";
  // The run engine's options; engine.state_dir, store_path and calibration_path resolved.
  engine::EngineOptions engine;

  const std::string& state_dir() const { return engine.state_dir; }
  // <state_dir>/endpoint: goniod writes its URL there once it listens.
  std::string endpoint_file() const;
};

// Every problem found, in file order where that is known.
using ConfigProblems = std::vector<Error>;

// Reads the daemon configuration at `path`, applies the overrides and loads the instrument
// configuration it names.
tl::expected<DaemonConfig, ConfigProblems> load_daemon_config(
    const std::string& path, const DaemonOverrides& overrides = {});
// The same from text; `origin` names it in messages and relative paths are taken from its
// folder.
tl::expected<DaemonConfig, ConfigProblems> parse_daemon_config(
    std::string_view text, const std::string& origin, const DaemonOverrides& overrides = {});

// Whether an address is loopback (127.0.0.0/8, ::1, localhost): where nothing beyond this
// host can listen in.
bool loopback_address(const std::string& address);

// A few lines for people (goniod --check-config): listen address, state folder, token,
// store, instrument, axes, light source, camera, run settings.
std::string describe(const DaemonConfig& config);


}  // namespace gonio::api
