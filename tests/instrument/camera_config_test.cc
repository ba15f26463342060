// The [camera] table of the instrument configuration: the shipped example, each key read,
// every bad value an error naming the file, the line, the key and the value; and
// DeviceFactory opening the camera it names (against sim::CameraDevice) with the initial
// settings applied.
#include "gonio/drivers/camera_config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "gonio/instrument/instrument.h"
#include "gonio/drivers/camera_open.h"
#include "gonio/instrument/instrument_config.h"
#include "gonio/sim/camera_device.h"
#include "test_env.h"

namespace gonio::instrument {
namespace {

using ::testing::HasSubstr;

Result<drivers::CameraConfig> parse(const std::string& body) {
  auto doc = TomlTable::parse_string("[camera]\n" + body, "cfg.toml");
  if (!doc) return make_error(doc.error());
  auto t = doc->table("camera");
  if (!t) return make_error(t.error());
  return drivers::parse_camera_config(*t);
}

std::string error_of(const std::string& body) {
  auto c = parse(body);
  EXPECT_FALSE(c) << body;
  return c ? std::string() : c.error().message;
}

TEST(CameraConfig, ExampleHasTheSimulatedCamera) {
  auto cfg = load_instrument_config(testing::source_path("examples/ref4-sim.toml"));
  ASSERT_TRUE(cfg) << cfg.error().message;
  ASSERT_TRUE(cfg->camera.has_value());
  EXPECT_EQ(cfg->camera->kind, drivers::CameraConfig::Kind::kSocket);
  EXPECT_EQ(drivers::camera_socket_paths(*cfg->camera).control, "/tmp/gonio-sim/camera.control");
  EXPECT_EQ(drivers::camera_socket_paths(*cfg->camera).stream, "/tmp/gonio-sim/camera.stream");
  EXPECT_EQ(cfg->camera->timeout.count(), 1000);
  EXPECT_DOUBLE_EQ(cfg->camera->exposure_us.value_or(0), 10000);
  EXPECT_EQ(cfg->camera->pixel_format, gonio::PixelFormat::kMono12);
}

TEST(CameraConfig, ReadsEveryKey) {
  auto c = parse(
      "usb = \"serial:S123\"\ntimeout_ms = 250\nexposure_us = 500.5\ngain_db = 3\n"
      "black_level = 12.5\npixel_format = \"Mono16\"\n");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->kind, drivers::CameraConfig::Kind::kUsb);
  EXPECT_EQ(c->usb_selector, "serial:S123");
  EXPECT_EQ(c->timeout.count(), 250);
  EXPECT_DOUBLE_EQ(*c->exposure_us, 500.5);
  EXPECT_DOUBLE_EQ(*c->gain_db, 3);
  EXPECT_DOUBLE_EQ(*c->black_level, 12.5);
  EXPECT_EQ(c->pixel_format, gonio::PixelFormat::kMono16);
  auto minimal = parse("socket = \"/run/cam\"\n");
  ASSERT_TRUE(minimal) << minimal.error().message;
  EXPECT_FALSE(minimal->exposure_us.has_value());
  EXPECT_FALSE(minimal->pixel_format.has_value());
  EXPECT_EQ(minimal->timeout.count(), 1000);
}

TEST(CameraConfig, BadValuesNameKeyAndValue) {
  EXPECT_THAT(error_of("timeout_ms = 5\n"), HasSubstr("exactly one of socket"));
  EXPECT_THAT(error_of("socket = \"/a\"\nusb = \"1ab2:0001\"\n"), HasSubstr("not both"));
  EXPECT_THAT(error_of("socket = \"\"\n"), HasSubstr("cfg.toml:2: camera.socket = \"\""));
  EXPECT_THAT(error_of("socket = 3\n"), HasSubstr("camera.socket"));
  EXPECT_THAT(error_of("socket = \"/a\"\npixel_format = \"Mono10\"\n"),
              HasSubstr("cfg.toml:3: camera.pixel_format: pixel format \"Mono10\" is not one of"));
  EXPECT_THAT(error_of("socket = \"/a\"\nexposure_us = -4\n"),
              HasSubstr("cfg.toml:3: camera.exposure_us = -4: must be within"));
  EXPECT_THAT(error_of("socket = \"/a\"\ntimeout_ms = 0\n"), HasSubstr("camera.timeout_ms"));
  EXPECT_THAT(error_of("socket = \"/a\"\nexposure = 10\n"),
              HasSubstr("cfg.toml:3: camera.exposure: unknown key (known keys: socket, usb"));
}

// The data sheet an uncalibrated run plans its brackets with: the reference camera's figures
// by default (docs/reference.md §1.7), each key its own, each bound named.
TEST(CameraConfig, ReadsTheSensorsDatasheet) {
  auto d = parse("socket = \"/a\"\n");
  ASSERT_TRUE(d) << d.error().message;
  const drivers::SensorDatasheet reference;
  EXPECT_EQ(d->datasheet.conversion_gain_e_per_dn, 2.5);
  EXPECT_EQ(d->datasheet.read_noise_e, 5);
  EXPECT_EQ(d->datasheet.dark_current_e_per_s, 10);
  EXPECT_EQ(d->datasheet.full_well_e, 10000);
  EXPECT_EQ(d->datasheet.adc_bits, 12);
  EXPECT_EQ(d->datasheet.saturation_fraction, reference.saturation_fraction);
  auto c = parse(
      "socket = \"/a\"\n[camera.datasheet]\nconversion_gain_e_per_dn = 0.6\nread_noise_e = 2.2\n"
      "dark_current_e_per_s = 1.5\nfull_well_e = 32000\nadc_bits = 16\nsaturation_fraction = "
      "0.95\n");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->datasheet.conversion_gain_e_per_dn, 0.6);
  EXPECT_EQ(c->datasheet.read_noise_e, 2.2);
  EXPECT_EQ(c->datasheet.dark_current_e_per_s, 1.5);
  EXPECT_EQ(c->datasheet.full_well_e, 32000);
  EXPECT_EQ(c->datasheet.adc_bits, 16);
  EXPECT_EQ(c->datasheet.saturation_fraction, 0.95);
  EXPECT_TRUE(c->datasheet.validate());
  const std::string head = "socket = \"/a\"\n[camera.datasheet]\n";
  EXPECT_EQ(error_of(head + "conversion_gain_e_per_dn = 0\n"),
            "cfg.toml:4: camera.datasheet.conversion_gain_e_per_dn = 0: must be in [0.001, 10000]");
  EXPECT_EQ(error_of(head + "adc_bits = 20\n"),
            "cfg.toml:4: camera.datasheet.adc_bits = 20: must be in [8, 16]");
  EXPECT_THAT(error_of(head + "read_noise_e = -1\n"),
              HasSubstr("cfg.toml:4: camera.datasheet.read_noise_e = -1: must be in [0, 10000]"));
  EXPECT_THAT(error_of(head + "well = 1\n"), HasSubstr("camera.datasheet.well: unknown key"));
}

