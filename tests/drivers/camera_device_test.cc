// sim::CameraDevice at the register level, through a plain u3v::ControlChannel over its
// sockets: the GenICam XML it serves parses and names its registers, the registers keep
// their rules (a refused write changes nothing and answers the right GenCP status), and a
// software trigger yields one frame of the source's pixels after the exposure time.
#include <gtest/gtest.h>

#include "camera_rig.h"
#include "gonio/genicam/node_map.h"
#include "gonio/u3v/bootstrap.h"
#include "gonio/u3v/control_channel.h"
#include "gonio/u3v/manifest.h"
#include "gonio/u3v/socket_transport.h"
#include "gonio/u3v/stream_receiver.h"

namespace gonio {
namespace {

using namespace std::chrono_literals;
using testing::CameraRig;
constexpr std::uint64_t kBase = sim::CameraDevice::kRegisterBase;

struct Host {
  explicit Host(const u3v::SocketPaths& paths) {
    auto t = u3v::SocketTransport::connect(paths);
    if (!t) {
      ADD_FAILURE() << t.error().message;
      return;
    }
    transport = std::move(*t);
    channel = std::make_unique<u3v::ControlChannel>(*transport);
    if (auto c = channel->configure_from_device(); !c) ADD_FAILURE() << c.error().message;
  }
  std::uint32_t read(std::uint64_t offset) {
    auto v = channel->read_u32(kBase + offset);
    EXPECT_TRUE(v) << v.error().message;
    return v ? *v : 0xDEADBEEF;
  }
  // The error message of a refused write ("" when it succeeded).
  std::string write(std::uint64_t offset, std::uint32_t value) {
    auto r = channel->write_u32(kBase + offset, value);
    return r ? std::string() : r.error().message;
  }
  std::unique_ptr<u3v::SocketTransport> transport;
  std::unique_ptr<u3v::ControlChannel> channel;
};

TEST(CameraDevice, ServesItsXmlZippedOrPlainAndTheParserReadsItsRegisters) {
  for (bool zipped : {true, false}) {
    auto options = CameraRig::default_options();
    options.genicam_zipped = zipped;
    CameraRig rig(options);
    Host host(rig.paths());
    auto info = u3v::read_device_info(*host.channel);
    ASSERT_TRUE(info) << info.error().message;
    EXPECT_EQ(info->manufacturer, "gonio");
    EXPECT_EQ(info->model, "gonio-sim-camera");
    EXPECT_EQ(info->serial_number, "TESTCAM42");
    auto file = u3v::fetch_genicam_file(*host.channel, info->manifest_table_address);
    ASSERT_TRUE(file) << file.error().message;
    EXPECT_EQ(file->zipped(), zipped);
    auto nodes = zipped
                     ? genicam::NodeMap::parse_zipped(file->bytes)
                     : genicam::NodeMap::parse(std::string_view(
                           reinterpret_cast<const char*>(file->bytes.data()), file->bytes.size()));
    ASSERT_TRUE(nodes) << nodes.error().message;
    EXPECT_TRUE(nodes->unsupported().empty());
    EXPECT_EQ(nodes->model_name(), "gonio-sim-camera");
    // Through the node map: the XML's addresses are the device's registers.
    genicam::Port* port = nullptr;
    struct ChannelPort final : genicam::Port {
      u3v::ControlChannel& c;
      explicit ChannelPort(u3v::ControlChannel& ch) : c(ch) {}
      Result<void> read(std::uint64_t a, std::span<std::uint8_t> out) override {
        auto b = c.read_memory(a, out.size());
        if (!b) return make_error(std::move(b).error());
        std::copy(b->begin(), b->end(), out.begin());
        return {};
      }
      Result<void> write(std::uint64_t a, std::span<const std::uint8_t> d) override {
        return c.write_memory(a, d);
      }
    } channel_port(*host.channel);
    port = &channel_port;
    EXPECT_EQ(*nodes->get_integer("SensorWidth", *port), 1280);
    EXPECT_EQ(*nodes->get_integer("SensorHeight", *port), 1024);
    EXPECT_EQ(*nodes->get_integer("PayloadSize", *port), 1280 * 1024 * 2);
    EXPECT_EQ(*nodes->get_enum("PixelFormat", *port), "Mono12");
    EXPECT_DOUBLE_EQ(*nodes->get_float("ExposureTime", *port), 10000.0);
    EXPECT_DOUBLE_EQ(*nodes->get_float("BlackLevel", *port), 16.0);
    EXPECT_DOUBLE_EQ(*nodes->get_float("DeviceTemperature", *port), 38.5);
    EXPECT_EQ(*nodes->get_enum("TriggerMode", *port), "Off");
    EXPECT_FALSE(*nodes->get_bool("AcquisitionActive", *port));
  }
}

TEST(CameraDevice, RefusesInvalidRegisterValuesWithGencpStatusAndKeepsTheOldOne) {
  CameraRig rig;
  Host host(rig.paths());
  // Width: a multiple of 16 within the sensor.
  EXPECT_NE(host.write(0x08, 1000).find("GENCP_INVALID_PARAMETER"), std::string::npos);
  EXPECT_NE(host.write(0x08, 1296).find("GENCP_INVALID_PARAMETER"), std::string::npos);
  EXPECT_NE(host.write(0x08, 0).find("GENCP_INVALID_PARAMETER"), std::string::npos);
  EXPECT_EQ(host.read(0x08), 1280u);
  EXPECT_EQ(host.write(0x08, 640), "");
  EXPECT_EQ(host.read(0x1C), 640u * 1024 * 2);  // PayloadSize follows the ROI
  // OffsetX + Width within the sensor, OffsetX a multiple of 16.
  EXPECT_NE(host.write(0x10, 656).find("GENCP_INVALID_PARAMETER"), std::string::npos);
  EXPECT_NE(host.write(0x10, 8).find("GENCP_INVALID_PARAMETER"), std::string::npos);
  EXPECT_EQ(host.write(0x10, 640), "");
  EXPECT_NE(host.write(0x08, 656).find("GENCP_INVALID_PARAMETER"), std::string::npos);
  // Height even, OffsetY even.
  EXPECT_NE(host.write(0x0C, 3).find("GENCP_INVALID_PARAMETER"), std::string::npos);
  EXPECT_NE(host.write(0x14, 1).find("GENCP_INVALID_PARAMETER"), std::string::npos);
  // PixelFormat: only the three PFNC values.
  EXPECT_NE(host.write(0x18, 0x01080002).find("GENCP_INVALID_PARAMETER"), std::string::npos);
  EXPECT_EQ(host.read(0x18), 0x01100005u);
  EXPECT_EQ(host.write(0x18, 0x01080001), "");
  EXPECT_EQ(host.read(0x1C), 640u * 1024);
  // ExposureTimeRaw 5 … 5 000 000 (10 µs … 10 s), Gain 0 … 24 dB, BlackLevelRaw ≤ 1020.
  EXPECT_NE(host.write(0x30, 4).find("GENCP_INVALID_PARAMETER"), std::string::npos);
  EXPECT_NE(host.write(0x30, 5'000'001).find("GENCP_INVALID_PARAMETER"), std::string::npos);
  EXPECT_EQ(host.read(0x30), 5000u);
  EXPECT_EQ(host.write(0x30, 5), "");
  EXPECT_NE(host.write(0x34, std::bit_cast<std::uint32_t>(24.5f)).find("INVALID_PARAMETER"),
            std::string::npos);
  EXPECT_NE(host.write(0x34, std::bit_cast<std::uint32_t>(std::nanf(""))).find("INVALID"),
            std::string::npos);
  EXPECT_NE(host.write(0x38, 1021).find("GENCP_INVALID_PARAMETER"), std::string::npos);
  EXPECT_EQ(host.read(0x38), 64u);
  // AcquisitionControl: only Software trigger source, modes 0 and 1, no stray bits.
  EXPECT_NE(host.write(0x20, 0x10).find("GENCP_INVALID_PARAMETER"), std::string::npos);
  EXPECT_NE(host.write(0x20, 0x200).find("GENCP_INVALID_PARAMETER"), std::string::npos);
  EXPECT_NE(host.write(0x20, 0x2).find("GENCP_INVALID_PARAMETER"), std::string::npos);
  // Read-only and write-only registers.
  EXPECT_NE(host.write(0x00, 640).find("GENCP_WRITE_PROTECT"), std::string::npos);
  EXPECT_NE(host.write(0x1C, 1).find("GENCP_WRITE_PROTECT"), std::string::npos);
  auto wo = host.channel->read_u32(kBase + 0x24);
  ASSERT_FALSE(wo);
  EXPECT_NE(wo.error().message.find("GENCP_ACCESS_DENIED"), std::string::npos);
  // Commands take 1 only; a trigger while not acquiring is refused.
  EXPECT_NE(host.write(0x24, 2).find("GENCP_INVALID_PARAMETER"), std::string::npos);
  EXPECT_NE(host.write(0x2C, 1).find("GENCP_ACCESS_DENIED"), std::string::npos);
  // While acquiring, the ROI, the format and the acquisition mode are locked.
  EXPECT_EQ(host.write(0x24, 1), "");
  EXPECT_EQ(host.read(0x40), 1u);
  EXPECT_NE(host.write(0x08, 320).find("GENCP_ACCESS_DENIED"), std::string::npos);
  EXPECT_NE(host.write(0x18, 0x01100007).find("GENCP_ACCESS_DENIED"), std::string::npos);
  EXPECT_NE(host.write(0x20, 0x100).find("GENCP_ACCESS_DENIED"), std::string::npos);
  EXPECT_EQ(host.write(0x20, 0x1), "");  // the trigger mode is not locked
  EXPECT_EQ(host.write(0x28, 1), "");
  EXPECT_EQ(host.read(0x40), 0u);
  EXPECT_EQ(host.write(0x08, 320), "");
}

TEST(CameraDevice, SoftwareTriggerSendsOneFrameAfterTheExposureInSimulatedTime) {
  auto options = CameraRig::default_options();
  options.time_scale = TimeScale(10.0);  // 1 s of exposure is 100 ms of wall time
  CameraRig rig(options);
  Host host(rig.paths());
  ASSERT_EQ(host.write(0x08, 64), "");
  ASSERT_EQ(host.write(0x0C, 8), "");
  ASSERT_EQ(host.write(0x10, 32), "");
  ASSERT_EQ(host.write(0x14, 4), "");
  ASSERT_EQ(host.write(0x30, 500'000), "");  // 1 s
  ASSERT_EQ(host.write(0x20, 0x1), "");      // trigger On, Software, Continuous
  auto sirm = u3v::find_sirm(*host.channel);
  ASSERT_TRUE(sirm);
  u3v::StreamReceiver stream(*host.channel, *host.transport, *sirm);
  ASSERT_TRUE(stream.configure());
  EXPECT_EQ(stream.layout().required_payload_size, 64u * 8 * 2);
  ASSERT_TRUE(stream.start());
  ASSERT_EQ(host.write(0x24, 1), "");
  // Acquiring with trigger On: nothing comes until the trigger.
  auto none = stream.receive_frame(150ms);
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error().code, ErrorCode::kTimeout);
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(host.write(0x2C, 1), "");
  EXPECT_NE(host.write(0x2C, 1).find("GENCP_BUSY"), std::string::npos);  // still exposing
  auto frame = stream.receive_frame(2000ms);
  const auto waited = std::chrono::steady_clock::now() - t0;
  ASSERT_TRUE(frame) << frame.error().message;
  EXPECT_GE(waited, 95ms);  // the exposure took its 1 s of simulated time
  EXPECT_EQ(frame->width, 64u);
  EXPECT_EQ(frame->height, 8u);
  EXPECT_EQ(frame->offset_x, 32u);
  EXPECT_EQ(frame->pixel_format, 0x01100005u);
  const sim::ExposureRequest r = rig.last_request();
  EXPECT_DOUBLE_EQ(r.exposure_us, 1e6);
  EXPECT_EQ(r.roi.offset_y, 4);
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 64; ++x) {
      const std::size_t i = 2 * (std::size_t(y) * 64 + x);
      const std::uint32_t v = frame->pixels[i] | (frame->pixels[i + 1] << 8);
      ASSERT_EQ(v, testing::synthetic_dn(32 + x, 4 + y, r.frame_index)) << x << "," << y;
    }
  // Only one frame per trigger.
  auto extra = stream.receive_frame(150ms);
  EXPECT_FALSE(extra);
  EXPECT_EQ(rig.device->status().frames_sent, 1u);
}

TEST(CameraDevice, FreeRunsWithTriggerOffAndSingleFrameStopsAfterOne) {
  CameraRig rig;
  Host host(rig.paths());
  ASSERT_EQ(host.write(0x08, 32), "");
  ASSERT_EQ(host.write(0x0C, 2), "");
  ASSERT_EQ(host.write(0x30, 5), "");
  ASSERT_EQ(host.write(0x20, 0x100), "");  // trigger Off, SingleFrame
  auto sirm = u3v::find_sirm(*host.channel);
  ASSERT_TRUE(sirm);
  u3v::StreamReceiver stream(*host.channel, *host.transport, *sirm);
  ASSERT_TRUE(stream.configure());
  ASSERT_TRUE(stream.start());
  ASSERT_EQ(host.write(0x24, 1), "");
  auto frame = stream.receive_frame(2000ms);
  ASSERT_TRUE(frame) << frame.error().message;
  EXPECT_FALSE(stream.receive_frame(150ms));
  EXPECT_EQ(host.read(0x40), 0u);  // acquisition stopped by itself
  // Continuous: frames keep coming until AcquisitionStop.
  ASSERT_EQ(host.write(0x20, 0x000), "");
  ASSERT_EQ(host.write(0x24, 1), "");
  std::uint64_t last = frame->block_id;
  for (int i = 0; i < 3; ++i) {
    auto f = stream.receive_frame(2000ms);
    ASSERT_TRUE(f) << f.error().message;
    EXPECT_GT(f->block_id, last);
    last = f->block_id;
  }
  ASSERT_EQ(host.write(0x28, 1), "");
}

TEST(CameraDevice, RejectsBadOptions) {
  testing::TempDir dir;
  auto source = [](const sim::ExposureRequest& r) { return testing::synthetic_frame(r); };
  sim::CameraDeviceOptions o;
  o.sensor_width = 1000;
  auto bad = sim::CameraDevice::start(u3v::SocketPaths::in(dir.path()), o, source);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("sensor width 1000"), std::string::npos);
  o = {};
  o.exposure_us = 5;
  bad = sim::CameraDevice::start(u3v::SocketPaths::in(dir.path()), o, source);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("exposure 5"), std::string::npos);
  bad = sim::CameraDevice::start(u3v::SocketPaths::in(dir.path()), {}, nullptr);
  ASSERT_FALSE(bad);
}

}  // namespace
}  // namespace gonio
