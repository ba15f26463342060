// U3vCamera: drivers::Camera for a USB3 Vision camera, over any u3v::Transport.
//
// open() reads the bootstrap registers (identity, limits), fetches the GenICam file through
// the manifest (plain or zipped) and parses it into a genicam::NodeMap; every feature is
// then reached by its SFNC name through that map (ExposureTime, Gain, BlackLevel,
// PixelFormat, Width, Height, OffsetX, OffsetY, TriggerMode, TriggerSource,
// TriggerSoftware, AcquisitionMode, AcquisitionStart, AcquisitionStop), so the simulated
// camera and a real one run the same code. A feature the camera's XML lacks (a camera
// without Gain or BlackLevel) is a kNotReady error naming it.
//
// grab() arms the camera once (TriggerMode On, TriggerSource Software, AcquisitionMode
// Continuous, the stream configured through SIRM and enabled, AcquisitionStart), then per
// frame executes TriggerSoftware and waits exposure + timeout for the frame. Changing the
// ROI or the pixel format stops acquisition and the stream first (the XML locks them while
// AcquisitionActive); the next grab re-arms. After a timed-out or broken frame the camera
// is disarmed too, so a late frame is flushed rather than taken for the next one.
//
// When the link fails (kIo: the device restarted, a cable pulled) the next call reopens it
// through the opener given at construction and re-applies the settings made through this
// object (exposure, gain, black level, pixel format, ROI).
//
// Not thread-safe per se: one mutex serialises every call.
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "gonio/common/error.h"
#include "gonio/drivers/camera.h"
#include "gonio/u3v/socket_transport.h"
#include "gonio/u3v/transport.h"

namespace gonio::drivers {

class U3vCameraSession;  // the open link: transport, channel, node map, stream

class U3vCamera final : public Camera {
 public:
  // Makes a new transport to the same camera (first open and reconnects).
  using Opener = std::function<Result<std::unique_ptr<u3v::Transport>>()>;

  static Result<std::unique_ptr<U3vCamera>> open(Opener opener);
  // gonio-sim's camera at paths (SocketPaths::in(dir) or PREFIX.control / PREFIX.stream).
  static Result<std::unique_ptr<U3vCamera>> open_socket(const u3v::SocketPaths& paths);
  // A real camera by u3v::UsbSelector text ("1ab2:0001", "2-1.4", "serial:S123", "").
  static Result<std::unique_ptr<U3vCamera>> open_usb(const std::string& selector);

  ~U3vCamera() override;
  U3vCamera(const U3vCamera&) = delete;
  U3vCamera& operator=(const U3vCamera&) = delete;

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

  // Stops acquisition and the stream (also done by the destructor).
  Result<void> stop();
  // How many times the link has been reopened.
  int reconnects() const { return reconnects_; }

 private:
  explicit U3vCamera(Opener opener);
  Result<void> connect_locked();               // open and read the camera
  Result<U3vCameraSession*> session_locked();  // reconnects after a lost link
  Result<void> restore_locked();               // re-applies the settings made here
  Result<void> disarm_locked();
  // Runs f on the session; a kIo error marks the link lost. Errors get the camera's name.
  template <typename F>
  auto with_session(F&& f) -> decltype(f(std::declval<U3vCameraSession&>()));
  std::string name() const;

  Opener opener_;
  std::unique_ptr<U3vCameraSession> session_;
  std::mutex mutex_;
  std::string transport_name_;
  int reconnects_ = 0;
  // Settings made through this object, re-applied after a reconnect.
  std::optional<double> exposure_, gain_, black_level_;
  std::optional<PixelFormat> format_;
  std::optional<Roi> roi_;
};

}  // namespace gonio::drivers
