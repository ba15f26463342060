#include "gonio/sim/camera_device.h"

#include <zip.h>

#include <bit>
#include <cmath>
#include <cstring>

#include "gonio/u3v/byte_order.h"
#include "gonio/u3v/status.h"

namespace gonio::sim {

namespace detail {
extern const char kGonioSimCameraXml[];  // generated from sim/data/gonio-sim-camera.xml
}

namespace {

namespace st = u3v::status;

// Register offsets from CameraDevice::kRegisterBase (sim/data/gonio-sim-camera.xml).
enum Reg : std::uint64_t {
  kSensorWidth = 0x00,
  kSensorHeight = 0x04,
  kWidth = 0x08,
  kHeight = 0x0C,
  kOffsetX = 0x10,
  kOffsetY = 0x14,
  kPixelFormat = 0x18,
  kPayloadSize = 0x1C,
  kAcquisitionControl = 0x20,
  kAcquisitionStart = 0x24,
  kAcquisitionStop = 0x28,
  kTriggerSoftware = 0x2C,
  kExposureTimeRaw = 0x30,
  kGain = 0x34,
  kBlackLevelRaw = 0x38,
  kDeviceTemperature = 0x3C,
  kAcquisitionStatus = 0x40,
  kSizeIncrements = 0x44,    // Width's in bits 0..15, Height's in 16..31
  kOffsetIncrements = 0x48,  // OffsetX's, OffsetY's
};
constexpr std::uint32_t kExposureStepUs = 2;
constexpr std::uint32_t kMinExposureRaw = 5, kMaxExposureRaw = 5'000'000;
constexpr std::uint32_t kMaxBlackLevelRaw = 1020;  // 255 DN in 1/4 DN
constexpr float kMaxGainDb = 24.0f;
// AcquisitionControl bit fields.
constexpr std::uint32_t kTriggerModeBit = 1u << 0;
constexpr std::uint32_t kTriggerSourceMask = 0xFu << 4;
constexpr std::uint32_t kAcquisitionModeShift = 8;
constexpr std::uint32_t kAcquisitionModeMask = 0x3u << kAcquisitionModeShift;

constexpr std::uint32_t kPfncMono8 = 0x01080001;
constexpr std::uint32_t kPfncMono12 = 0x01100005;
constexpr std::uint32_t kPfncMono16 = 0x01100007;

std::uint32_t pfnc_of(PixelFormat f) {
  switch (f) {
    case PixelFormat::kMono8:
      return kPfncMono8;
    case PixelFormat::kMono12:
      return kPfncMono12;
    case PixelFormat::kMono16:
      return kPfncMono16;
  }
  return kPfncMono12;
}

bool format_of(std::uint32_t pfnc, PixelFormat& out) {
  switch (pfnc) {
    case kPfncMono8:
      out = PixelFormat::kMono8;
      return true;
    case kPfncMono12:
      out = PixelFormat::kMono12;
      return true;
    case kPfncMono16:
      out = PixelFormat::kMono16;
      return true;
    default:
      return false;
  }
}

bool is_write_only(std::uint64_t reg) {
  return reg == kAcquisitionStart || reg == kAcquisitionStop || reg == kTriggerSoftware;
}
bool is_locked_while_acquiring(std::uint64_t reg) {
  return reg == kWidth || reg == kHeight || reg == kOffsetX || reg == kOffsetY ||
         reg == kPixelFormat;
}

// The XML in a zip archive with one entry, as a camera stores it (built in memory).
Result<std::vector<std::uint8_t>> zip_xml(std::string_view xml) {
  zip_error_t error;
  zip_error_init(&error);
  zip_source_t* src = zip_source_buffer_create(nullptr, 0, 0, &error);
  if (src == nullptr) {
    std::string why = zip_error_strerror(&error);
    zip_error_fini(&error);
    return make_error(ErrorCode::kInternal, "simulated camera: cannot zip its XML: {}", why);
  }
  zip_t* archive = zip_open_from_source(src, ZIP_TRUNCATE, &error);
  if (archive == nullptr) {
    std::string why = zip_error_strerror(&error);
    zip_source_free(src);
    zip_error_fini(&error);
    return make_error(ErrorCode::kInternal, "simulated camera: cannot zip its XML: {}", why);
  }
  zip_error_fini(&error);
  zip_source_keep(src);
  zip_source_t* entry = zip_source_buffer(archive, xml.data(), xml.size(), 0);
  const bool added = entry != nullptr &&
                     zip_file_add(archive, "gonio-sim-camera.xml", entry, ZIP_FL_OVERWRITE) >= 0;
  if (!added && entry != nullptr) zip_source_free(entry);
  if (!added || zip_close(archive) != 0) {
    if (added) zip_discard(archive);
    zip_source_free(src);
    return make_error(ErrorCode::kInternal, "simulated camera: cannot zip its XML");
  }
  std::vector<std::uint8_t> bytes;
  zip_stat_t stat;
  if (zip_source_stat(src, &stat) == 0 && zip_source_open(src) == 0) {
    bytes.resize(stat.size);
    const zip_int64_t n = zip_source_read(src, bytes.data(), bytes.size());
    zip_source_close(src);
    if (n != static_cast<zip_int64_t>(bytes.size())) bytes.clear();
  }
  zip_source_free(src);
  if (bytes.empty()) return make_error(ErrorCode::kInternal, "simulated camera: zip is empty");
  return bytes;
}

}  // namespace

std::string_view CameraDevice::genicam_xml() {
  return detail::kGonioSimCameraXml;
}

Result<void> CameraDeviceOptions::validate() const {
  if (serial_number.empty() || serial_number.size() > 63)
    return make_error(ErrorCode::kInvalidArgument,
                      "simulated camera: serial \"{}\" must be 1 to 63 characters", serial_number);
  const RoiSteps& r = roi_steps;
  for (auto [name, step] : {std::pair{"width", r.width}, std::pair{"height", r.height},
                            std::pair{"offset_x", r.offset_x}, std::pair{"offset_y", r.offset_y}}) {
    if (step < 1 || step > 1024)
      return make_error(ErrorCode::kInvalidArgument,
                        "simulated camera: the ROI's {} step {} is outside 1 … 1024", name, step);
  }
  if (sensor_width < r.width || sensor_width % r.width != 0 || sensor_width > 65536)
    return make_error(ErrorCode::kInvalidArgument,
                      "simulated camera: sensor width {} must be a multiple of the width step {} "
                      "up to 65536",
                      sensor_width, r.width);
  if (sensor_height < r.height || sensor_height % r.height != 0 || sensor_height > 65536)
    return make_error(ErrorCode::kInvalidArgument,
                      "simulated camera: sensor height {} must be a multiple of the height step {} "
                      "up to 65536",
                      sensor_height, r.height);
  if (!(time_scale.factor() > 0) || !std::isfinite(time_scale.factor()))
    return make_error(ErrorCode::kInvalidArgument,
                      "simulated camera: time scale {} must be positive", time_scale.factor());
  if (!(exposure_us >= kMinExposureRaw * kExposureStepUs &&
        exposure_us <= double(kMaxExposureRaw) * kExposureStepUs))
    return make_error(ErrorCode::kInvalidArgument,
                      "simulated camera: exposure {} µs outside 10 … 10000000", exposure_us);
  if (!(gain_db >= 0 && gain_db <= kMaxGainDb))
    return make_error(ErrorCode::kInvalidArgument, "simulated camera: gain {} dB outside 0 … 24",
                      gain_db);
  if (!(black_level_dn >= 0 && black_level_dn <= kMaxBlackLevelRaw / 4.0))
    return make_error(ErrorCode::kInvalidArgument,
                      "simulated camera: black level {} DN outside 0 … 255", black_level_dn);
  if (!std::isfinite(temperature_c) || std::abs(temperature_c) > 200)
    return make_error(ErrorCode::kInvalidArgument,
                      "simulated camera: temperature {} °C outside −200 … 200", temperature_c);
  return {};
}

CameraDevice::CameraDevice(const CameraDeviceOptions& options, FrameSource source,
                           ExposureStart on_exposure_start)
    : options_(options),
      source_(std::move(source)),
      on_exposure_start_(std::move(on_exposure_start)) {
  width_ = static_cast<std::uint32_t>(options.sensor_width);
  height_ = static_cast<std::uint32_t>(options.sensor_height);
  pixel_format_ = pfnc_of(options.format);
  acquisition_control_ = 0;  // trigger Off, source Software, Continuous
  exposure_raw_ = static_cast<std::uint32_t>(std::lround(options.exposure_us / kExposureStepUs));
  gain_db_ = static_cast<float>(options.gain_db);
  black_level_raw_ = static_cast<std::uint32_t>(std::lround(options.black_level_dn * 4));
}

Result<std::unique_ptr<CameraDevice>> CameraDevice::start(const u3v::SocketPaths& paths,
                                                          const CameraDeviceOptions& options,
                                                          FrameSource source,
                                                          ExposureStart on_exposure_start) {
  GONIO_TRY(options.validate());
  if (!source)
    return make_error(ErrorCode::kInvalidArgument, "simulated camera: no frame source given");
  std::unique_ptr<CameraDevice> camera(
      new CameraDevice(options, std::move(source), std::move(on_exposure_start)));

  U3vDeviceDescription d;
  d.manufacturer = "gonio";
  d.model = "gonio-sim-camera";
  d.family = "gonio-sim";
  d.device_version = "1.0";
  d.manufacturer_info = "simulated camera of gonio-sim";
  d.serial_number = options.serial_number;
  d.user_defined_name = options.user_defined_name;
  const std::string_view xml = genicam_xml();
  if (options.genicam_zipped) {
    auto zipped = zip_xml(xml);
    if (!zipped) return make_error(std::move(zipped).error());
    d.genicam = std::move(*zipped);
  } else {
    d.genicam.assign(xml.begin(), xml.end());
  }
  d.genicam_zipped = options.genicam_zipped;
  d.genicam_version_major = 1;
  d.genicam_version_minor = 1;
  d.required_payload_size = camera->payload_size_locked();

  U3vRegisterHook hook;
  hook.address = kRegisterBase;
  hook.size = kRegisterBlockSize;
  CameraDevice* self = camera.get();
  hook.read = [self](std::uint64_t offset, std::span<std::uint8_t> out) {
    return self->read(offset, out);
  };
  hook.write = [self](std::uint64_t offset, std::span<const std::uint8_t> data) {
    return self->write(offset, data);
  };
  auto device = U3vDevice::start(paths, std::move(d), {std::move(hook)});
  if (!device) return make_error(std::move(device).error().with_context("simulated camera: "));
  {
    std::lock_guard lock(camera->mutex_);
    camera->device_ = std::move(*device);
  }
  camera->thread_ = std::thread([self] { self->expose_loop(); });
  return camera;
}

CameraDevice::~CameraDevice() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  // Taken out under the lock the register hooks read it with, then destroyed outside it:
  // destroying it stops the control thread, whose hooks take that lock.
  std::unique_ptr<U3vDevice> device;
  {
    std::lock_guard lock(mutex_);
    device = std::move(device_);
  }
  device.reset();
}

