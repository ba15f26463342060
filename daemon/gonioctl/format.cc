// gonioctl's human output (format.h).
#include "format.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

namespace gonio::gonioctl {
namespace {

using nlohmann::json;

const json& member(const json& j, std::string_view key) {
  static const json kNull;
  if (!j.is_object()) return kNull;
  const auto it = j.find(key);
  return it != j.end() ? *it : kNull;
}
std::optional<double> number(const json& j, std::string_view key) {
  const json& v = member(j, key);
  if (!v.is_number()) return std::nullopt;
  return v.get<double>();
}
// A string field as it is; a number or boolean as JSON writes it; else `missing`.
std::string text(const json& j, std::string_view key, std::string_view missing = "?") {
  const json& v = member(j, key);
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number() || v.is_boolean()) return v.dump();
  return std::string(missing);
}
std::string num(const json& j, std::string_view key) {
  const auto v = number(j, key);
  return v ? fmt::format("{:g}", *v) : "?";
}
int count(const json& j, std::string_view key) {
  const auto v = number(j, key);
  return v && std::isfinite(*v) ? static_cast<int>(*v) : 0;
}

std::string angles(double ti, double pi, double to, double po) {
  return fmt::format("θ_i {:g} φ_i {:g} θ_o {:g} φ_o {:g}", ti, pi, to, po);
}

int percent(const Progress& p) {
  if (p.targets <= 0) return 0;
  const double f = static_cast<double>(p.done + p.failed) / static_cast<double>(p.targets);
  return static_cast<int>(std::floor(100.0 * std::clamp(f, 0.0, 1.0)));
}

// Left-aligned columns: each as wide as its widest cell (by display width).
std::string table(const std::vector<std::vector<std::string>>& rows) {
  std::vector<std::size_t> widths;
  for (const auto& row : rows) {
    widths.resize(std::max(widths.size(), row.size()), 0);
    for (std::size_t c = 0; c < row.size(); ++c)
      widths[c] = std::max(widths[c], display_width(row[c]));
  }
  std::string out;
  for (const auto& row : rows) {
    std::string line;
    for (std::size_t c = 0; c < row.size(); ++c) {
      line += row[c];
      if (c + 1 < row.size()) line += std::string(widths[c] - display_width(row[c]) + 2, ' ');
    }
    line.erase(line.find_last_not_of(' ') + 1);
    out += line + "\n";
  }
  return out;
}

}  // namespace

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--";
  const auto s = static_cast<long long>(std::llround(seconds));
  if (s < 60) return fmt::format("{}s", s);
  if (s < 3600) return fmt::format("{}m{:02}s", s / 60, s % 60);
  if (s < 86400) return fmt::format("{}h{:02}m", s / 3600, (s % 3600) / 60);
  return fmt::format("{}d{:02}h", s / 86400, (s % 86400) / 3600);
}

std::size_t display_width(std::string_view utf8) {
  std::size_t n = 0;
  for (const char c : utf8)
    if ((static_cast<unsigned char>(c) & 0xC0) != 0x80) ++n;  // not a continuation byte
  return n;
}

std::string fit_width(std::string_view text, std::size_t width) {
  std::size_t columns = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if ((static_cast<unsigned char>(text[i]) & 0xC0) == 0x80) continue;
    if (columns == width) return std::string(text.substr(0, i));
    ++columns;
  }
  return std::string(text);
}

std::string progress_bar(double fraction, std::size_t cells) {
  if (!std::isfinite(fraction)) fraction = 0;
  fraction = std::clamp(fraction, 0.0, 1.0);
  const double exact = fraction * static_cast<double>(cells);
  const auto full = static_cast<std::size_t>(std::floor(exact));
  std::string bar = "[" + std::string(full, '=');
  std::size_t used = full;
  if (full < cells && exact > static_cast<double>(full)) {
    bar += '>';
    ++used;
  }
  return bar + std::string(cells - used, ' ') + "]";
}

