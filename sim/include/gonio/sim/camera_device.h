// CameraDevice: gonio-sim's camera on the wire, a sim::U3vDevice with the registers of
// sim/data/gonio-sim-camera.xml (its map is in the comment at the top of that file).
//
// The device serves that XML through the U3V manifest, zipped by default (as most real
// cameras do) or plain, with the identity vendor "gonio", model "gonio-sim-camera" and the
// serial of the options. Register semantics, as a real camera's firmware would have them:
//   - Width/Height/OffsetX/OffsetY: the XML's increments (16, 2, 16, 2), at least 16 × 2,
//     and the region inside the sensor; PixelFormat one of Mono8, Mono12, Mono16 (PFNC).
//     PayloadSize (and SIRM Required Payload Size) follows the region and the format.
//     These, and AcquisitionMode, are locked while acquiring.
//   - AcquisitionControl: bit 0 TriggerMode, bits 4..7 TriggerSource (0 = Software only),
//     bits 8..9 AcquisitionMode (0 Continuous, 1 SingleFrame); other bits must be zero.
//   - AcquisitionStart / AcquisitionStop / TriggerSoftware: write 1. With trigger mode On a
//     TriggerSoftware while acquiring takes one exposure; with it Off the camera free-runs
//     (one frame after another; SingleFrame: one frame, then acquisition stops).
//   - ExposureTimeRaw: 2 µs steps, 5 … 5 000 000 (10 µs … 10 s); Gain: float32 dB, 0 … 24;
//     BlackLevelRaw: 1/4 DN steps, 0 … 1020 (0 … 255 DN); DeviceTemperature 0.1 °C steps;
//     AcquisitionStatus bit 0 while acquiring.
// A write of a value outside these rules is refused with a GenCP status and changes
// nothing: GENCP_INVALID_PARAMETER for a bad value, GENCP_ACCESS_DENIED for a register
// locked while acquiring or a trigger while not armed, GENCP_BUSY for a trigger while an
// exposure is still running, GENCP_WRITE_PROTECT for read-only registers (and
// GENCP_ACCESS_DENIED for reads of write-only ones).
//
// An exposure takes its exposure time in simulated time (options.time_scale), then asks the
// FrameSource for the pixels with the settings that applied when it was triggered and sends
// them on the stream. The FrameSource runs on the device's exposure thread.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "gonio/common/error.h"
#include "gonio/common/time_scale.h"
#include "gonio/sim/camera_scene.h"
#include "gonio/sim/sensor_model.h"
#include "gonio/sim/u3v_device.h"

namespace gonio::sim {

// What one exposure asks of the image source.
struct ExposureRequest {
  double exposure_us = 0;  // as applied: a multiple of 2 µs
  double gain_db = 0;
  double black_level_dn = 0;  // 12-bit DN, in steps of 1/4
  BinnedRoi roi;                    // sensor pixels, binning 1
  PixelFormat format = PixelFormat::kMono12;
  std::uint64_t frame_index = 0;  // counts exposures from 0 since the device started
  std::uint64_t noise_key = 0;    // from the ExposureStart hook, when the exposure began
};

// The pixels of one exposure: roi.width × roi.height values, row-major, little-endian,
// bytes_per_pixel(format) bytes each. An error is logged and the frame is not sent.
using FrameSource = std::function<Result<std::vector<std::uint8_t>>(const ExposureRequest&)>;
// Called when an exposure begins, with its settings (noise_key still 0), on the exposure
// thread with the device's lock held (it must not call back into the device); its result
// becomes the request's noise_key. gonio-sim keys the frame's noise there (noise_keys.h), so
// that a frame counts among those since a move when it was taken, not when it was read out.
using ExposureStart = std::function<std::uint64_t(const ExposureRequest&)>;

// The region's steps in pixels ([sim.camera.roi]): Width and Height are multiples of theirs
// (the step is also the minimum), OffsetX and OffsetY of theirs; the XML reads them from the
// device (pMin, pInc), as cameras whose steps depend on binning or the pixel format do.
struct RoiSteps {
  int width = 16, height = 2, offset_x = 16, offset_y = 2;
};

struct CameraDeviceOptions {
  std::string serial_number = "SIMCAM0001";
  std::string user_defined_name;
  bool genicam_zipped = true;  // serve the XML as a zip (false: plain XML)
  int sensor_width = 1280;     // a multiple of roi_steps.width
  int sensor_height = 1024;    // a multiple of roi_steps.height
  RoiSteps roi_steps;
  TimeScale time_scale;         // one wall second is factor() simulated seconds
  double temperature_c = 38.5;  // DeviceTemperature
  // Initial settings, as after power-up.
  double exposure_us = 10000;
  double gain_db = 0;
  double black_level_dn = 16;
  PixelFormat format = PixelFormat::kMono12;

