#include "gonio/drivers/camera_config.h"

#include <cmath>
#include <tuple>
#include <utility>

#include "gonio/drivers/config_checks.h"

namespace gonio::drivers {

std::string CameraConfig::describe() const {
  return kind == Kind::kSocket ? "socket " + socket_prefix : "usb \"" + usb_selector + "\"";
}

namespace {

Result<std::optional<double>> optional_number(const TomlTable& t, std::string_view key, double lo,
                                              double hi) {
  if (!t.contains(key)) return std::optional<double>();
  auto v = t.number(key);
  if (!v) return make_error(std::move(v).error());
  if (!std::isfinite(*v) || *v < lo || *v > hi)
    return make_error(ErrorCode::kInvalidArgument, "{} = {}: must be within {} … {}", t.where(key),
                      *v, lo, hi);
  return std::optional<double>(*v);
}

// [camera.datasheet]: each key within the bounds validate() holds it to, named with file:line.
Result<SensorDatasheet> parse_datasheet(const TomlTable& t) {
  GONIO_TRY(t.expect_only({"conversion_gain_e_per_dn", "read_noise_e", "dark_current_e_per_s",
                           "full_well_e", "adc_bits", "saturation_fraction"}));
  SensorDatasheet d;
  for (auto [key, out, lo, hi] :
       {std::tuple{"conversion_gain_e_per_dn", &d.conversion_gain_e_per_dn, 1e-3, 1e4},
        std::tuple{"read_noise_e", &d.read_noise_e, 0.0, 1e4},
        std::tuple{"dark_current_e_per_s", &d.dark_current_e_per_s, 0.0, 1e9},
        std::tuple{"full_well_e", &d.full_well_e, 1.0, 1e9},
        std::tuple{"saturation_fraction", &d.saturation_fraction, 0.01, 1.0}}) {
    auto v = t.number_in(key, *out, lo, hi);
    if (!v) return make_error(std::move(v).error());
    *out = *v;
  }
  auto bits = t.integer_in("adc_bits", d.adc_bits, 8, 16);
  if (!bits) return make_error(std::move(bits).error());
  d.adc_bits = static_cast<int>(*bits);
  return d;
}

}  // namespace

Result<void> SensorDatasheet::validate() const {
  for (const auto& [name, v] : {std::pair{"conversion_gain_e_per_dn", conversion_gain_e_per_dn},
                                std::pair{"full_well_e", full_well_e}}) {
    if (!(std::isfinite(v) && v > 0))
      return make_error(ErrorCode::kInvalidArgument, "sensor datasheet: {} = {}: must be > 0", name,
                        v);
  }
  for (const auto& [name, v] : {std::pair{"read_noise_e", read_noise_e},
                                std::pair{"dark_current_e_per_s", dark_current_e_per_s}}) {
    if (!(std::isfinite(v) && v >= 0))
      return make_error(ErrorCode::kInvalidArgument, "sensor datasheet: {} = {}: must be ≥ 0", name,
                        v);
  }
  if (adc_bits < 8 || adc_bits > 16)
    return make_error(ErrorCode::kInvalidArgument,
                      "sensor datasheet: adc_bits = {}: must be within 8 … 16", adc_bits);
  if (!(saturation_fraction > 0 && saturation_fraction <= 1))
    return make_error(ErrorCode::kInvalidArgument,
                      "sensor datasheet: saturation_fraction = {}: must be within (0, 1]",
                      saturation_fraction);
  return {};
}

Result<CameraConfig> parse_camera_config(const TomlTable& t,
                                         std::span<const std::string_view> other_keys) {
  GONIO_TRY(detail::check_keys(t,
                               {"socket", "usb", "timeout_ms", "exposure_us", "gain_db",
                                "black_level", "pixel_format", "datasheet"},
                               other_keys));
  CameraConfig c;
  const bool socket = t.contains("socket"), usb = t.contains("usb");
  if (socket == usb)
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: [{}] needs exactly one of socket = \"PATH_PREFIX\" (gonio-sim) and "
                      "usb = \"SELECTOR\" (a real camera){}",
                      t.origin(), t.path(), socket ? ", not both" : "");
  if (socket) {
    auto s = t.string("socket");
    if (!s) return make_error(std::move(s).error());
    if (s->empty())
      return make_error(ErrorCode::kInvalidArgument, "{} = \"\": needs a path prefix",
                        t.where("socket"));
    c.kind = CameraConfig::Kind::kSocket;
    c.socket_prefix = *s;
  } else {
    auto s = t.string("usb");
    if (!s) return make_error(std::move(s).error());
    c.kind = CameraConfig::Kind::kUsb;
    c.usb_selector = *s;
  }
  auto timeout = t.integer_in("timeout_ms", c.timeout.count(), 1, 600000);
  if (!timeout) return make_error(std::move(timeout).error());
  c.timeout = std::chrono::milliseconds(*timeout);
  auto exposure = optional_number(t, "exposure_us", 1e-3, 1e9);
  if (!exposure) return make_error(std::move(exposure).error());
  c.exposure_us = *exposure;
  auto gain = optional_number(t, "gain_db", -100, 100);
  if (!gain) return make_error(std::move(gain).error());
  c.gain_db = *gain;
  auto black = optional_number(t, "black_level", 0, 65535);
  if (!black) return make_error(std::move(black).error());
  c.black_level = *black;
  if (t.contains("pixel_format")) {
    auto name = t.string("pixel_format");
    if (!name) return make_error(std::move(name).error());
    auto format = parse_pixel_format(*name);
    if (!format)
      return make_error(ErrorCode::kInvalidArgument, "{}: {}", t.where("pixel_format"),
                        format.error().message);
    c.pixel_format = *format;
  }
  auto datasheet_table = t.table_or_empty("datasheet");
  if (!datasheet_table) return make_error(std::move(datasheet_table).error());
  auto datasheet = parse_datasheet(*datasheet_table);
  if (!datasheet) return make_error(std::move(datasheet).error());
  c.datasheet = *datasheet;
  return c;
}

}  // namespace gonio::drivers
