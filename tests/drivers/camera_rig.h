// A sim::CameraDevice with a synthetic image in a fresh temporary folder: the fixture of
// the camera tests over real sockets. The synthetic image is a function of the sensor pixel
// and the frame index, so a test can check every pixel of any ROI in any format.
#pragma once

#include <gtest/gtest.h>

#include <atomic>
#include <memory>
#include <mutex>
#include <thread>

#include "gonio/sim/camera_device.h"
#include "test_env.h"

namespace gonio::testing {

// The synthetic 12-bit value at sensor pixel (x, y) of frame `index`.
inline std::uint32_t synthetic_dn(int x, int y, std::uint64_t index) {
  return static_cast<std::uint32_t>((7 * x + 13 * y + 101 * index) % 4096);
}

// The value as delivered in `format` (sensor_model.h: Mono8 = DN >> 4, Mono16 = DN << 4).
inline std::uint32_t synthetic_value(int x, int y, std::uint64_t index, sim::PixelFormat f) {
  const std::uint32_t dn = synthetic_dn(x, y, index);
  switch (f) {
    case sim::PixelFormat::kMono8:
      return dn >> 4;
    case sim::PixelFormat::kMono12:
      return dn;
    case sim::PixelFormat::kMono16:
      return dn << 4;
  }
  return dn;
}

inline Result<std::vector<std::uint8_t>> synthetic_frame(const sim::ExposureRequest& r) {
  const int bpp = sim::bytes_per_pixel(r.format);
  std::vector<std::uint8_t> out(std::size_t(r.roi.width) * r.roi.height * bpp);
  for (int y = 0; y < r.roi.height; ++y) {
    for (int x = 0; x < r.roi.width; ++x) {
      const std::uint32_t v =
          synthetic_value(r.roi.offset_x + x, r.roi.offset_y + y, r.frame_index, r.format);
      const std::size_t i = (std::size_t(y) * r.roi.width + x) * bpp;
      out[i] = static_cast<std::uint8_t>(v & 0xFF);
      if (bpp == 2) out[i + 1] = static_cast<std::uint8_t>(v >> 8);
    }
  }
  return out;
}

struct CameraRig {
  explicit CameraRig(sim::CameraDeviceOptions options = default_options()) : options_(options) {
    start();
  }
  static sim::CameraDeviceOptions default_options() {
    sim::CameraDeviceOptions o;
    o.serial_number = "TESTCAM42";
    o.time_scale = TimeScale(1.0);
    return o;
  }
  void start() {
    auto d = sim::CameraDevice::start(u3v::SocketPaths::in(dir.path()), options_,
                                      [this](const sim::ExposureRequest& r) {
                                        {
                                          std::lock_guard lock(mutex);
                                          last_request_ = r;
                                        }
                                        ++requests;
                                        if (const int ms = delay_next_ms.exchange(0); ms > 0)
                                          std::this_thread::sleep_for(
                                              std::chrono::milliseconds(ms));
                                        return synthetic_frame(r);
                                      });
    if (!d) {
      ADD_FAILURE() << d.error().message;
      return;
    }
    device = std::move(*d);
  }
  void restart() {
    device.reset();
    start();
  }
  u3v::SocketPaths paths() const { return u3v::SocketPaths::in(dir.path()); }

  TempDir dir;
  sim::CameraDeviceOptions options_;
  std::unique_ptr<sim::CameraDevice> device;
  sim::ExposureRequest last_request() {
    std::lock_guard lock(mutex);
    return last_request_;
  }
  std::mutex mutex;
  sim::ExposureRequest last_request_;  // written on the exposure thread
  std::atomic<int> requests{0};
  std::atomic<int> delay_next_ms{0};  // the next frame comes this much late
};

}  // namespace gonio::testing
