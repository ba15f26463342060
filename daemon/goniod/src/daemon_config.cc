#include "gonio/goniod/daemon_config.h"

#include <arpa/inet.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <sstream>
#include <string_view>

#include "gonio/api/server.h"
#include "gonio/common/sha256.h"
#include "gonio/instrument/instrument_config.h"
#include "gonio/store/records.h"

namespace gonio::api {
namespace {

namespace fs = std::filesystem;

constexpr std::string_view kLogLevels[] = {"trace", "debug",    "info", "warn",
                                           "error", "critical", "off"};

// Collects every problem instead of stopping at the first.
class Problems {
 public:
  // Stores the value in `out`, or the error; returns whether it was a value.
  template <typename T, typename U>
  bool take(Result<T> r, U& out) {
    if (!r) {
      list_.push_back(std::move(r.error()));
      return false;
    }
    out = static_cast<U>(std::move(*r));
    return true;
  }
  template <typename T>
  bool ok(Result<T> r) {
    if (r) return true;
    list_.push_back(std::move(r.error()));
    return false;
  }
  template <typename... Args>
  void add(fmt::format_string<Args...> format, Args&&... args) {
    list_.push_back(
        Error{ErrorCode::kInvalidArgument, fmt::format(format, std::forward<Args>(args)...)});
  }
  void add(Error e) { list_.push_back(std::move(e)); }
  bool empty() const { return list_.empty(); }
  ConfigProblems take_all() { return std::move(list_); }