Progress progress_of(const json& status) {
  Progress p;
  p.state = text(status, "state");
  const json& run = member(status, "run");
  if (run.is_object()) {
    p.has_run = true;
    p.run = count(run, "id");
    p.sample = text(run, "sample", "");
    p.targets = count(run, "targets");
    p.done = count(run, "done");
    p.failed = count(run, "failed");
    p.elapsed_s = number(run, "elapsed_s").value_or(-1);
    p.eta_s = number(run, "eta_s").value_or(-1);
    const json& current = member(run, "current");
    if (current.is_object()) {
      p.has_current = true;
      p.target = count(current, "target");
      p.stage = text(current, "stage", "");
      p.theta_i = number(current, "theta_i").value_or(0);
      p.phi_i = number(current, "phi_i").value_or(0);
      p.theta_o = number(current, "theta_o").value_or(0);
      p.phi_o = number(current, "phi_o").value_or(0);
    }
  }
  if (const json& w = member(status, "waiting"); w.is_object()) p.waiting = text(w, "message");
  if (const json& s = member(status, "suspended"); s.is_object()) p.suspended = text(s, "reason");
  if (const json& f = member(status, "fault"); f.is_string()) p.fault = f.get<std::string>();
  return p;
}

namespace {
// What is unusual: the state when a run is not running, a request, a suspension, a fault.
std::string condition(const Progress& p) {
  std::string s;
  if (p.has_run && p.state != "running") s += " " + p.state;
  if (!p.waiting.empty()) s += " — waiting: " + p.waiting;
  if (!p.suspended.empty()) s += " — suspended: " + p.suspended;
  if (!p.fault.empty()) s += " — fault: " + p.fault;
  return s;
}
}  // namespace

std::string progress_bar_line(const Progress& p, std::size_t width) {
  if (!p.has_run)
    return fit_width(fmt::format("goniod {}: no run{}", p.state, condition(p)), width);
  const double fraction =
      p.targets > 0 ? static_cast<double>(p.done + p.failed) / static_cast<double>(p.targets) : 0;
  std::string line =
      fmt::format("run {} {} {}/{} {}% ETA {}", p.run, progress_bar(fraction, 20),
                  p.done + p.failed, p.targets, percent(p), format_duration(p.eta_s));
  if (p.failed > 0) line += fmt::format(" ({} failed)", p.failed);
  if (p.has_current)
    line += fmt::format("  θi {:g} φi {:g} θo {:g} φo {:g} {}", p.theta_i, p.phi_i, p.theta_o,
                        p.phi_o, p.stage);
  line += condition(p);
  return fit_width(line, width);
}

std::string progress_log_line(const Progress& p) {
  if (!p.has_run) return fmt::format("goniod {}: no run{}", p.state, condition(p));
  std::string line = fmt::format("run {}: {}/{} done, {} failed ({}%), ETA {}", p.run, p.done,
                                 p.targets, p.failed, percent(p), format_duration(p.eta_s));
  if (p.has_current)
    line += fmt::format(", target {} {} {}", p.target,
                        angles(p.theta_i, p.phi_i, p.theta_o, p.phi_o), p.stage);
  line += ", " + p.state;
  if (!p.waiting.empty()) line += " — waiting: " + p.waiting;
  if (!p.suspended.empty()) line += " — suspended: " + p.suspended;
  if (!p.fault.empty()) line += " — fault: " + p.fault;
  return line;
}

std::string joints_text(const json& joints) {
  return fmt::format("light {} detector {} tilt {} azimuth {}", num(joints, "light"),
                     num(joints, "detector"), num(joints, "tilt"), num(joints, "azimuth"));
}

