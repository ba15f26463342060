#include "gonio/common/image.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace gonio {

namespace {

std::int64_t floor_div(std::int64_t a, std::int64_t b) {
  return a / b - ((a % b != 0 && (a < 0) != (b < 0)) ? 1 : 0);
}

// The features behind one direction, for messages.
struct SpanNames {
  const char* size;
  const char* offset;
};
constexpr SpanNames kX{"Width", "OffsetX"}, kY{"Height", "OffsetY"};

// The rules of one direction on integers: the grids of sizes and offsets.
struct Grid {
  const RoiSpan& s;
  std::int64_t size_down(std::int64_t n) const {
    return s.size_min + floor_div(n - s.size_min, s.size_inc) * s.size_inc;
  }
  std::int64_t size_up(std::int64_t n) const {
    if (n <= s.size_min) return s.size_min;
    return s.size_min + floor_div(n - s.size_min + s.size_inc - 1, s.size_inc) * s.size_inc;
  }
  std::int64_t offset_down(std::int64_t n) const {
    return s.offset_min + floor_div(n - s.offset_min, s.offset_inc) * s.offset_inc;
  }
};

Result<void> validate_span(const RoiSpan& s, SpanNames n) {
  if (s.size_inc < 1 || s.offset_inc < 1)
    return make_error(ErrorCode::kInvalidArgument,
                      "camera ROI rules: the increments of {} ({}) and {} ({}) must be positive",
                      n.size, s.size_inc, n.offset, s.offset_inc);
  if (s.size_min < 1 || s.offset_min < 0 || s.offset_min + s.size_min > s.extent)
    return make_error(ErrorCode::kInvalidArgument,
                      "camera ROI rules: a {} of at least {} at an {} of at least {} does not fit "
                      "the sensor's {} pixels",
                      n.size, s.size_min, n.offset, s.offset_min, s.extent);
  return {};
}

Result<void> check_span(const RoiSpan& s, SpanNames n, int offset, int size) {
  const auto on_grid = [](int v, int min, int inc) { return v >= min && (v - min) % inc == 0; };
  if (!on_grid(size, s.size_min, s.size_inc))
    return make_error(ErrorCode::kOutOfRange, "{} {} is not {} + k·{} (k ≥ 0)", n.size, size,
                      s.size_min, s.size_inc);
  if (!on_grid(offset, s.offset_min, s.offset_inc))
    return make_error(ErrorCode::kOutOfRange, "{} {} is not {} + k·{} (k ≥ 0)", n.offset, offset,
                      s.offset_min, s.offset_inc);
  if (std::int64_t{offset} + size > s.extent)
    return make_error(ErrorCode::kOutOfRange, "{} {} + {} {} passes the sensor's {} pixels",
                      n.offset, offset, n.size, size, s.extent);
  return {};
}

// [offset, offset + size) of one direction for the pixels [a, b): the largest offset at or
// before the box's start, the smallest size from there that reaches its end; where that passes
// the sensor, the offset moves back to where the size fits, and the size grows again to reach
// the end (each turn moves the offset back, so this ends).
std::pair<int, int> enclose(const RoiSpan& s, double a, double b) {
  const Grid g{s};
  const std::int64_t extent = s.extent;
  const auto to_int = [extent](double v, bool up) {
    if (std::isnan(v)) return std::int64_t{0};
    const double r = up ? std::ceil(v) : std::floor(v);
    return static_cast<std::int64_t>(std::clamp(r, 0.0, double(extent)));
  };
  std::int64_t lo = to_int(a, false), hi = to_int(b, true);
  if (hi <= lo) {
    lo = std::min(lo, extent - 1);
    hi = lo + 1;
  }
  const std::int64_t size_max = s.size_max();
  std::int64_t offset = std::max<std::int64_t>(s.offset_min, g.offset_down(lo));
  std::int64_t size = 0;
  for (;;) {
    size = std::min(g.size_up(hi - offset), size_max);
    if (offset + size <= extent) break;
    const std::int64_t back = g.offset_down(extent - size);
    if (back < s.offset_min) {
      offset = s.offset_min;
      size = g.size_down(extent - offset);
      break;
    }
    offset = back;
  }
  return {static_cast<int>(offset), static_cast<int>(size)};
}

std::string describe_span(const RoiSpan& s, SpanNames n) {
  return fmt::format("{} {} + k·{}, {} {} + k·{} within {}", n.size, s.size_min, s.size_inc,
                     n.offset, s.offset_min, s.offset_inc, s.extent);
}

}  // namespace

int RoiSpan::size_max() const {
  return static_cast<int>(Grid{*this}.size_down(std::int64_t{extent} - offset_min));
}

RoiLimits RoiLimits::any(int width, int height) {
  RoiLimits l;
  l.x.extent = width;
  l.y.extent = height;
  return l;
}

Result<void> RoiLimits::validate() const {
  GONIO_TRY(validate_span(x, kX));
  return validate_span(y, kY);
}

Result<void> RoiLimits::check(const Roi& roi) const {
  auto ok = check_span(x, kX, roi.x, roi.width);
  if (ok) ok = check_span(y, kY, roi.y, roi.height);
  if (!ok)
    return make_error(ok.error().code, "the ROI {}×{} at ({}, {}): {}", roi.width, roi.height,
                      roi.x, roi.y, ok.error().message);
  return {};
}

Roi RoiLimits::enclosing(double u0, double v0, double u1, double v1) const {
  const auto [ox, w] = enclose(x, u0, u1);
  const auto [oy, h] = enclose(y, v0, v1);
  return {ox, oy, w, h};
}

std::string RoiLimits::describe() const {
  return describe_span(x, kX) + "; " + describe_span(y, kY);
}

std::string_view to_string(PixelFormat format) {
  switch (format) {
    case PixelFormat::kMono8: return "Mono8";
    case PixelFormat::kMono12: return "Mono12";
    case PixelFormat::kMono16: return "Mono16";
  }
  return "unknown";
}

Result<PixelFormat> parse_pixel_format(std::string_view name) {
  for (PixelFormat f : {PixelFormat::kMono8, PixelFormat::kMono12, PixelFormat::kMono16})
    if (name == to_string(f)) return f;
  return make_error(ErrorCode::kInvalidArgument,
                    "pixel format \"{}\" is not one of Mono8, Mono12, Mono16", name);
}

int significant_bits(PixelFormat format) {
  switch (format) {
    case PixelFormat::kMono8: return 8;
    case PixelFormat::kMono12: return 12;
    case PixelFormat::kMono16: return 16;
  }
  return 16;
}

}  // namespace gonio