 private:
  ConfigProblems list_;
};

std::string join(std::initializer_list<std::string_view> names) {
  std::string out;
  for (std::string_view n : names)
    out += (out.empty() ? "" : ", ") + std::string(n);
  return out;
}

// Every key of `t` not in `known`, each its own problem.
void check_known(const TomlTable& t, std::initializer_list<std::string_view> known,
                 Problems& problems) {
  for (const std::string& key : t.keys())
    if (std::find(known.begin(), known.end(), key) == known.end())
      problems.add("{}: unknown key (known keys: {})", t.where(key), join(known));
}

// A table of `parent`, or an empty one; a non-table is a problem (and reads as empty).
TomlTable sub_table(const TomlTable& parent, std::string_view key, Problems& problems) {
  auto t = parent.table_or_empty(key);
  if (t) return *t;
  problems.add(std::move(t.error()));
  auto empty = TomlTable::parse_string("", parent.origin());
  return *empty;
}

std::string absolute_path(const fs::path& p) {
  std::error_code ec;
  fs::path abs = fs::absolute(p, ec);
  return (ec ? p : abs).lexically_normal().string();
}

// A path from the file, relative to `base` when not absolute.
std::string resolve(const std::string& value, const fs::path& base) {
  const fs::path p(value);
  return absolute_path(p.is_absolute() ? p : base / p);
}

bool valid_listen_address(const std::string& a) {
  if (a == "localhost") return true;
  unsigned char buf[16];
  return ::inet_pton(AF_INET, a.c_str(), buf) == 1 || ::inet_pton(AF_INET6, a.c_str(), buf) == 1;
}

bool valid_instrument_name(const std::string& n) {
  if (n.empty() || n.size() > 64) return false;
  return std::all_of(n.begin(), n.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' ||
           c == '_' || c == '.';
  });
}

// A number with lo < value <= hi (lo exclusive), or the fallback when absent.
Result<double> number_above(const TomlTable& t, std::string_view key, double fallback, double lo,
                            double hi) {
  auto v = t.number_or(key, fallback);
  if (!v) return v;
  if (!(*v > lo && *v <= hi))
    return make_error(ErrorCode::kInvalidArgument, "{} = {}: must be in ({}, {}]", t.where(key), *v,
                      lo, hi);
  return v;
}

std::optional<std::string> read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void parse_store(const TomlTable& t, engine::EngineOptions& e, Problems& problems) {
  check_known(t, {"retention", "reserve_mb"}, problems);
  std::string retention;
  if (problems.take(t.string_or("retention", "all"), retention)) {
    auto r = store::parse_retention(retention);
    if (r)
      e.store.retention = *r;
    else
      problems.add("{} = \"{}\": must be \"all\", \"none\" or \"failed-only\"",
                   t.where("retention"), retention);
  }
  std::int64_t reserve_mb = 1024;
  if (problems.take(t.integer_in("reserve_mb", 1024, 0, std::int64_t{1} << 24), reserve_mb))
    e.store.reserve_bytes = static_cast<std::uint64_t>(reserve_mb) << 20;
}

void parse_run(const TomlTable& t, engine::EngineOptions& e, Problems& problems) {
  check_known(t, {"target_attempts", "calibration_validity_days"}, problems);
  problems.take(t.integer_in("target_attempts", 3, 1, 100), e.target_attempts);
  double days = 30;
  if (problems.take(number_above(t, "calibration_validity_days", 30, 0, 36500), days))
    e.calibration_validity =
        std::chrono::seconds(static_cast<std::int64_t>(std::llround(days * 86400)));
}

void parse_suspenders(const TomlTable& t, engine::EngineOptions& e, Problems& problems) {
  check_known(
      t, {"lamp_off", "monitor_min_a", "monitor_max_a", "axis_fault", "auto_resume", "poll_ms"},
      problems);
  engine::SuspenderOptions& s = e.suspenders;
  problems.take(t.boolean_or("lamp_off", s.lamp_off), s.lamp_off);
  problems.take(t.boolean_or("axis_fault", s.axis_fault), s.axis_fault);
  problems.take(t.boolean_or("auto_resume", s.auto_resume), s.auto_resume);
  for (const char* key : {"monitor_min_a", "monitor_max_a"}) {
    if (!t.contains(key)) continue;
    double v = 0;
    if (!problems.take(t.number(key), v)) continue;
    if (!(v >= 0 && v <= 1)) {
      problems.add("{} = {}: must be in [0, 1] (amperes)", t.where(key), v);
      continue;
    }
    (std::string_view(key) == "monitor_min_a" ? s.monitor_min_a : s.monitor_max_a) = v;
  }
  if (s.monitor_min_a && s.monitor_max_a && !(*s.monitor_min_a < *s.monitor_max_a))
    problems.add("{} = {}: must be above monitor_min_a = {}", t.where("monitor_max_a"),
                 *s.monitor_max_a, *s.monitor_min_a);
  std::int64_t poll_ms = s.poll.count();
  if (problems.take(t.integer_in("poll_ms", poll_ms, 10, 3600000), poll_ms))
    s.poll = std::chrono::milliseconds(poll_ms);
}

void parse_pipeline(const TomlTable& t, engine::EngineOptions& e, Problems& problems) {
  check_known(t, {"bin_px", "grazing_limit_deg", "sample_size_mm", "edge_margin_mm", "min_pixels"},
              problems);
  calibration::PipelineOptions& p = e.pipeline;
  problems.take(t.integer_in("bin_px", p.bin_px, 1, 1024), p.bin_px);
  problems.take(number_above(t, "grazing_limit_deg", p.grazing_limit_deg, 0, 90),
                p.grazing_limit_deg);
  const bool size_ok =
      problems.take(number_above(t, "sample_size_mm", p.sample_size_mm, 0, 1000), p.sample_size_mm);
  double margin = p.edge_margin_mm;
  if (problems.take(t.number_or("edge_margin_mm", margin), margin)) {
    if (!(margin >= 0) || (size_ok && !(2 * margin < p.sample_size_mm)))
      problems.add("{} = {}: must be in [0, {}) (half of sample_size_mm)",
                   t.where("edge_margin_mm"), margin, 0.5 * p.sample_size_mm);
    else
      p.edge_margin_mm = margin;
  }
  std::int64_t min_pixels = p.min_pixels;
  if (problems.take(t.integer_in("min_pixels", min_pixels, 1, std::int64_t{1} << 20), min_pixels)) {
    if (min_pixels > std::int64_t{p.bin_px} * p.bin_px)
      problems.add("{} = {}: must be at most bin_px² = {}", t.where("min_pixels"), min_pixels,
                   p.bin_px * p.bin_px);
    else
      p.min_pixels = static_cast<int>(min_pixels);
  }
}

// A chessboard of [daemon.calibration]: its squares and their side.
void parse_board(const TomlTable& t, calibration::ChessboardSpec& b, Problems& problems) {
  check_known(t, {"squares_x", "squares_y", "square_mm"}, problems);
  std::int64_t sx = b.squares_x, sy = b.squares_y;
  problems.take(t.integer_in("squares_x", sx, 3, 200), sx);
  problems.take(t.integer_in("squares_y", sy, 3, 200), sy);
  if ((sx + sy) % 2 == 0)
    problems.add("{}: squares_x + squares_y = {}: must be odd (a board whose orientation the "
                 "detector can tell)",
                 t.where("squares_x"), sx + sy);
  b.squares_x = static_cast<int>(sx);
  b.squares_y = static_cast<int>(sy);
  double side_mm = b.square_m * 1e3;
  if (problems.take(number_above(t, "square_mm", side_mm, 0, 100), side_mm))
    b.square_m = side_mm * 1e-3;
}

// The white standard's certificate (docs/config.md, [daemon.calibration.white_standard]): R with
// its standard uncertainty, or a certified table (a sample file, relative to the configuration)
// with its relative one; the serial and the certificate's date. Without the table, no key:
// the defaults of WhiteCertificate (R = 0.99, nothing stated).
void parse_white_standard(const TomlTable& t, const fs::path& base,
                          calibration::WhiteCertificate& c, Problems& problems) {
  check_known(t,
              {"reflectance_factor", "reflectance_factor_sigma", "table", "table_relative_sigma",
               "serial", "certificate_date"},
              problems);
  if (t.contains("table") && t.contains("reflectance_factor"))
    problems.add(
        "{}: give either reflectance_factor or a certified table, not both (the table "
        "replaces R/π)",
        t.where("table"));
  else if (!t.keys().empty() && !t.contains("table") && !t.contains("reflectance_factor"))
    problems.add("{}: a certificate states reflectance_factor or a certified table",
                 t.where("reflectance_factor"));
  if (t.contains("table") && t.contains("reflectance_factor_sigma"))
    problems.add(
        "{}: given with a certified table (which replaces R: give "
        "table_relative_sigma)",
        t.where("reflectance_factor_sigma"));
  problems.take(t.number_in("reflectance_factor", c.reflectance_factor, 1e-3, 1.2),
                c.reflectance_factor);
  problems.take(t.number_in("reflectance_factor_sigma", c.reflectance_factor_sigma, 0, 0.5),
                c.reflectance_factor_sigma);
  problems.take(t.number_in("table_relative_sigma", c.table_relative_sigma, 0, 0.5),
                c.table_relative_sigma);
  problems.take(t.string_or("serial", c.serial), c.serial);
  problems.take(t.date_or("certificate_date", c.certificate_date), c.certificate_date);
  if (t.contains("table")) {
    std::string path;
    if (problems.take(t.string("table"), path)) {
      c.table_file = resolve(path, base);
      auto table = calibration::CertifiedTable::read(c.table_file);
      if (table)
        c.table = std::move(*table);
      else
        problems.add(std::move(table.error()).with_context(t.where("table")));
    }
  } else if (t.contains("table_relative_sigma")) {
    problems.add("{}: given without a certified table", t.where("table_relative_sigma"));
  }
  if (c.reflectance_factor_sigma > 0.5 * c.reflectance_factor)
    problems.add(
        "{} = {}: must be at most half of reflectance_factor (a standard uncertainty, "
        "k = 1)",
        t.where("reflectance_factor_sigma"), c.reflectance_factor_sigma);
  if (c.serial.size() > 64 || std::any_of(c.serial.begin(), c.serial.end(), [](char ch) {
        return static_cast<unsigned char>(ch) < 0x20 || ch == 0x7f;
      }))
    problems.add("{}: must be at most 64 printable characters", t.where("serial"));
  if (!c.certificate_date.empty()) {
    if (auto d = calibration::check_iso_date(c.certificate_date); !d)
      problems.add("{}: {}", t.where("certificate_date"), d.error().message);
  }
}

// The calibration procedure's boards (docs/calibration.md): the sample-sized board for the
// gantry, and the large board for the intrinsics (use_large_board = false: the intrinsics come
// from the sample-sized board's views).
void parse_calibration(const TomlTable& t, const fs::path& base, engine::EngineOptions& e,
                       Problems& problems) {
  check_known(t, {"board", "large_board", "use_large_board", "white_standard"}, problems);
  acquisition::GeometricProcedureOptions& g = e.calibration_procedure.geometric;
  parse_board(sub_table(t, "board", problems), g.board, problems);
  parse_board(sub_table(t, "large_board", problems), g.large_board, problems);
  bool use_large = true;
  if (problems.take(t.boolean_or("use_large_board", true), use_large) && !use_large)
    g.intrinsics_poses.clear();
  parse_white_standard(sub_table(t, "white_standard", problems), base,
                       e.calibration_procedure.white.certificate, problems);
}

// Where things are: the instrument configuration, the state folder and the token file.
void parse_paths(const TomlTable& d, const DaemonOverrides& overrides, const fs::path& base,
                 DaemonConfig& c, Problems& problems) {
  engine::EngineOptions& e = c.engine;
  if (overrides.instrument) {
    c.instrument_path = absolute_path(*overrides.instrument);
  } else if (!d.contains("instrument")) {
    problems.add(
        "{}: required string is missing (the instrument configuration; or give "
        "--instrument FILE)",
        d.where("instrument"));
  } else {
    std::string path;
    if (problems.take(d.string("instrument"), path)) {
      if (path.empty())
        problems.add("{} = \"\": must name the instrument configuration", d.where("instrument"));
      else
        c.instrument_path = resolve(path, base);
    }
  }
  std::string state_dir = "/var/lib/goniod";
  if (overrides.state_dir) {
    if (overrides.state_dir->empty())
      problems.add("--state-dir \"\": must name a folder");
    else
      state_dir = absolute_path(*overrides.state_dir);
  } else if (problems.take(d.string_or("state_dir", state_dir), state_dir)) {
    if (state_dir.empty())
      problems.add("{} = \"\": must name a folder", d.where("state_dir"));
    else
      state_dir = resolve(state_dir, base);
  }
  e.state_dir = state_dir;
  e.store_path = (fs::path(state_dir) / "gonio.sqlite").string();
  e.calibration_path = (fs::path(state_dir) / "calibration" / "calibration.json").string();
  for (auto [key, name, out] : {std::tuple{"token_file", "token", &c.token_file},
                                std::tuple{"read_token_file", "read-token", &c.read_token_file}}) {
    std::string file;
    if (problems.take(d.string_or(key, ""), file))
      *out = file.empty() ? (fs::path(state_dir) / name).string() : resolve(file, state_dir);
  }
  if (!c.token_file.empty() && c.token_file == c.read_token_file)
    problems.add("{} = \"{}\": the read token needs a file of its own, not the control token's",
                 d.where("read_token_file"), c.read_token_file);
}

// The server: its address, port, request limit and log level.
void parse_server(const TomlTable& d, const DaemonOverrides& overrides, DaemonConfig& c,
                  Problems& problems) {
  if (overrides.listen) {
    if (!valid_listen_address(*overrides.listen))
      problems.add("--listen \"{}\": must be an IPv4 or IPv6 address (or localhost)",
                   *overrides.listen);
    c.listen = *overrides.listen;
  } else if (problems.take(d.string_or("listen", c.listen), c.listen) &&
             !valid_listen_address(c.listen)) {
    problems.add("{} = \"{}\": must be an IPv4 or IPv6 address (or localhost)", d.where("listen"),
                 c.listen);
  }
  // Beyond loopback the tokens would cross the network in clear text: only when asked for.
  problems.take(d.boolean_or("plain_http_beyond_loopback", false), c.plain_http_beyond_loopback);
  if (valid_listen_address(c.listen) && !loopback_address(c.listen) &&
      !c.plain_http_beyond_loopback)
    problems.add(
        "{} \"{}\": beyond loopback the API and its tokens travel in clear text; keep goniod on "
        "loopback behind a TLS proxy (examples/nginx/goniod.conf, docs/api.md), or set "
        "daemon.plain_http_beyond_loopback = true to allow it",
        overrides.listen ? std::string("--listen") : d.where("listen") + " =", c.listen);
  if (overrides.port) {
    if (*overrides.port < 0 || *overrides.port > 65535)
      problems.add("--port {}: must be in [0, 65535]", *overrides.port);
    c.port = *overrides.port;
  } else {
    problems.take(d.integer_in("port", kDefaultPort, 0, 65535), c.port);
  }
  if (problems.take(d.strings_or("host_names", {}), c.host_names)) {
    for (std::size_t i = 0; i < c.host_names.size(); ++i) {
      const std::string& name = c.host_names[i];
      const bool ipv6 = name.find(':') != std::string::npos;
      if (name.empty() || name.find_first_of(" /[]@") != std::string::npos ||
          (ipv6 && !valid_listen_address(name)))
        problems.add("{}[{}] = \"{}\": must be a host name or an address, without a port",
                     d.where("host_names"), i, name);
    }
  }
  problems.take(
      d.integer_in("max_request_bytes", static_cast<std::int64_t>(kDefaultMaxRequestBytes), 1024,
                   std::int64_t{1} << 30),
      c.max_request_bytes);
  if (problems.take(d.string_or("log_level", c.log_level), c.log_level) &&
      std::find(std::begin(kLogLevels), std::end(kLogLevels), c.log_level) == std::end(kLogLevels))
    problems.add("{} = \"{}\": must be one of trace, debug, info, warn, error, critical, off",
                 d.where("log_level"), c.log_level);
}

// The engine's own keys and tables; the name runs record the instrument under, if given.
std::optional<std::string> parse_engine(const TomlTable& d, const fs::path& base,
                                        engine::EngineOptions& e, Problems& problems) {
  problems.take(d.boolean_or("resume_on_start", e.resume_on_start), e.resume_on_start);
  problems.take(d.boolean_or("home_on_start", e.home_on_start), e.home_on_start);
  std::optional<std::string> instrument_name;
  if (d.contains("instrument_name")) {
    std::string name;
    if (problems.take(d.string("instrument_name"), name)) {
      if (valid_instrument_name(name))
        instrument_name = name;
      else
        problems.add("{} = \"{}\": must be 1 to 64 letters, digits, '-', '_' or '.'",
                     d.where("instrument_name"), name);
    }
  }
  parse_store(sub_table(d, "store", problems), e, problems);
  parse_run(sub_table(d, "run", problems), e, problems);
  parse_suspenders(sub_table(d, "suspenders", problems), e, problems);
  parse_pipeline(sub_table(d, "pipeline", problems), e, problems);
  parse_calibration(sub_table(d, "calibration", problems), base, e, problems);
  return instrument_name;
}

// The instrument configuration, checked as a whole by its own reader.
void load_instrument(const TomlTable& d, const DaemonOverrides& overrides,
                     const std::optional<std::string>& instrument_name, DaemonConfig& c,
                     Problems& problems) {
  if (c.instrument_path.empty()) return;
  engine::EngineOptions& e = c.engine;
  auto instrument = instrument::load_instrument_config(c.instrument_path);
  if (!instrument) {
    const std::string where =
        overrides.instrument ? std::string("--instrument") : d.where("instrument");
    problems.add(std::move(instrument.error()).with_context(where));
    return;
  }
  e.instrument = std::move(*instrument);
  e.instrument_name = instrument_name.value_or(e.instrument.instrument);
  if (auto text = read_text(c.instrument_path)) e.instrument_config_hash = sha256_hex(*text);
  if (e.instrument.camera) e.capture.frame_timeout = e.instrument.camera->timeout;
}

// The problems in file order: messages about this file start "ORIGIN:LINE:"; others keep
// their place after them.
ConfigProblems in_file_order(ConfigProblems list, const std::string& origin) {
  const auto line_of = [&](const Error& problem) {
    const std::string prefix = origin + ":";
    if (problem.message.rfind(prefix, 0) != 0) return std::numeric_limits<long>::max();
    return std::strtol(problem.message.c_str() + prefix.size(), nullptr, 10);
  };
  std::stable_sort(list.begin(), list.end(),
                   [&](const Error& a, const Error& b) { return line_of(a) < line_of(b); });
  return list;
}

tl::expected<DaemonConfig, ConfigProblems> parse(const TomlTable& doc,
                                                 const DaemonOverrides& overrides) {
  Problems problems;
  DaemonConfig c;
  c.origin = doc.origin();
  check_known(doc, {"daemon"}, problems);
  auto daemon_table = doc.table("daemon");
  if (!daemon_table) {
    problems.add(std::move(daemon_table.error()));
    return tl::unexpected(problems.take_all());
  }
  const TomlTable& d = *daemon_table;
  check_known(
      d,
      {"instrument", "instrument_name", "state_dir", "listen", "plain_http_beyond_loopback", "port",
       "token_file", "read_token_file", "host_names", "max_request_bytes", "log_level",
       "resume_on_start", "home_on_start", "store", "run", "suspenders", "pipeline", "calibration"},
      problems);
  parse_paths(d, overrides, fs::path(c.origin).parent_path(), c, problems);
  parse_server(d, overrides, c, problems);
  const auto instrument_name =
      parse_engine(d, fs::path(c.origin).parent_path(), c.engine, problems);
  load_instrument(d, overrides, instrument_name, c, problems);
  if (problems.empty()) problems.ok(c.engine.validate());
  if (!problems.empty()) return tl::unexpected(in_file_order(problems.take_all(), c.origin));
  return c;
}

}  // namespace