std::uint64_t CameraDevice::payload_size_locked() const {
  PixelFormat f = PixelFormat::kMono12;
  format_of(pixel_format_, f);
  return std::uint64_t{width_} * height_ * static_cast<std::uint64_t>(bytes_per_pixel(f));
}

std::uint32_t CameraDevice::register_value(std::uint64_t reg) const {
  switch (reg) {
    case kSensorWidth:
      return static_cast<std::uint32_t>(options_.sensor_width);
    case kSensorHeight:
      return static_cast<std::uint32_t>(options_.sensor_height);
    case kWidth:
      return width_;
    case kHeight:
      return height_;
    case kOffsetX:
      return offset_x_;
    case kOffsetY:
      return offset_y_;
    case kPixelFormat:
      return pixel_format_;
    case kPayloadSize:
      return static_cast<std::uint32_t>(payload_size_locked());
    case kAcquisitionControl:
      return acquisition_control_;
    case kExposureTimeRaw:
      return exposure_raw_;
    case kGain:
      return std::bit_cast<std::uint32_t>(gain_db_);
    case kBlackLevelRaw:
      return black_level_raw_;
    case kDeviceTemperature:
      return static_cast<std::uint32_t>(
          static_cast<std::int32_t>(std::lround(options_.temperature_c * 10)));
    case kAcquisitionStatus:
      return acquiring_ ? 1u : 0u;
    case kSizeIncrements:
      return static_cast<std::uint32_t>(options_.roi_steps.width) |
             static_cast<std::uint32_t>(options_.roi_steps.height) << 16;
    case kOffsetIncrements:
      return static_cast<std::uint32_t>(options_.roi_steps.offset_x) |
             static_cast<std::uint32_t>(options_.roi_steps.offset_y) << 16;
    default:
      return 0;
  }
}

