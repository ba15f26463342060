// FakeCamera: an in-process Camera (camera.h) for unit tests of the acquisition and the
// pipeline: no USB, no socket, no process.
//
// Its features check their ranges as a USB3 Vision camera's do, with gonio-sim's camera as
// the default (FakeCameraOptions): ExposureTime in [10 µs, 10 s] applied in 2 µs steps,
// Gain in [0, 24] dB, BlackLevel in [0, 255] DN in 0.25 DN steps, the PixelFormats listed,
// and a region of interest inside the sensor whose size and offsets are multiples of their
// increments; a value out of range is refused with the feature, the value and the bound, and
// changes nothing; an applied value may differ from the requested one by the step (read it
// back). grab() returns at once a frame of the region, each pixel pattern(x, y, meta) at
// sensor coordinates (x, y) (a constant when no pattern is set), clamped to the format's
// 2^bits − 1, with the metadata of what was applied: a block id counting from 1, the clock's
// time as device timestamp, the exposure, gain, black level, format and region.
//
// Knobs, thread-safe (a test may flip one while another thread grabs):
//   disconnect(code)               every call fails with `code` (kIo) and does nothing;
//   time_out_grabs(n)              the next n grabs fail with kTimeout (-1: every grab);
//   deliver_incomplete_frames(n)   the next n frames carry half the region's pixels (a
//                                  frame cut short, which a consumer must refuse).
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "gonio/common/error.h"
#include "gonio/common/image.h"
#include "gonio/drivers/camera.h"
#include "gonio/drivers/fake_clock.h"
#include "gonio/drivers/fake_link.h"

namespace gonio::drivers {

struct FakeCameraOptions {
  CameraIdentity identity{.vendor = "gonio",
                          .model = "fake camera",
                          .serial = "0",
                          .device_version = "1",
                          .user_name = "fake",
                          .transport = "in process",
                          .sensor_width = 1280,
                          .sensor_height = 1024};
  int width_increment = 16, height_increment = 2;
  int offset_x_increment = 16, offset_y_increment = 2;
  int min_width = 16, min_height = 2;
  double min_exposure_us = 10, max_exposure_us = 10e6, exposure_step_us = 2;
  double max_gain_db = 24;
  double max_black_level = 255, black_level_step = 0.25;
  std::vector<PixelFormat> formats{PixelFormat::kMono8, PixelFormat::kMono12, PixelFormat::kMono16};
};

// A pixel's value at sensor coordinates (x, y), given the frame's metadata.
using FramePattern = std::function<std::uint16_t(int x, int y, const FrameMetadata& meta)>;

class FakeCamera final : public Camera {
 public:
  explicit FakeCamera(FakeCameraOptions options = {},
                      std::shared_ptr<FakeClock> clock = FakeClock::scaled());

  Result<CameraIdentity> identity() override;
  Result<std::vector<FeatureInfo>> features() override;
  Result<void> set_exposure_us(double exposure_us) override;
  Result<double> exposure_us() override;
  Result<void> set_gain_db(double gain_db) override;
  Result<double> gain_db() override;
  Result<void> set_black_level(double dn) override;
  Result<double> black_level() override;
  Result<void> set_pixel_format(PixelFormat format) override;
  Result<PixelFormat> pixel_format() override;
  Result<void> set_roi(const Roi& roi) override;
  Result<Roi> roi() override;
  Result<RoiLimits> roi_limits() override;
  Result<Frame> grab(std::chrono::milliseconds timeout) override;

  // What the frames show (see the header comment).
  void set_pattern(FramePattern pattern) { link_.set(pattern_, std::move(pattern)); }
  void set_constant(std::uint16_t value);

  // Knobs (see the header comment).
  void disconnect(ErrorCode code = ErrorCode::kIo) { link_.cut(code); }
  void reconnect() { link_.restore(); }
  void time_out_grabs(int grabs) { link_.set(timeouts_, grabs); }
  void deliver_incomplete_frames(int frames) { link_.set(incomplete_, frames); }

  int grabs() const { return link_.get(grabs_); }  // grab() calls, failed ones included

 private:
  std::string describe() const;
  RoiLimits limits() const;
  // A feature's setter: `value` checked against [lo, hi] (unit for the message), then
  // applied on the grid of `step` (0: as it is).
  Result<void> set_feature(std::string_view feature, double value, double lo, double hi,
                           double step, std::string_view unit, double& applied);

  const FakeCameraOptions options_;
  const std::shared_ptr<FakeClock> clock_;
  FakeLink link_;
  double exposure_us_ = 10000, gain_db_ = 0, black_level_ = 0;
  PixelFormat format_ = PixelFormat::kMono16;
  Roi roi_;
  FramePattern pattern_;
  std::uint16_t constant_ = 0;
  std::uint64_t block_id_ = 0;
  int grabs_ = 0;
  int timeouts_ = 0;
  int incomplete_ = 0;
};

}  // namespace gonio::drivers