TEST(CameraConfig, FactoryOpensTheCameraAndAppliesTheSettings) {
  testing::TempDir dir;
  sim::CameraDeviceOptions options;
  options.serial_number = "FACTORY1";
  auto device = sim::CameraDevice::start(
      u3v::SocketPaths::in(dir.path()), options,
      [](const sim::ExposureRequest& r) -> Result<std::vector<std::uint8_t>> {
        return std::vector<std::uint8_t>(
            std::size_t(r.roi.width) * r.roi.height * sim::bytes_per_pixel(r.format), 0);
      });
  ASSERT_TRUE(device) << device.error().message;
  InstrumentConfig cfg;
  cfg.origin = "test";
  drivers::CameraConfig c;
  c.socket_prefix = dir.path() + "/camera";
  c.exposure_us = 777;
  c.gain_db = 2;
  c.pixel_format = gonio::PixelFormat::kMono8;
  cfg.camera = c;
  DeviceFactory factory(cfg);
  auto camera = factory.open_camera();
  ASSERT_TRUE(camera) << camera.error().message;
  EXPECT_DOUBLE_EQ(*(*camera)->exposure_us(), 778);  // 2 µs steps
  EXPECT_DOUBLE_EQ(*(*camera)->gain_db(), 2);
  EXPECT_EQ(*(*camera)->pixel_format(), gonio::PixelFormat::kMono8);
  EXPECT_EQ((*camera)->identity()->serial, "FACTORY1");
  // A setting the camera refuses names the configuration key and the feature's bound. (The
  // device serves one host at a time: close the first one.)
  camera->reset();
  cfg.camera->gain_db = 40;
  auto refused = factory.open_camera();
  ASSERT_FALSE(refused);
  EXPECT_THAT(refused.error().message, HasSubstr("[camera] gain_db from the configuration"));
  EXPECT_THAT(refused.error().message, HasSubstr("24"));
  cfg.camera.reset();
  auto none = factory.open_camera();
  ASSERT_FALSE(none);
  EXPECT_THAT(none.error().message, HasSubstr("no [camera] table"));
}

}  // namespace
}  // namespace gonio::instrument
