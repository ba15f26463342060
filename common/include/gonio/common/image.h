// What a camera delivers, as data: the pixel formats gonio acquires in, a region of the
// sensor, and a frame with the metadata of what the camera actually did.
//
// These types are shared by the camera drivers (which fill them), the radiometric
// calibration and the pipeline (which read them), the store (which keeps frames) and the
// simulator (which renders them), so they live here rather than in any one of those modules.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "gonio/common/error.h"

namespace gonio {

// The PFNC formats gonio acquires in; the values are PFNC's.
enum class PixelFormat : std::uint32_t {
  kMono8 = 0x01080001,
  kMono12 = 0x01100005,  // 12 significant bits, unpacked in 16-bit little-endian words
  kMono16 = 0x01100007,
};
std::string_view to_string(PixelFormat format);  // "Mono8", "Mono12", "Mono16"
Result<PixelFormat> parse_pixel_format(std::string_view name);
int significant_bits(PixelFormat format);  // 8, 12, 16

// A region of the sensor in sensor pixels: its top-left corner and its size.
struct Roi {
  int x = 0, y = 0, width = 0, height = 0;
  bool operator==(const Roi&) const = default;
};

// What a camera allows for its region along one direction, as GenICam describes it with the
// Min and Inc of Width and OffsetX (or Height and OffsetY): a size of size_min + k·size_inc, an
// offset of offset_min + k·offset_inc, offset + size within the sensor's `extent` pixels.
struct RoiSpan {
  int extent = 0;
  int size_min = 1, size_inc = 1;
  int offset_min = 0, offset_inc = 1;
  bool operator==(const RoiSpan&) const = default;

  // The largest size the rule allows within the extent.
  int size_max() const;
};

// The region rules of a camera (Camera::roi_limits()): x for Width/OffsetX, y for
// Height/OffsetY.
struct RoiLimits {
  RoiSpan x, y;
  bool operator==(const RoiLimits&) const = default;

  // The rules along one direction: the whole sensor, any size and offset.
  static RoiLimits any(int width, int height);

  // Whether the rules are usable: positive increments, a minimum size the sensor holds.
  Result<void> validate() const;
  // Whether `roi` is one the camera takes; the error names the feature and the rule broken.
  Result<void> check(const Roi& roi) const;
  // The smallest region the camera takes that holds the pixels [u0, u1) × [v0, v1) (in
  // sensor pixels, fractions rounded outwards), clipped to the sensor: where the clipped box
  // cannot be held whole (a minimum offset past it), the region nearest to it. The limits
  // must validate().
  Roi enclosing(double u0, double v0, double u1, double v1) const;
  // "Width 16 + k·16, OffsetX 0 + k·16 within 1280; Height 2 + k·2, OffsetY 0 + k·2 within 1024".
  std::string describe() const;
};

struct FrameMetadata {
  std::uint64_t block_id = 0;
  std::uint64_t device_timestamp_ns = 0;
  double exposure_us = 0;  // as applied
  double gain_db = 0;      // NaN when the camera has no Gain feature
  double black_level = 0;  // DN; NaN when the camera has no BlackLevel feature
  PixelFormat format = PixelFormat::kMono16;
  Roi roi;
};

struct Frame {
  FrameMetadata meta;
  // Row-major, meta.roi.width × meta.roi.height values, each in 0 … 2^bits − 1.
  std::vector<std::uint16_t> pixels;
};

}  // namespace gonio