std::string DaemonConfig::endpoint_file() const {
  return (fs::path(engine.state_dir) / "endpoint").string();
}

tl::expected<DaemonConfig, ConfigProblems> parse_daemon_config(std::string_view text,
                                                               const std::string& origin,
                                                               const DaemonOverrides& overrides) {
  auto doc = TomlTable::parse_string(text, origin);
  if (!doc) return tl::unexpected(ConfigProblems{std::move(doc.error())});
  return parse(*doc, overrides);
}

tl::expected<DaemonConfig, ConfigProblems> load_daemon_config(const std::string& path,
                                                              const DaemonOverrides& overrides) {
  std::error_code ec;
  if (fs::is_directory(path, ec))
    return tl::unexpected(ConfigProblems{Error{
        ErrorCode::kInvalidArgument, path + ": cannot read the configuration: it is a folder"}});
  auto text = read_text(path);
  if (!text)
    return tl::unexpected(ConfigProblems{Error{
        ErrorCode::kInvalidArgument, path + ": cannot read the configuration: no such file"}});
  return parse_daemon_config(*text, path, overrides);
}

bool loopback_address(const std::string& a) {
  if (a == "localhost") return true;
  unsigned char buf[16];
  if (::inet_pton(AF_INET, a.c_str(), buf) == 1) return buf[0] == 127;
  if (::inet_pton(AF_INET6, a.c_str(), buf) != 1) return false;
  static constexpr unsigned char kLoopback6[16] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1};
  return std::equal(std::begin(buf), std::end(buf), std::begin(kLoopback6));
}

