#include "gonio/drivers/u3v_camera.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "gencp_port.h"
#include "gonio/genicam/node_map.h"
#include "gonio/u3v/bootstrap.h"
#include "gonio/u3v/control_channel.h"
#include "gonio/u3v/libusb_transport.h"
#include "gonio/u3v/manifest.h"
#include "gonio/u3v/stream_receiver.h"
#include "gonio/u3v/usb_discovery.h"

namespace gonio::drivers {

using std::chrono::milliseconds;

// Everything that lives as long as one connection to the camera.
class U3vCameraSession {
 public:
  std::unique_ptr<u3v::Transport> transport;
  std::unique_ptr<u3v::ControlChannel> channel;
  std::unique_ptr<GencpPort> port;
  std::optional<genicam::NodeMap> nodes;
  std::unique_ptr<u3v::StreamReceiver> stream;
  u3v::DeviceInfo info;
  std::uint64_t sirm = 0;
  bool armed = false;  // trigger mode set, stream enabled, AcquisitionStart done

  Result<void> require(std::string_view feature) const {
    if (nodes->contains(feature)) return {};
    return make_error(ErrorCode::kNotReady,
                      "feature {} is not in the camera's GenICam XML (model {} of {})", feature,
                      nodes->model_name(), nodes->vendor_name());
  }
  Result<double> get_float(std::string_view f) const {
    GONIO_TRY(require(f));
    return nodes->get_float(f, *port);
  }
  Result<void> set_float(std::string_view f, double v) {
    GONIO_TRY(require(f));
    return nodes->set_float(f, v, *port);
  }
  Result<std::int64_t> get_integer(std::string_view f) const {
    GONIO_TRY(require(f));
    return nodes->get_integer(f, *port);
  }
  Result<void> set_integer(std::string_view f, std::int64_t v) {
    GONIO_TRY(require(f));
    return nodes->set_integer(f, v, *port);
  }
  Result<void> set_enum(std::string_view f, std::string_view v) {
    GONIO_TRY(require(f));
    return nodes->set_enum(f, v, *port);
  }
  Result<void> execute(std::string_view f) {
    GONIO_TRY(require(f));
    return nodes->execute(f, *port);
  }
  // An optional feature: NaN when the camera has none.
  Result<double> optional_float(std::string_view f) const {
    if (!nodes->contains(f)) return std::numeric_limits<double>::quiet_NaN();
    return nodes->get_float(f, *port);
  }

  Result<void> disarm() {
    if (!armed) return {};
    armed = false;
    auto stop = execute("AcquisitionStop");
    auto stream_stop = stream->stop();
    if (!stop) return stop;
    return stream_stop;
  }