std::string status_text(const json& status, std::string_view url) {
  std::string out =
      fmt::format("goniod at {}: {} since {}", url, text(status, "state"), text(status, "since"));
  const json& homed = member(status, "homed");
  if (homed.is_boolean()) out += homed.get<bool>() ? ", homed" : ", not homed";
  const json& calibration = member(status, "calibration");
  out += calibration.is_string() ? ", calibration " + calibration.get<std::string>().substr(0, 12)
                                 : ", no calibration";
  out += "\n";
  const json& run = member(status, "run");
  if (run.is_object()) {
    out +=
        fmt::format("run {} ({}): {}/{} targets done, {} failed, elapsed {}, ETA {}\n",
                    text(run, "id"), text(run, "sample"), text(run, "done"), text(run, "targets"),
                    text(run, "failed"), format_duration(number(run, "elapsed_s").value_or(-1)),
                    format_duration(number(run, "eta_s").value_or(-1)));
    const json& c = member(run, "current");
    if (c.is_object()) {
      out += fmt::format("  target {}: θ_i {} φ_i {} θ_o {} φ_o {}, stage {}", text(c, "target"),
                         num(c, "theta_i"), num(c, "phi_i"), num(c, "theta_o"), num(c, "phi_o"),
                         text(c, "stage"));
      if (member(c, "joints").is_object())
        out += " (joints " + joints_text(member(c, "joints")) + ")";
      out += "\n";
    }
  } else {
    out += "no run\n";
  }
  const json& queue = member(status, "queue");
  if (queue.is_array()) {
    for (const json& q : queue)
      out += fmt::format("queued: run {} ({}, {} targets, submitted {})\n", text(q, "run"),
                         text(q, "sample"), text(q, "targets"), text(q, "submitted"));
  }
  if (const json& w = member(status, "waiting"); w.is_object())
    out += fmt::format("waiting for the operator since {} ({}, {}): {}\n", text(w, "since"),
                       text(w, "id"), text(w, "what"), text(w, "message"));
  if (const json& s = member(status, "suspended"); s.is_object()) {
    const json& a = member(s, "auto_resume");
    out += fmt::format("suspended since {}: {}{}\n", text(s, "since"), text(s, "reason"),
                       a.is_boolean() && a.get<bool>() ? " (resumes by itself when it clears)"
                                                       : " (`gonioctl resume` when it is fixed)");
  }
  if (const json& f = member(status, "fault"); f.is_string() && !f.get<std::string>().empty())
    out += fmt::format("fault: {} (`gonioctl reset` once the instrument was checked)\n",
                       f.get<std::string>());
  return out;
}

std::string devices_text(const json& answer) {
  std::vector<std::vector<std::string>> rows = {
      {"NAME", "KIND", "VENDOR", "MODEL", "SERIAL", "FIRMWARE", "POSITION", "HOMED", "STATE"}};
  const json& devices = member(answer, "devices");
  if (devices.is_array()) {
    for (const json& d : devices) {
      const json& homed = member(d, "homed");
      rows.push_back({text(d, "name"), text(d, "kind"), text(d, "vendor", "-"),
                      text(d, "model", "-"), text(d, "serial", "-"), text(d, "firmware", "-"),
                      number(d, "position_deg") ? num(d, "position_deg") + "°" : "-",
                      homed.is_boolean() ? (homed.get<bool>() ? "yes" : "no") : "-",
                      text(d, "state")});
    }
  }
  return table(rows);
}

std::string runs_text(const json& answer) {
  const json& runs = member(answer, "runs");
  if (!runs.is_array() || runs.empty()) return "no runs\n";
  std::vector<std::vector<std::string>> rows = {
      {"RUN", "STATE", "SAMPLE", "DONE", "FAILED", "CREATED", "FINISHED"}};
  for (const json& r : runs) {
    rows.push_back({text(r, "id"), text(r, "state"), text(r, "sample"),
                    fmt::format("{}/{}", text(r, "done"), text(r, "targets")), text(r, "failed"),
                    text(r, "created", "-"), text(r, "finished", "-")});
  }
  return table(rows);
}