std::uint16_t CameraDevice::read(std::uint64_t offset, std::span<std::uint8_t> out) {
  if (offset % 4 != 0 || out.size() % 4 != 0) return st::kBadAlignment;
  std::lock_guard lock(mutex_);
  for (std::size_t i = 0; i < out.size(); i += 4) {
    const std::uint64_t reg = offset + i;
    if (is_write_only(reg)) return st::kAccessDenied;
  }
  for (std::size_t i = 0; i < out.size(); i += 4)
    u3v::store_le<std::uint32_t>(out, i, register_value(offset + i));
  return st::kSuccess;
}

std::uint16_t CameraDevice::write(std::uint64_t offset, std::span<const std::uint8_t> data) {
  if (offset % 4 != 0 || data.size() % 4 != 0) return st::kBadAlignment;
  // Register by register; the first refusal stops the write (earlier words stay written,
  // as on a device that processes a WRITEMEM word by word).
  for (std::size_t i = 0; i < data.size(); i += 4) {
    const std::uint16_t status = write_register(offset + i, u3v::load_le<std::uint32_t>(data, i));
    if (status != st::kSuccess) return status;
  }
  return st::kSuccess;
}

std::uint16_t CameraDevice::write_roi_register_locked(std::uint64_t reg, std::uint32_t value) {
  const auto sensor_w = static_cast<std::uint32_t>(options_.sensor_width);
  const auto sensor_h = static_cast<std::uint32_t>(options_.sensor_height);
  // A size is a multiple of its step (at least one step), an offset of its own.
  const RoiSteps& steps = options_.roi_steps;
  const auto off_step = [](std::uint32_t v, int step) {
    return v % static_cast<std::uint32_t>(step) != 0;
  };
  switch (reg) {
    case kWidth:
      if (value == 0 || off_step(value, steps.width) || value > sensor_w - offset_x_)
        return st::kInvalidParameter;
      width_ = value;
      break;
    case kHeight:
      if (value == 0 || off_step(value, steps.height) || value > sensor_h - offset_y_)
        return st::kInvalidParameter;
      height_ = value;
      break;
    case kOffsetX:
      if (off_step(value, steps.offset_x) || value > sensor_w - width_)
        return st::kInvalidParameter;
      offset_x_ = value;
      break;
    default:
      if (off_step(value, steps.offset_y) || value > sensor_h - height_)
        return st::kInvalidParameter;
      offset_y_ = value;
      break;
  }
  return st::kSuccess;
}

