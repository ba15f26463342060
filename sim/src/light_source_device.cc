#include "gonio/sim/light_source_device.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <numbers>

#include "gonio/sim/counter_rng.h"

namespace gonio::sim {

namespace scpi = gonio::drivers::scpi;

namespace {

constexpr std::size_t kErrorQueueSize = 16;
// From this many warm-up time constants after switching on, the lamp is at its set point.
constexpr double kWarmAfterTimeConstants = 20;

std::optional<bool> on_off(std::string_view p) {
  if (scpi::keyword_matches(p, "ON") || p == "1") return true;
  if (scpi::keyword_matches(p, "OFF") || p == "0") return false;
  return std::nullopt;
}

std::optional<double> number(std::string_view p) {
  const std::string text(p);
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

}  // namespace

Result<LightSourcePhysics> parse_light_source_physics(const TomlTable& table,
                                                      std::span<const std::string_view> other_keys) {
  static constexpr std::string_view kKeys[] = {
      "warmup_s",         "drift_amplitude",      "drift_period_s", "drift_phase", "nominal_output_w",
      "monitor_fraction", "responsivity_a_per_w", "noise_rel",      "seed",        "identity"};
  for (const std::string& key : table.keys()) {
    if (std::find(std::begin(kKeys), std::end(kKeys), key) != std::end(kKeys)) continue;
    if (std::find(other_keys.begin(), other_keys.end(), key) != other_keys.end()) continue;
    std::string list;
    for (auto k : kKeys) list += (list.empty() ? "" : ", ") + std::string(k);
    return make_error(ErrorCode::kInvalidArgument, "{}: unknown key (known keys: {})",
                      table.where(key), list);
  }
  LightSourcePhysics p;
  auto positive = [&](std::string_view key, double* out) -> Result<void> {
    auto v = table.number_or(key, *out);
    if (!v) return make_error(std::move(v).error());
    if (!(*v > 0) || !std::isfinite(*v))
      return make_error(ErrorCode::kInvalidArgument, "{} = {}: must be > 0", table.where(key), *v);
    *out = *v;
    return {};
  };
  auto within = [&](std::string_view key, double lo, double hi, double* out) -> Result<void> {
    auto v = table.number_in(key, *out, lo, hi);
    if (!v) return make_error(std::move(v).error());
    *out = *v;
    return {};
  };
  GONIO_TRY(positive("warmup_s", &p.warmup_s));
  GONIO_TRY(within("drift_amplitude", 0, 0.5, &p.drift_amplitude));
  GONIO_TRY(positive("drift_period_s", &p.drift_period_s));
  GONIO_TRY(within("drift_phase", -2 * std::numbers::pi, 2 * std::numbers::pi, &p.drift_phase));
  GONIO_TRY(positive("nominal_output_w", &p.nominal_output_w));
  GONIO_TRY(within("monitor_fraction", 1e-9, 1, &p.monitor_fraction));
  GONIO_TRY(positive("responsivity_a_per_w", &p.responsivity_a_per_w));
  GONIO_TRY(within("noise_rel", 0, 0.1, &p.noise_rel));
  auto seed = table.integer_in("seed", 1, 0, std::numeric_limits<std::int64_t>::max());
  if (!seed) return make_error(std::move(seed).error());
  p.seed = static_cast<std::uint64_t>(*seed);
  auto identity = table.string_or("identity", p.identity);
  if (!identity) return make_error(std::move(identity).error());
  if (std::count(identity->begin(), identity->end(), ',') != 3)
    return make_error(ErrorCode::kInvalidArgument,
                      "{} = \"{}\": must be \"maker,model,serial,version\"", table.where("identity"),
                      *identity);
  p.identity = *identity;
  return p;
}

LightSourceDevice::LightSourceDevice(int master_fd, std::string port_name, const SimClock& clock,
                                     LightSourcePhysics physics, MonitorNoiseKey noise_key)
    : LineDevice(master_fd, std::move(port_name)),
      clock_(clock),
      physics_(std::move(physics)),
      noise_key_(std::move(noise_key)) {}

LightSourceDevice::~LightSourceDevice() { stop(); }

double LightSourceDevice::relative_output_locked(double t) const {
  if (!lamp_on_) return 0;
  const double since = std::max(0.0, t - on_since_) / physics_.warmup_s;
  const double warm = since >= kWarmAfterTimeConstants ? 1.0 : 1 - std::exp(-since);
  const double drift =
      physics_.drift_amplitude *
      std::sin(2 * std::numbers::pi * t / physics_.drift_period_s + physics_.drift_phase);
  return power_percent_ / 100 * warm * (1 + drift);
}

double LightSourceDevice::relative_output() const {
  std::lock_guard lock(mutex_);
  return relative_output_locked(clock_.now());
}

bool LightSourceDevice::lamp_on() const {
  std::lock_guard lock(mutex_);
  return lamp_on_;
}

bool LightSourceDevice::shutter_open() const {
  std::lock_guard lock(mutex_);
  return shutter_open_;
}

double LightSourceDevice::power_percent() const {
  std::lock_guard lock(mutex_);
  return power_percent_;
}

double LightSourceDevice::monitor_current_noiseless() const {
  std::lock_guard lock(mutex_);
  return physics_.responsivity_a_per_w * physics_.monitor_fraction * physics_.nominal_output_w *
         relative_output_locked(clock_.now());
}

std::size_t LightSourceDevice::error_count() const {
  std::lock_guard lock(mutex_);
  return errors_.size();
}

void LightSourceDevice::push_error_locked(int code, std::string_view text) {
  if (errors_.size() >= kErrorQueueSize) {
    errors_.back() = {scpi::kQueueOverflow, "Queue overflow"};
    return;
  }
  errors_.push_back({code, std::string(text)});
}

std::optional<std::string> LightSourceDevice::handle_line(std::string_view line) {
  const scpi::CommandLine command = scpi::split_command(line);
  const std::string& h = command.header;
  const std::string& p = command.parameter;
  std::lock_guard lock(mutex_);
  auto answer = [](std::string text) { return std::optional<std::string>(text + "\n"); };
  auto illegal = [&]() -> std::optional<std::string> {
    push_error_locked(p.empty() ? scpi::kMissingParameter : scpi::kIllegalParameterValue,
                      p.empty() ? "Missing parameter" : "Illegal parameter value");
    return std::nullopt;
  };
  // Queries take no parameter; one given is ignored.
  if (scpi::header_matches(h, "*IDN?")) return answer(physics_.identity);
  if (scpi::header_matches(h, "*RST")) {
    lamp_on_ = false;
    shutter_open_ = false;
    power_percent_ = 100;
    return std::nullopt;
  }
  if (scpi::header_matches(h, "OUTPut") || scpi::header_matches(h, "OUTPut:STATe")) {
    const auto on = on_off(p);
    if (!on) return illegal();
    if (*on && !lamp_on_) on_since_ = clock_.now();
    lamp_on_ = *on;
    return std::nullopt;
  }
  if (scpi::header_matches(h, "OUTPut?") || scpi::header_matches(h, "OUTPut:STATe?"))
    return answer(lamp_on_ ? "1" : "0");
  if (scpi::header_matches(h, "SHUTter")) {
    if (scpi::keyword_matches(p, "OPEN")) {
      shutter_open_ = true;
    } else if (scpi::keyword_matches(p, "CLOSe")) {
      shutter_open_ = false;
    } else {
      return illegal();
    }
    return std::nullopt;
  }
  if (scpi::header_matches(h, "SHUTter?")) return answer(shutter_open_ ? "OPEN" : "CLOSED");
  if (scpi::header_matches(h, "SOURce:POWer")) {
    const auto v = number(p);
    if (!v || *v < 0 || *v > 100) return illegal();
    power_percent_ = *v;
    return std::nullopt;
  }
  if (scpi::header_matches(h, "SOURce:POWer?")) return answer(fmt::format("{}", power_percent_));
  if (scpi::header_matches(h, "MEASure:MONitor?")) {
    const std::uint64_t key = noise_key_ ? noise_key_() : readings_++;
    const double n = counter_rng::Stream(physics_.seed, key, kMonitorStream).normal();
    const double current = physics_.responsivity_a_per_w * physics_.monitor_fraction *
                           physics_.nominal_output_w * relative_output_locked(clock_.now()) *
                           (1 + physics_.noise_rel * n);
    return answer(fmt::format("{:.6e}", current));
  }
  if (scpi::header_matches(h, "SYSTem:ERRor?") || scpi::header_matches(h, "SYSTem:ERRor:NEXT?")) {
    if (errors_.empty()) return answer(scpi::format_error_entry({scpi::kNoError, "No error"}));
    const scpi::ErrorEntry entry = errors_.front();
    errors_.pop_front();
    return answer(scpi::format_error_entry(entry));
  }
  push_error_locked(scpi::kUndefinedHeader, "Undefined header");
  return std::nullopt;
}

}  // namespace gonio::sim