  Result<void> validate() const;
};

// What the device is doing, for `camera status` and tests.
struct CameraDeviceStatus {
  bool host_connected = false;
  bool acquiring = false;
  bool trigger_mode_on = false;
  bool exposing = false;
  BinnedRoi roi;
  PixelFormat format = PixelFormat::kMono12;
  double exposure_us = 0, gain_db = 0, black_level_dn = 0;
  std::uint64_t frames_sent = 0;
  std::uint64_t source_errors = 0;
  std::string last_error;
};

class CameraDevice {
 public:
  // The register block, relative to U3vDevice::kUserRegistersStart (the XML's map).
  static inline constexpr std::uint64_t kRegisterBase = U3vDevice::kUserRegistersStart;
  static inline constexpr std::uint64_t kRegisterBlockSize = 0x4C;

  static Result<std::unique_ptr<CameraDevice>> start(const u3v::SocketPaths& paths,
                                                     const CameraDeviceOptions& options,
                                                     FrameSource source,
                                                     ExposureStart on_exposure_start = {});
  ~CameraDevice();
  CameraDevice(const CameraDevice&) = delete;
  CameraDevice& operator=(const CameraDevice&) = delete;

  CameraDeviceStatus status() const;
  // Waits until no exposure is pending or running and the stream has sent everything.
  bool wait_idle(std::chrono::milliseconds timeout);
  // The next `times` triggers are acknowledged but take no exposure (a lost trigger).
  void swallow_triggers(int times);

  U3vDevice& u3v() { return *device_; }
  const u3v::SocketPaths& paths() const { return device_->paths(); }

  // The GenICam XML the device serves (embedded at build time from
  // sim/data/gonio-sim-camera.xml).
  static std::string_view genicam_xml();

 private:
  CameraDevice(const CameraDeviceOptions& options, FrameSource source,
               ExposureStart on_exposure_start);
  std::uint16_t read(std::uint64_t offset, std::span<std::uint8_t> out);
  std::uint16_t write(std::uint64_t offset, std::span<const std::uint8_t> data);
  std::uint16_t write_register(std::uint64_t offset, std::uint32_t value);
  // Width, Height, OffsetX or OffsetY, with mutex_ held.
  std::uint16_t write_roi_register_locked(std::uint64_t reg, std::uint32_t value);
  std::uint32_t register_value(std::uint64_t offset) const;
  ExposureRequest request_locked() const;
  std::uint64_t payload_size_locked() const;
  void expose_loop();

  CameraDeviceOptions options_;
  FrameSource source_;
  ExposureStart on_exposure_start_;
  std::unique_ptr<U3vDevice> device_;

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  // Register state.
  std::uint32_t width_ = 0, height_ = 0, offset_x_ = 0, offset_y_ = 0;
  std::uint32_t pixel_format_ = 0;  // PFNC
  std::uint32_t acquisition_control_ = 0;
  std::uint32_t exposure_raw_ = 0;  // 2 µs
  float gain_db_ = 0;
  std::uint32_t black_level_raw_ = 0;  // 1/4 DN
  bool acquiring_ = false;
  // Exposure thread state.
  int pending_triggers_ = 0;
  bool exposing_ = false;
  int swallow_ = 0;
  std::uint64_t free_run_frames_ = 0;  // frames since AcquisitionStart with trigger Off
  std::uint64_t frame_index_ = 0;
  std::uint64_t frames_sent_ = 0;
  std::uint64_t source_errors_ = 0;
  std::string last_error_;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace gonio::sim