std::string describe(const DaemonConfig& c) {
  const engine::EngineOptions& e = c.engine;
  std::string out;
  auto line = [&out](std::string_view what, const std::string& text) {
    out += fmt::format("  {:<11} {}\n", what, text);
  };
  std::error_code ec;
  line("listen", endpoint_url(c.listen, c.port) +
                     (c.port == 0 ? " (port 0: a free port, see <state_dir>/endpoint)" : ""));
  line("state dir",
       e.state_dir + (fs::exists(e.state_dir, ec) ? "" : " (absent: created at start)"));
  line("token", c.token_file + (fs::exists(c.token_file, ec) ? "" : " (absent: created at start)"));
  line("read token", c.read_token_file +
                         (fs::exists(c.read_token_file, ec) ? "" : " (absent: created at start)"));
  if (!c.host_names.empty()) {
    std::string names;
    for (const std::string& n : c.host_names)
      names += (names.empty() ? "" : ", ") + n;
    line("host names", names + " (besides localhost and the listen address)");
  }
  line("store", fmt::format("{} (retention {}, reserve {} MB)", e.store_path,
                            store::to_string(e.store.retention), e.store.reserve_bytes >> 20));
  line("instrument", fmt::format("{} from {} (sha256 {})", e.instrument_name, c.instrument_path,
                                 e.instrument_config_hash.substr(0, 16)));
  std::string axes;
  for (const auto& a : e.instrument.axes) {
    if (!axes.empty()) axes += fmt::format("\n  {:<11} ", "");
    axes += fmt::format("{}: {} {}", a.name, a.driver->kind(), a.driver->describe());
    axes += a.motion.continuous ? ", continuous"
                                : fmt::format(", [{}, {}] deg", a.motion.min_deg, a.motion.max_deg);
  }
  line("axes", axes.empty() ? "none" : axes);
  line("light", e.instrument.light ? e.instrument.light->serial.path : "none");
  line("camera", e.instrument.camera
                     ? fmt::format("{}, frame timeout {} ms", e.instrument.camera->describe(),
                                   e.instrument.camera->timeout.count())
                     : "none");
  line("run",
       fmt::format("{} attempts per target, calibration valid {:.4g} days, {}resume on "
                   "start, {}home on start",
                   e.target_attempts, static_cast<double>(e.calibration_validity.count()) / 86400.0,
                   e.resume_on_start ? "" : "no ", e.home_on_start ? "" : "no "));
  const calibration::WhiteCertificate& w = e.calibration_procedure.white.certificate;
  const calibration::WhiteCertificate none;
  const bool configured = w.table || w.reflectance_factor != none.reflectance_factor ||
                          w.reflectance_factor_sigma > 0 || !w.serial.empty() ||
                          !w.certificate_date.empty();
  line("white std", w.describe() + (configured ? ""
                                               : " (the default: no certificate configured "
                                                 "in [daemon.calibration.white_standard])"));
  line("log level", c.log_level);
  return out;
}

}  // namespace gonio::api