std::uint16_t CameraDevice::write_register(std::uint64_t reg, std::uint32_t value) {
  std::unique_lock lock(mutex_);
  if (acquiring_ && is_locked_while_acquiring(reg)) return st::kAccessDenied;
  bool payload_changed = false;
  switch (reg) {
    case kWidth:
    case kHeight:
    case kOffsetX:
    case kOffsetY: {
      const std::uint16_t status = write_roi_register_locked(reg, value);
      if (status != st::kSuccess) return status;
      payload_changed = reg == kWidth || reg == kHeight;
      break;
    }
    case kPixelFormat: {
      PixelFormat f;
      if (!format_of(value, f)) return st::kInvalidParameter;
      pixel_format_ = value;
      payload_changed = true;
      break;
    }
    case kAcquisitionControl: {
      if ((value & ~(kTriggerModeBit | kTriggerSourceMask | kAcquisitionModeMask)) != 0)
        return st::kInvalidParameter;
      if ((value & kTriggerSourceMask) != 0) return st::kInvalidParameter;  // Software only
      const std::uint32_t mode = (value & kAcquisitionModeMask) >> kAcquisitionModeShift;
      if (mode > 1) return st::kInvalidParameter;
      if (acquiring_ &&
          (value & kAcquisitionModeMask) != (acquisition_control_ & kAcquisitionModeMask))
        return st::kAccessDenied;
      acquisition_control_ = value;
      break;
    }
    case kAcquisitionStart:
      if (value != 1) return st::kInvalidParameter;
      if (!acquiring_) {
        acquiring_ = true;
        free_run_frames_ = 0;
      }
      break;
    case kAcquisitionStop:
      if (value != 1) return st::kInvalidParameter;
      acquiring_ = false;
      pending_triggers_ = 0;
      break;
    case kTriggerSoftware:
      if (value != 1) return st::kInvalidParameter;
      if (!acquiring_ || (acquisition_control_ & kTriggerModeBit) == 0) return st::kAccessDenied;
      if (exposing_ || pending_triggers_ > 0) return st::kBusy;
      if (swallow_ > 0) {
        --swallow_;
        return st::kSuccess;
      }
      ++pending_triggers_;
      break;
    case kExposureTimeRaw:
      if (value < kMinExposureRaw || value > kMaxExposureRaw) return st::kInvalidParameter;
      exposure_raw_ = value;
      break;
    case kGain: {
      const float gain = std::bit_cast<float>(value);
      if (!(gain >= 0.0f && gain <= kMaxGainDb)) return st::kInvalidParameter;  // NaN too
      gain_db_ = gain;
      break;
    }
    case kBlackLevelRaw:
      if (value > kMaxBlackLevelRaw) return st::kInvalidParameter;
      black_level_raw_ = value;
      break;
    case kSensorWidth:
    case kSensorHeight:
    case kPayloadSize:
    case kDeviceTemperature:
    case kAcquisitionStatus:
    case kSizeIncrements:
    case kOffsetIncrements:
      return st::kWriteProtect;
    default:
      return st::kInvalidAddress;
  }
  // U3vDevice never calls a hook with its own lock held, so this nests safely.
  if (payload_changed && device_) device_->set_required_payload_size(payload_size_locked());
  lock.unlock();
  cv_.notify_all();
  return st::kSuccess;
}