std::string run_text(const json& r) {
  std::string out =
      fmt::format("run {} ({}): {}\n", text(r, "id"), text(r, "uuid"), text(r, "state"));
  out += fmt::format("sample {}, operator {}\n", text(r, "sample"), text(r, "operator"));
  out += fmt::format("targets: {}/{} done, {} failed\n", text(r, "done"), text(r, "targets"),
                     text(r, "failed"));
  const json& cal = member(r, "calibration");
  out += fmt::format("calibration: {}\n", cal.is_string() ? cal.get<std::string>() : "none");
  out += fmt::format("created {}, started {}, finished {}\n", text(r, "created", "-"),
                     text(r, "started", "-"), text(r, "finished", "-"));
  const json& targets = member(r, "target_list");
  if (targets.is_array()) {
    std::vector<std::vector<std::string>> rows = {
        {"INDEX", "STATE", "ATTEMPTS", "θ_i", "φ_i", "θ_o", "φ_o", "COMMITTED", "ERROR"}};
    for (const json& t : targets)
      rows.push_back({text(t, "index"), text(t, "state"), text(t, "attempts"), num(t, "theta_i"),
                      num(t, "phi_i"), num(t, "theta_o"), num(t, "phi_o"),
                      text(t, "committed", "-"), text(t, "error", "")});
    out += table(rows);
  }
  return out;
}

std::string submit_text(const json& s) {
  std::string out = fmt::format("run {} submitted: {} targets, {} unreachable, estimated {}\n",
                                text(s, "run"), text(s, "targets"), text(s, "unreachable"),
                                format_duration(number(s, "estimate_s").value_or(-1)));
  const auto position = number(s, "queue_position");
  if (position && *position == 0)
    out += "it starts now\n";
  else if (position)
    out += fmt::format("queued at position {:g}\n", *position);
  const std::string report = text(s, "unreachable_report", "");
  if (!report.empty()) out += report + (report.back() == '\n' ? "" : "\n");
  return out;
}

std::string fit_text(const json& f) {
  std::string out = fmt::format("model {}\n", text(f, "model"));
  const json& params = member(f, "params");
  const json& stderr_ = member(f, "stderr");
  const json& systematic = member(f, "stderr_systematic");
  const json& total = member(f, "stderr_total");
  if (params.is_object()) {
    // With a systematic term: the total, then its statistical and systematic parts.
    std::vector<std::vector<std::string>> rows;
    for (auto it = params.begin(); it != params.end(); ++it) {
      const json& e = member(stderr_, it.key());
      const json& sys = member(systematic, it.key());
      const json& all = member(total, it.key());
      std::string error;
      if (e.is_number() && sys.is_number() && all.is_number()) {
        error = fmt::format("± {:.2g} (statistical {:.2g}, systematic {:.2g})", all.get<double>(),
                            e.get<double>(), sys.get<double>());
      } else if (e.is_number()) {
        error = fmt::format("± {:.2g}", e.get<double>());
      }
      rows.push_back({"  " + it.key(),
                      it->is_number() ? fmt::format("{:.6g}", it->get<double>()) : it->dump(),
                      error});
    }
    out += table(rows);
  }
  const json& m = member(f, "metrics");
  if (m.is_object())
    out += fmt::format("n {}, rmse {}, log_rmse {}, max_rel_err {}, bic {}\n", text(m, "n"),
                       num(m, "rmse"), num(m, "log_rmse"), num(m, "max_rel_err"), num(m, "bic"));
  if (number(f, "time_s")) out += fmt::format("time {} s\n", num(f, "time_s"));
  const json& term = member(f, "termination");
  if (term.is_string()) out += fmt::format("termination {}\n", term.get<std::string>());
  if (const json& note = member(f, "stderr_note"); note.is_string())
    out += fmt::format("standard errors: {}\n", note.get<std::string>());
  if (const json& sel = member(f, "selection"); sel.is_object())
    out += fmt::format("chosen: {}\n", text(sel, "reason"));
  if (const json& notes = member(f, "notes"); notes.is_array())
    for (const json& n : notes)
      if (n.is_string()) out += fmt::format("note: {}\n", n.get<std::string>());
  return out;
}

std::string capture_text(const json& c) {
  return fmt::format(
      "frame {}×{} at {} µs, {}: DN min {} max {} mean {}, {} saturated, monitor {} A\n",
      text(c, "width"), text(c, "height"), num(c, "exposure_us"), text(c, "utc"), num(c, "min_dn"),
      num(c, "max_dn"), num(c, "mean_dn"), text(c, "saturated"), num(c, "monitor_a"));
}

}  // namespace gonio::gonioctl
