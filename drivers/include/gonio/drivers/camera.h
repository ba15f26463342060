// Camera: a monochrome machine-vision camera as the acquisition uses it. The frames it
// delivers, their pixel formats and regions are data of common/image.h.
//
// The features are the SFNC ones every USB3 Vision camera has (exposure time in µs, gain
// in dB, black level, pixel format Mono8/Mono12/Mono16, a region of interest); acquisition
// is one frame per software trigger, so that an exposure starts when the gantry has
// settled and not before. Each frame carries what the camera actually did: its block id,
// its device timestamp, and the exposure, gain and black level it applied (read back from
// the camera, which rounds a requested exposure to its own steps).
//
// U3vCamera (u3v_camera.h) implements it over GenICam and USB3 Vision, for real cameras
// (libusb) and for gonio-sim's simulated camera (local sockets) through the same code.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "gonio/common/error.h"
#include "gonio/common/image.h"

namespace gonio::drivers {

struct CameraIdentity {
  std::string vendor, model, serial, device_version, user_name;
  std::string transport;  // "usb 2-1 ...", "socket /tmp/.../camera"
  int sensor_width = 0, sensor_height = 0;
};

// One line of `gonio-hw camera info`: a feature, its value and range as the camera says.
struct FeatureInfo {
  std::string name, value, range, unit, access;
};

class Camera {
 public:
  virtual ~Camera() = default;

  virtual Result<CameraIdentity> identity() = 0;
  virtual Result<std::vector<FeatureInfo>> features() = 0;

  // Setters check the camera's own range and say which bound was violated; the value
  // applied may differ from the one asked by the camera's increment (read it back).
  virtual Result<void> set_exposure_us(double exposure_us) = 0;
  virtual Result<double> exposure_us() = 0;
  virtual Result<void> set_gain_db(double gain_db) = 0;
  virtual Result<double> gain_db() = 0;
  virtual Result<void> set_black_level(double dn) = 0;
  virtual Result<double> black_level() = 0;
  virtual Result<void> set_pixel_format(PixelFormat format) = 0;
  virtual Result<PixelFormat> pixel_format() = 0;
  virtual Result<void> set_roi(const Roi& roi) = 0;
  virtual Result<Roi> roi() = 0;
  // The regions the camera takes: the Min and Inc of its Width, Height, OffsetX and OffsetY,
  // and the sensor's extent, as the camera states them (never assumed); they validate().
  virtual Result<RoiLimits> roi_limits() = 0;

  // Triggers one exposure in software and waits for its frame: a frame that has not
  // arrived after the exposure time plus `timeout` is kTimeout.
  virtual Result<Frame> grab(std::chrono::milliseconds timeout) = 0;
};

}  // namespace gonio::drivers