ExposureRequest CameraDevice::request_locked() const {
  ExposureRequest r;
  r.exposure_us = double(exposure_raw_) * kExposureStepUs;
  r.gain_db = gain_db_;
  r.black_level_dn = black_level_raw_ / 4.0;
  r.roi.offset_x = static_cast<int>(offset_x_);
  r.roi.offset_y = static_cast<int>(offset_y_);
  r.roi.width = static_cast<int>(width_);
  r.roi.height = static_cast<int>(height_);
  r.roi.binning = 1;
  format_of(pixel_format_, r.format);
  r.frame_index = frame_index_;
  return r;
}

void CameraDevice::expose_loop() {
  std::unique_lock lock(mutex_);
  for (;;) {
    const auto wants_frame = [&] {
      if (!acquiring_) return false;
      if ((acquisition_control_ & kTriggerModeBit) != 0) return pending_triggers_ > 0;
      const bool single = (acquisition_control_ & kAcquisitionModeMask) != 0;
      return !single || free_run_frames_ == 0;
    };
    cv_.wait(lock, [&] { return stopping_ || wants_frame(); });
    if (stopping_) return;
    if (pending_triggers_ > 0) --pending_triggers_;
    ++free_run_frames_;
    exposing_ = true;
    ExposureRequest request = request_locked();
    if (on_exposure_start_) request.noise_key = on_exposure_start_(request);
    ++frame_index_;
    // The exposure takes its time in simulated time; AcquisitionStop or shutdown aborts it.
    const auto until =
        std::chrono::steady_clock::now() + options_.time_scale.to_wall(request.exposure_us * 1e-6);
    const bool aborted = cv_.wait_until(lock, until, [&] { return stopping_ || !acquiring_; });
    if (aborted) {
      exposing_ = false;
      cv_.notify_all();
      if (stopping_) return;
      continue;
    }
    if ((acquisition_control_ & kAcquisitionModeMask) != 0 &&
        (acquisition_control_ & kTriggerModeBit) == 0)
      acquiring_ = false;  // SingleFrame free-run: one frame, then acquisition stops
    lock.unlock();
    Result<std::vector<std::uint8_t>> pixels = source_(request);
    // The frame is queued with the lock held, so that the exposure ends (exposing_ false)
    // before the host can see the frame and trigger again; U3vDevice never calls back into
    // this class with its own lock held, so this nests safely.
    lock.lock();
    Result<void> sent;
    if (pixels) {
      const std::size_t expected = std::size_t(request.roi.width) * request.roi.height *
                                   static_cast<std::size_t>(bytes_per_pixel(request.format));
      if (pixels->size() != expected) {
        sent = make_error(ErrorCode::kInternal,
                          "simulated camera: frame source gave {} bytes, the frame needs {}",
                          pixels->size(), expected);
      } else {
        U3vStreamFrame frame;
        frame.pixels = std::move(*pixels);
        frame.width = static_cast<std::uint32_t>(request.roi.width);
        frame.height = static_cast<std::uint32_t>(request.roi.height);
        frame.offset_x = static_cast<std::uint32_t>(request.roi.offset_x);
        frame.offset_y = static_cast<std::uint32_t>(request.roi.offset_y);
        frame.pixel_format = pfnc_of(request.format);
        sent = device_->send_frame(std::move(frame));
      }
    } else {
      sent = make_error(std::move(pixels).error());
    }
    exposing_ = false;
    if (sent) {
      ++frames_sent_;
    } else {
      ++source_errors_;
      last_error_ = sent.error().message;
    }
    cv_.notify_all();
  }
}

CameraDeviceStatus CameraDevice::status() const {
  CameraDeviceStatus s;
  s.host_connected = device_->host_connected();
  std::lock_guard lock(mutex_);
  const ExposureRequest r = request_locked();
  s.acquiring = acquiring_;
  s.trigger_mode_on = (acquisition_control_ & kTriggerModeBit) != 0;
  s.exposing = exposing_;
  s.roi = r.roi;
  s.format = r.format;
  s.exposure_us = r.exposure_us;
  s.gain_db = r.gain_db;
  s.black_level_dn = r.black_level_dn;
  s.frames_sent = frames_sent_;
  s.source_errors = source_errors_;
  s.last_error = last_error_;
  return s;
}

bool CameraDevice::wait_idle(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  {
    std::unique_lock lock(mutex_);
    if (!cv_.wait_until(lock, deadline, [&] { return !exposing_ && pending_triggers_ == 0; }))
      return false;
  }
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
      deadline - std::chrono::steady_clock::now());
  return device_->wait_stream_idle(std::max(left, std::chrono::milliseconds(0)));
}

void CameraDevice::swallow_triggers(int times) {
  std::lock_guard lock(mutex_);
  swallow_ = times;
}

}  // namespace gonio::sim
