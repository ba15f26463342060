// CameraConfig: the [camera] table of the instrument configuration, as data (opening the
// camera it names is camera_open.h).
//
//   [camera]
//   socket = "/tmp/gonio-sim/camera"   # gonio-sim's camera: PREFIX.control, PREFIX.stream
//   # usb = "serial:S123"              # or a real camera by u3v::UsbSelector (exactly one)
//   timeout_ms = 1000                  # a grab waits exposure + this for its frame
//   exposure_us = 10000                # optional settings applied when the camera opens
//   gain_db = 0
//   black_level = 16
//   pixel_format = "Mono12"
//   [camera.datasheet]                 # the sensor's data sheet (SensorDatasheet), optional
//   conversion_gain_e_per_dn = 2.5
//
// The optional settings are checked here only for sanity (finite, positive exposure); the
// camera checks them against its own ranges when they are applied, and that error names
// the feature and the bound.
#pragma once

#include <chrono>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "gonio/common/error.h"
#include "gonio/common/image.h"
#include "gonio/common/toml_reader.h"

namespace gonio::drivers {

// The sensor as its data sheet states it: what a run without a sensor calibration plans its
// HDR brackets and weights its merge with (engine/nominal_sensor.h). Nothing here is
// measured; a sensor calibration replaces all of it. The defaults are the reference camera's
// (docs/reference.md §1.7), which gonio-sim's is.
struct SensorDatasheet {
  // In the DN of the ADC (adc_bits), at 0 dB.
  double conversion_gain_e_per_dn = 2.5;
  double read_noise_e = 5;
  double dark_current_e_per_s = 10;
  double full_well_e = 10000;
  int adc_bits = 12;
  // The saturation level stated to the merge is this fraction of the full well above the
  // black level: a nominal well is not a measured plateau, so keep clear of it.
  double saturation_fraction = 0.99;

  // Every field in its domain; the message names it, its value and the bound.
  Result<void> validate() const;
};

struct CameraConfig {
  enum class Kind { kSocket, kUsb };
  Kind kind = Kind::kSocket;
  std::string socket_prefix;  // kSocket: PREFIX.control and PREFIX.stream
  std::string usb_selector;   // kUsb
  std::chrono::milliseconds timeout{1000};
  std::optional<double> exposure_us;
  std::optional<double> gain_db;
  std::optional<double> black_level;
  std::optional<PixelFormat> pixel_format;
  SensorDatasheet datasheet;  // [camera.datasheet]

  std::string describe() const;  // "socket /tmp/gonio-sim/camera" or "usb serial:S123"
};

// Keys read by other layers may be passed in `other_keys`.
Result<CameraConfig> parse_camera_config(const TomlTable& table,
                                         std::span<const std::string_view> other_keys = {});

}  // namespace gonio::drivers
