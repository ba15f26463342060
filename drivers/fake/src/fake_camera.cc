#include "gonio/drivers/fake_camera.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <utility>

namespace gonio::drivers {

namespace {

// `value` on the grid of `step` from 0, kept inside [lo, hi].
double on_step(double value, double step, double lo, double hi) {
  const double stepped = step > 0 ? std::round(value / step) * step : value;
  return std::clamp(stepped, lo, hi);
}

Result<void> check_range(std::string_view feature, double value, double lo, double hi,
                         std::string_view unit, const std::string& device) {
  if (!std::isfinite(value))
    return make_error(ErrorCode::kInvalidArgument, "{}: {} = {} is not a number", device, feature,
                      value);
  if (value < lo)
    return make_error(ErrorCode::kOutOfRange, "{}: {} = {}{} is below the minimum {}{}", device,
                      feature, value, unit, lo, unit);
  if (value > hi)
    return make_error(ErrorCode::kOutOfRange, "{}: {} = {}{} is above the maximum {}{}", device,
                      feature, value, unit, hi, unit);
  return {};
}

}  // namespace

FakeCamera::FakeCamera(FakeCameraOptions options, std::shared_ptr<FakeClock> clock)
    : options_(std::move(options)),
      clock_(std::move(clock)),
      link_(describe(), "the fake is disconnected"),
      roi_{0, 0, options_.identity.sensor_width, options_.identity.sensor_height} {}

std::string FakeCamera::describe() const {
  return fmt::format("fake camera {} {}", options_.identity.model, options_.identity.serial);
}

Result<CameraIdentity> FakeCamera::identity() {
  return link_.answer(options_.identity);
}

Result<std::vector<FeatureInfo>> FakeCamera::features() {
  std::lock_guard lock(link_.mutex());
  GONIO_TRY(link_.answer_locked());
  const auto& id = options_.identity;
  std::string formats;
  for (PixelFormat f : options_.formats)
    formats += (formats.empty() ? "" : ", ") + std::string(to_string(f));
  return std::vector<FeatureInfo>{
      {"ExposureTime", fmt::format("{}", exposure_us_),
       fmt::format("[{}, {}] step {}", options_.min_exposure_us, options_.max_exposure_us,
                   options_.exposure_step_us),
       "us", "RW"},
      {"Gain", fmt::format("{}", gain_db_), fmt::format("[0, {}]", options_.max_gain_db), "dB",
       "RW"},
      {"BlackLevel", fmt::format("{}", black_level_),
       fmt::format("[0, {}] step {}", options_.max_black_level, options_.black_level_step), "DN",
       "RW"},
      {"PixelFormat", std::string(to_string(format_)), formats, "", "RW"},
      {"Width", fmt::format("{}", roi_.width),
       fmt::format("[{}, {}] step {}", options_.min_width, id.sensor_width,
                   options_.width_increment),
       "px", "RW"},
      {"Height", fmt::format("{}", roi_.height),
       fmt::format("[{}, {}] step {}", options_.min_height, id.sensor_height,
                   options_.height_increment),
       "px", "RW"},
      {"OffsetX", fmt::format("{}", roi_.x), fmt::format("step {}", options_.offset_x_increment),
       "px", "RW"},
      {"OffsetY", fmt::format("{}", roi_.y), fmt::format("step {}", options_.offset_y_increment),
       "px", "RW"},
  };
}

Result<void> FakeCamera::set_feature(std::string_view feature, double value, double lo, double hi,
                                     double step, std::string_view unit, double& applied) {
  std::lock_guard lock(link_.mutex());
  GONIO_TRY(link_.answer_locked());
  GONIO_TRY(check_range(feature, value, lo, hi, unit, describe()));
  applied = on_step(value, step, lo, hi);
  return {};
}

Result<void> FakeCamera::set_exposure_us(double exposure_us) {
  return set_feature("ExposureTime", exposure_us, options_.min_exposure_us,
                     options_.max_exposure_us, options_.exposure_step_us, " µs", exposure_us_);
}

Result<double> FakeCamera::exposure_us() {
  return link_.answer(exposure_us_);
}

Result<void> FakeCamera::set_gain_db(double gain_db) {
  // No step: within its range, the value is applied as it is.
  return set_feature("Gain", gain_db, 0, options_.max_gain_db, 0, " dB", gain_db_);
}

Result<double> FakeCamera::gain_db() {
  return link_.answer(gain_db_);
}

Result<void> FakeCamera::set_black_level(double dn) {
  return set_feature("BlackLevel", dn, 0, options_.max_black_level, options_.black_level_step,
                     " DN", black_level_);
}

Result<double> FakeCamera::black_level() {
  return link_.answer(black_level_);
}

Result<void> FakeCamera::set_pixel_format(PixelFormat format) {
  std::lock_guard lock(link_.mutex());
  GONIO_TRY(link_.answer_locked());
  if (std::find(options_.formats.begin(), options_.formats.end(), format) ==
      options_.formats.end()) {
    std::string known;
    for (PixelFormat f : options_.formats)
      known += (known.empty() ? "" : ", ") + std::string(to_string(f));
    return make_error(ErrorCode::kInvalidArgument, "{}: PixelFormat: no entry '{}' (entries: {})",
                      describe(), to_string(format), known);
  }
  format_ = format;
  return {};
}

Result<PixelFormat> FakeCamera::pixel_format() {
  return link_.answer(format_);
}

Result<void> FakeCamera::set_roi(const Roi& roi) {
  std::lock_guard lock(link_.mutex());
  GONIO_TRY(link_.answer_locked());
  if (auto ok = limits().check(roi); !ok)
    return make_error(ok.error().code, "{}: {}", describe(), ok.error().message);
  roi_ = roi;
  return {};
}

Result<Roi> FakeCamera::roi() {
  return link_.answer(roi_);
}

Result<RoiLimits> FakeCamera::roi_limits() {
  return link_.answer(limits());
}

RoiLimits FakeCamera::limits() const {
  // A size is a multiple of its increment of at least the minimum; an offset, of its own.
  const auto span = [](int extent, int min, int size_inc, int offset_inc) {
    RoiSpan s;
    s.extent = extent;
    s.size_inc = std::max(size_inc, 1);
    s.size_min = std::max(1, (min + s.size_inc - 1) / s.size_inc) * s.size_inc;
    s.offset_inc = std::max(offset_inc, 1);
    return s;
  };
  const FakeCameraOptions& o = options_;
  return {span(o.identity.sensor_width, o.min_width, o.width_increment, o.offset_x_increment),
          span(o.identity.sensor_height, o.min_height, o.height_increment, o.offset_y_increment)};
}

Result<Frame> FakeCamera::grab(std::chrono::milliseconds timeout) {
  Frame frame;
  FramePattern pattern;
  std::uint16_t constant = 0;
  bool incomplete = false;
  {
    std::lock_guard lock(link_.mutex());
    ++grabs_;
    GONIO_TRY(link_.answer_locked());
    if (timeouts_ != 0) {
      if (timeouts_ > 0) --timeouts_;
      return make_error(ErrorCode::kTimeout,
                        "{}: no frame within the exposure {} µs + {} ms (the fake timed out)",
                        describe(), exposure_us_, timeout.count());
    }
    if (incomplete_ > 0) {
      --incomplete_;
      incomplete = true;
    }
    frame.meta.block_id = ++block_id_;
    frame.meta.device_timestamp_ns = static_cast<std::uint64_t>(clock_->now_s() * 1e9);
    frame.meta.exposure_us = exposure_us_;
    frame.meta.gain_db = gain_db_;
    frame.meta.black_level = black_level_;
    frame.meta.format = format_;
    frame.meta.roi = roi_;
    pattern = pattern_;
    constant = constant_;
  }
  // The pattern runs outside the lock: it is the caller's code.
  const Roi& r = frame.meta.roi;
  const auto full = static_cast<std::uint16_t>((1u << significant_bits(frame.meta.format)) - 1);
  frame.pixels.resize(static_cast<std::size_t>(r.width) * static_cast<std::size_t>(r.height));
  std::size_t i = 0;
  for (int y = 0; y < r.height; ++y)
    for (int x = 0; x < r.width; ++x)
      frame.pixels[i++] =
          std::min(full, pattern ? pattern(r.x + x, r.y + y, frame.meta) : constant);
  if (incomplete) frame.pixels.resize(frame.pixels.size() / 2);
  return frame;
}

void FakeCamera::set_constant(std::uint16_t value) {
  std::lock_guard lock(link_.mutex());
  pattern_ = nullptr;
  constant_ = value;
}

}  // namespace gonio::drivers