  Result<void> arm() {
    if (armed) return {};
    // SFNC: the trigger features apply to the selected trigger; FrameStart is the one.
    if (nodes->contains("TriggerSelector")) GONIO_TRY(set_enum("TriggerSelector", "FrameStart"));
    if (nodes->contains("AcquisitionMode")) GONIO_TRY(set_enum("AcquisitionMode", "Continuous"));
    GONIO_TRY(set_enum("TriggerSource", "Software"));
    GONIO_TRY(set_enum("TriggerMode", "On"));
    // A fresh receiver: the device counts block ids from 0 again at each stream enable
    // (sim::U3vDevice does; U3V devices reset theirs with the stream), which the receiver
    // would otherwise take for a repeated block.
    stream = std::make_unique<u3v::StreamReceiver>(*channel, *transport, sirm);
    GONIO_TRY(stream->configure());
    GONIO_TRY(stream->start());
    if (auto start = execute("AcquisitionStart"); !start) {
      (void)stream->stop();
      return start;
    }
    armed = true;
    return {};
  }
};

namespace {

int bytes_per_sample(PixelFormat f) {
  return f == PixelFormat::kMono8 ? 1 : 2;
}

bool known_format(std::uint32_t pfnc) {
  return pfnc == static_cast<std::uint32_t>(PixelFormat::kMono8) ||
         pfnc == static_cast<std::uint32_t>(PixelFormat::kMono12) ||
         pfnc == static_cast<std::uint32_t>(PixelFormat::kMono16);
}

std::string access_text(const Result<genicam::Access>& a) {
  return a ? std::string(genicam::to_string(a->mode)) : std::string("?");
}

// Whole numbers without exponent ("10000000", not "1e+07"), others in their shortest form.
std::string format_number(double v) {
  if (std::isfinite(v) && v == std::floor(v) && std::abs(v) < 1e15)
    return fmt::format("{}", static_cast<long long>(v));
  return fmt::format("{}", v);
}

}  // namespace

U3vCamera::U3vCamera(Opener opener) : opener_(std::move(opener)) {}

U3vCamera::~U3vCamera() {
  (void)stop();
}

Result<std::unique_ptr<U3vCamera>> U3vCamera::open(Opener opener) {
  std::unique_ptr<U3vCamera> camera(new U3vCamera(std::move(opener)));
  std::lock_guard lock(camera->mutex_);
  GONIO_TRY(camera->connect_locked());
  return camera;
}

Result<std::unique_ptr<U3vCamera>> U3vCamera::open_socket(const u3v::SocketPaths& paths) {
  return open([paths]() -> Result<std::unique_ptr<u3v::Transport>> {
    auto t = u3v::SocketTransport::connect(paths);
    if (!t) return make_error(std::move(t).error());
    return std::unique_ptr<u3v::Transport>(std::move(*t));
  });
}

Result<std::unique_ptr<U3vCamera>> U3vCamera::open_usb(const std::string& selector_text) {
  auto selector = u3v::parse_usb_selector(selector_text);
  if (!selector) return make_error(std::move(selector).error().with_context("camera usb selector"));
  auto context = u3v::UsbContext::create();
  if (!context) return make_error(std::move(context).error().with_context("camera"));
  return open([ctx = *context, sel = *selector]() -> Result<std::unique_ptr<u3v::Transport>> {
    auto t = u3v::LibusbTransport::open(ctx, sel);
    if (!t) return make_error(std::move(t).error());
    return std::unique_ptr<u3v::Transport>(std::move(*t));
  });
}

std::string U3vCamera::name() const {
  if (session_ && session_->nodes)
    return fmt::format("camera {} {} ({})", session_->info.model, session_->info.serial_number,
                       transport_name_);
  return fmt::format("camera ({})", transport_name_.empty() ? "not open" : transport_name_);
}

Result<void> U3vCamera::connect_locked() {
  auto session = std::make_unique<U3vCameraSession>();
  auto transport = opener_();
  if (!transport) return make_error(std::move(transport).error().with_context("camera"));
  session->transport = std::move(*transport);
  transport_name_ = session->transport->describe();
  const auto fail = [&](Error e) {
    return make_error(std::move(e).with_context(fmt::format("camera ({})", transport_name_)));
  };
  session->channel = std::make_unique<u3v::ControlChannel>(*session->transport);
  if (auto c = session->channel->configure_from_device(); !c) return fail(std::move(c).error());
  auto info = u3v::read_device_info(*session->channel);
  if (!info) return fail(std::move(info).error());
  session->info = *info;
  auto file = u3v::fetch_genicam_file(*session->channel, info->manifest_table_address);
  if (!file) return fail(std::move(file).error());
  auto nodes = file->zipped()
                   ? genicam::NodeMap::parse_zipped(file->bytes)
                   : genicam::NodeMap::parse(std::string_view(
                         reinterpret_cast<const char*>(file->bytes.data()), file->bytes.size()));
  if (!nodes) return fail(std::move(nodes).error().with_context("GenICam XML"));
  session->nodes.emplace(std::move(*nodes));
  session->port = std::make_unique<GencpPort>(*session->channel);
  auto sirm = u3v::find_sirm(*session->channel);
  if (!sirm) return fail(std::move(sirm).error());
  session->sirm = *sirm;
  session->stream =
      std::make_unique<u3v::StreamReceiver>(*session->channel, *session->transport, *sirm);
  // A camera left acquiring by a previous host: stop it, so that ROI and format are free.
  // Its stream may still be enabled too (a host killed mid-grab never disabled it), and a
  // device refuses the SIRM sizes while it is: disable it before the first arm configures.
  if (session->nodes->contains("AcquisitionStop")) (void)session->execute("AcquisitionStop");
  (void)session->stream->stop();
  session_ = std::move(session);
  return {};
}

Result<U3vCameraSession*> U3vCamera::session_locked() {
  if (session_) return session_.get();
  GONIO_TRY(connect_locked());
  ++reconnects_;
  if (auto r = restore_locked(); !r) {
    return make_error(std::move(r).error().with_context(
        fmt::format("{}: restoring the settings after reconnecting", name())));
  }
  return session_.get();
}

Result<void> U3vCamera::restore_locked() {
  U3vCameraSession& s = *session_;
  if (format_) GONIO_TRY(s.set_enum("PixelFormat", to_string(*format_)));
  if (roi_) {
    GONIO_TRY(s.set_integer("OffsetX", 0));
    GONIO_TRY(s.set_integer("OffsetY", 0));
    GONIO_TRY(s.set_integer("Width", roi_->width));
    GONIO_TRY(s.set_integer("Height", roi_->height));
    GONIO_TRY(s.set_integer("OffsetX", roi_->x));
    GONIO_TRY(s.set_integer("OffsetY", roi_->y));
  }
  if (exposure_) GONIO_TRY(s.set_float("ExposureTime", *exposure_));
  if (gain_) GONIO_TRY(s.set_float("Gain", *gain_));
  if (black_level_) GONIO_TRY(s.set_float("BlackLevel", *black_level_));
  return {};
}

template <typename F>
auto U3vCamera::with_session(F&& f) -> decltype(f(std::declval<U3vCameraSession&>())) {
  std::lock_guard lock(mutex_);
  auto s = session_locked();
  if (!s) return make_error(std::move(s).error());
  auto result = f(**s);
  if (!result && result.error().code == ErrorCode::kIo) {
    // The link is gone (the device restarted, a cable was pulled): reopen it once and try
    // again; if that fails too, the next call tries again.
    session_.reset();
    auto again = session_locked();
    if (!again) return make_error(std::move(again).error());
    result = f(**again);
    if (!result && result.error().code == ErrorCode::kIo) session_.reset();
  }
  if (!result) return make_error(std::move(result).error().with_context(name()));
  return result;
}

Result<void> U3vCamera::stop() {
  std::lock_guard lock(mutex_);
  if (!session_) return {};
  auto r = session_->disarm();
  if (!r && r.error().code == ErrorCode::kIo) session_.reset();
  return r;
}

Result<CameraIdentity> U3vCamera::identity() {
  return with_session([&](U3vCameraSession& s) -> Result<CameraIdentity> {
    CameraIdentity id;
    id.vendor = s.info.manufacturer;
    id.model = s.info.model;
    id.serial = s.info.serial_number;
    id.device_version = s.info.device_version;
    id.user_name = s.info.user_defined_name;
    id.transport = s.transport->describe();
    for (auto [feature, fallback, out] :
         {std::tuple{"SensorWidth", "Width", &id.sensor_width},
          std::tuple{"SensorHeight", "Height", &id.sensor_height}}) {
      if (s.nodes->contains(feature)) {
        auto v = s.nodes->get_integer(feature, *s.port);
        if (!v) return make_error(std::move(v).error());
        *out = static_cast<int>(*v);
      } else if (s.nodes->contains(fallback)) {
        auto r = s.nodes->integer_range(fallback, *s.port);
        if (!r) return make_error(std::move(r).error());
        *out = static_cast<int>(r->max);
      }
    }
    return id;
  });
}

Result<std::vector<FeatureInfo>> U3vCamera::features() {
  return with_session([&](U3vCameraSession& s) -> Result<std::vector<FeatureInfo>> {
    std::vector<FeatureInfo> out;
    std::set<std::string> seen;
    // Depth-first through the categories from Root, each feature once.
    std::vector<std::string> todo{"Root"};
    while (!todo.empty()) {
      const std::string node = todo.back();
      todo.pop_back();
      if (!seen.insert(node).second) continue;
      auto kind = s.nodes->kind(node);
      if (!kind) continue;
      if (*kind == genicam::NodeKind::kCategory) {
        auto children = s.nodes->features(node);
        if (!children) return make_error(std::move(children).error());
        for (auto it = children->rbegin(); it != children->rend(); ++it)
          todo.push_back(*it);
        continue;
      }
      FeatureInfo f;
      f.name = node;
      f.unit = std::string(s.nodes->unit(node));
      auto access = s.nodes->access(node, *s.port);
      f.access = access_text(access);
      if (access && access->readable()) {
        auto v = s.nodes->value_as_text(node, *s.port);
        f.value = v ? *v : "(error: " + v.error().message + ")";
      } else if (*kind == genicam::NodeKind::kCommand) {
        f.value = "(command)";
      }
      switch (*kind) {
        case genicam::NodeKind::kInteger: {
          if (auto r = s.nodes->integer_range(node, *s.port))
            f.range = r->inc != 1 ? fmt::format("{} … {} step {}", r->min, r->max, r->inc)
                                  : fmt::format("{} … {}", r->min, r->max);
          break;
        }
        case genicam::NodeKind::kFloat: {
          if (auto r = s.nodes->float_range(node, *s.port)) {
            f.range = fmt::format("{} … {}", format_number(r->min), format_number(r->max));
            if (r->inc) f.range += " step " + format_number(*r->inc);
          }
          break;
        }
        case genicam::NodeKind::kEnumeration: {
          if (auto entries = s.nodes->enum_entries(node, *s.port)) {
            for (const auto& e : *entries) {
              if (!e.available) continue;
              if (!f.range.empty()) f.range += "|";
              f.range += e.symbolic;
            }
          }
          break;
        }
        case genicam::NodeKind::kBoolean:
          f.range = "true|false";
          break;
        default:
          break;
      }
      out.push_back(std::move(f));
    }
    return out;
  });
}

Result<void> U3vCamera::set_exposure_us(double exposure_us) {
  auto r =
      with_session([&](U3vCameraSession& s) { return s.set_float("ExposureTime", exposure_us); });
  if (r) exposure_ = exposure_us;
  return r;
}
Result<double> U3vCamera::exposure_us() {
  return with_session([&](U3vCameraSession& s) { return s.get_float("ExposureTime"); });
}
Result<void> U3vCamera::set_gain_db(double gain_db) {
  auto r = with_session([&](U3vCameraSession& s) { return s.set_float("Gain", gain_db); });
  if (r) gain_ = gain_db;
  return r;
}
Result<double> U3vCamera::gain_db() {
  return with_session([&](U3vCameraSession& s) { return s.get_float("Gain"); });
}
Result<void> U3vCamera::set_black_level(double dn) {
  auto r = with_session([&](U3vCameraSession& s) { return s.set_float("BlackLevel", dn); });
  if (r) black_level_ = dn;
  return r;
}
Result<double> U3vCamera::black_level() {
  return with_session([&](U3vCameraSession& s) { return s.get_float("BlackLevel"); });
}

Result<void> U3vCamera::set_pixel_format(PixelFormat format) {
  auto r = with_session([&](U3vCameraSession& s) -> Result<void> {
    GONIO_TRY(s.require("PixelFormat"));
    GONIO_TRY(s.disarm());
    return s.set_enum("PixelFormat", to_string(format));
  });
  if (r) format_ = format;
  return r;
}

Result<PixelFormat> U3vCamera::pixel_format() {
  return with_session([&](U3vCameraSession& s) -> Result<PixelFormat> {
    GONIO_TRY(s.require("PixelFormat"));
    auto name = s.nodes->get_enum("PixelFormat", *s.port);
    if (!name) return make_error(std::move(name).error());
    return parse_pixel_format(*name);
  });
}

Result<void> U3vCamera::set_roi(const Roi& roi) {
  auto r = with_session([&](U3vCameraSession& s) -> Result<void> {
    for (const char* f : {"Width", "Height", "OffsetX", "OffsetY"})
      GONIO_TRY(s.require(f));
    GONIO_TRY(s.disarm());
    // Offsets to their minimum first, so that the new size is never refused for the old
    // offsets.
    for (const char* f : {"OffsetX", "OffsetY"}) {
      auto range = s.nodes->integer_range(f, *s.port);
      if (!range) return make_error(std::move(range).error());
      GONIO_TRY(s.set_integer(f, range->min));
    }
    GONIO_TRY(s.set_integer("Width", roi.width));
    GONIO_TRY(s.set_integer("Height", roi.height));
    GONIO_TRY(s.set_integer("OffsetX", roi.x));
    return s.set_integer("OffsetY", roi.y);
  });
  if (r) roi_ = roi;
  return r;
}

Result<Roi> U3vCamera::roi() {
  return with_session([&](U3vCameraSession& s) -> Result<Roi> {
    Roi roi;
    for (auto [f, out] : {std::pair{"OffsetX", &roi.x}, std::pair{"OffsetY", &roi.y},
                          std::pair{"Width", &roi.width}, std::pair{"Height", &roi.height}}) {
      auto v = s.get_integer(f);
      if (!v) return make_error(std::move(v).error());
      *out = static_cast<int>(*v);
    }
    return roi;
  });
}

Result<RoiLimits> U3vCamera::roi_limits() {
  return with_session([&](U3vCameraSession& s) -> Result<RoiLimits> {
    for (const char* f : {"Width", "Height", "OffsetX", "OffsetY"})
      GONIO_TRY(s.require(f));
    // Cameras bound a size by its offset (Max = sensor − offset), or the offset by the size,
    // or both: read with the offsets at their minimum, the sensor's extent is then the smaller
    // of offset + the size's Max and size + the offset's Max. The offsets are put back.
    std::int64_t offsets[2] = {0, 0}, minima[2] = {0, 0};
    const char* offset_names[2] = {"OffsetX", "OffsetY"};
    for (int i = 0; i < 2; ++i) {
      auto v = s.get_integer(offset_names[i]);
      if (!v) return make_error(std::move(v).error());
      auto r = s.nodes->integer_range(offset_names[i], *s.port);
      if (!r) return make_error(std::move(r).error());
      offsets[i] = *v;
      minima[i] = r->min;
    }
    const bool moved = offsets[0] != minima[0] || offsets[1] != minima[1];
    if (moved) {
      GONIO_TRY(s.disarm());
      for (int i = 0; i < 2; ++i)
        GONIO_TRY(s.set_integer(offset_names[i], minima[i]));
    }
    const auto span = [&](const char* size, const char* offset) -> Result<RoiSpan> {
      auto sr = s.nodes->integer_range(size, *s.port);
      if (!sr) return make_error(std::move(sr).error());
      auto orr = s.nodes->integer_range(offset, *s.port);
      if (!orr) return make_error(std::move(orr).error());
      auto sv = s.get_integer(size);
      if (!sv) return make_error(std::move(sv).error());
      // Bounds far beyond any sensor (an unbounded 64-bit register) are capped before adding.
      const auto cap = [](std::int64_t v) {
        constexpr std::int64_t kCap = std::int64_t{1} << 31;
        return std::clamp(v, -kCap, kCap);
      };
      const std::int64_t extent = std::min(cap(orr->min) + cap(sr->max), cap(*sv) + cap(orr->max));
      const auto fits = [](std::int64_t v) { return v >= 0 && v <= (std::int64_t{1} << 30); };
      if (!fits(extent) || !fits(sr->min) || !fits(sr->inc) || !fits(orr->min) || !fits(orr->inc))
        return make_error(ErrorCode::kDeviceFault,
                          "camera: {} ({} … {} step {}) and {} ({} … {} step {}) do not describe "
                          "a sensor",
                          size, sr->min, sr->max, sr->inc, offset, orr->min, orr->max, orr->inc);
      RoiSpan out;
      out.extent = static_cast<int>(extent);
      out.size_min = static_cast<int>(sr->min);
      out.size_inc = static_cast<int>(sr->inc);
      out.offset_min = static_cast<int>(orr->min);
      out.offset_inc = static_cast<int>(orr->inc);
      return out;
    };
    auto x = span("Width", "OffsetX");
    auto y = span("Height", "OffsetY");
    if (moved) {
      for (int i = 0; i < 2; ++i)
        GONIO_TRY(s.set_integer(offset_names[i], offsets[i]));
    }
    if (!x) return make_error(std::move(x).error());
    if (!y) return make_error(std::move(y).error());
    RoiLimits limits;
    limits.x = *x;
    limits.y = *y;
    if (auto ok = limits.validate(); !ok)
      return make_error(ErrorCode::kDeviceFault, "camera: {}", ok.error().message);
    return limits;
  });
}

Result<Frame> U3vCamera::grab(milliseconds timeout) {
  return with_session([&](U3vCameraSession& s) -> Result<Frame> {
    Frame frame;
    auto exposure = s.get_float("ExposureTime");
    if (!exposure) return make_error(std::move(exposure).error());
    auto gain = s.optional_float("Gain");
    if (!gain) return make_error(std::move(gain).error());
    auto black = s.optional_float("BlackLevel");
    if (!black) return make_error(std::move(black).error());
    frame.meta.exposure_us = *exposure;
    frame.meta.gain_db = *gain;
    frame.meta.black_level = *black;

    GONIO_TRY(s.arm());
    // Whatever is queued on the stream before this trigger is not its frame (a late frame
    // of an earlier grab, or of a trigger the device saw twice): drop it.
    GONIO_TRY(s.transport->stream_flush());
    if (auto t = s.execute("TriggerSoftware"); !t) {
      (void)s.disarm();
      return make_error(std::move(t).error());
    }
    const auto wait = milliseconds(static_cast<long long>(std::ceil(*exposure / 1000.0))) + timeout;
    auto received = s.stream->receive_frame(wait);
    if (!received) {
      // Disarm, so that a frame arriving late is flushed at the next arm, not taken for the
      // next trigger's.
      (void)s.disarm();
      Error e = std::move(received).error();
      if (e.code == ErrorCode::kTimeout)
        e.message = fmt::format("no frame within {} ms (exposure {} µs + timeout {} ms): {}",
                                wait.count(), *exposure, timeout.count(), e.message);
      return make_error(std::move(e));
    }
    if (!known_format(received->pixel_format)) {
      (void)s.disarm();
      return make_error(ErrorCode::kProtocol,
                        "frame {} has pixel format 0x{:08X}, not Mono8, Mono12 or Mono16",
                        received->block_id, received->pixel_format);
    }
    const auto format = static_cast<PixelFormat>(received->pixel_format);
    const std::size_t count = std::size_t{received->width} * received->height;
    const int bps = bytes_per_sample(format);
    if (received->pixels.size() != count * static_cast<std::size_t>(bps)) {
      (void)s.disarm();
      return make_error(ErrorCode::kProtocol, "frame {}: {} bytes for {} × {} {} pixels",
                        received->block_id, received->pixels.size(), received->width,
                        received->height, to_string(format));
    }
    frame.pixels.resize(count);
    const std::uint8_t* p = received->pixels.data();
    if (bps == 1) {
      for (std::size_t i = 0; i < count; ++i)
        frame.pixels[i] = p[i];
    } else {
      // Mono12 unpacked: 12 bits LSB-aligned, upper 4 bits zero (PFNC); Mono16 full range.
      const std::uint16_t mask = format == PixelFormat::kMono12 ? 0x0FFF : 0xFFFF;
      for (std::size_t i = 0; i < count; ++i)
        frame.pixels[i] = static_cast<std::uint16_t>((p[2 * i] | (p[2 * i + 1] << 8)) & mask);
    }
    frame.meta.block_id = received->block_id;
    frame.meta.device_timestamp_ns = received->timestamp;
    frame.meta.format = format;
    frame.meta.roi = Roi{static_cast<int>(received->offset_x), static_cast<int>(received->offset_y),
                         static_cast<int>(received->width), static_cast<int>(received->height)};
    return frame;
  });
}

}  // namespace gonio::drivers
