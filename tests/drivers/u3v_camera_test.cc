// drivers::U3vCamera against sim::CameraDevice over real sockets in a temporary folder, with
// a synthetic image source: identity, every feature set and read back, range errors that
// name the feature and the bound, grabs in Mono8/12/16 with a ROI checked pixel by pixel,
// block ids, a lost trigger timing out, and a reconnect after the device restarts.
#include "gonio/drivers/u3v_camera.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "camera_rig.h"

namespace gonio {
namespace {

using namespace std::chrono_literals;
using gonio::PixelFormat;
using gonio::Roi;
using drivers::U3vCamera;
using testing::CameraRig;

std::unique_ptr<U3vCamera> open_camera(const CameraRig& rig) {
  auto camera = U3vCamera::open_socket(rig.paths());
  EXPECT_TRUE(camera) << camera.error().message;
  return camera ? std::move(*camera) : nullptr;
}

sim::PixelFormat sim_format(PixelFormat f) {
  switch (f) {
    case PixelFormat::kMono8:
      return sim::PixelFormat::kMono8;
    case PixelFormat::kMono12:
      return sim::PixelFormat::kMono12;
    case PixelFormat::kMono16:
      return sim::PixelFormat::kMono16;
  }
  return sim::PixelFormat::kMono12;
}

TEST(U3vCamera, IdentityFromBootstrapRegistersAndXml) {
  for (bool zipped : {true, false}) {
    auto options = CameraRig::default_options();
    options.genicam_zipped = zipped;
    CameraRig rig(options);
    auto camera = open_camera(rig);
    ASSERT_TRUE(camera);
    auto id = camera->identity();
    ASSERT_TRUE(id) << id.error().message;
    EXPECT_EQ(id->vendor, "gonio");
    EXPECT_EQ(id->model, "gonio-sim-camera");
    EXPECT_EQ(id->serial, "TESTCAM42");
    EXPECT_EQ(id->device_version, "1.0");
    EXPECT_EQ(id->sensor_width, 1280);
    EXPECT_EQ(id->sensor_height, 1024);
    EXPECT_NE(id->transport.find(rig.dir.path()), std::string::npos) << id->transport;
  }
}

TEST(U3vCamera, FeaturesSetAndReadBackAsApplied) {
  CameraRig rig;
  auto camera = open_camera(rig);
  ASSERT_TRUE(camera);
  // The camera applies exposure in 2 µs steps: 1001.2 µs becomes raw 501, 1002 µs.
  ASSERT_TRUE(camera->set_exposure_us(1001.2));
  EXPECT_DOUBLE_EQ(*camera->exposure_us(), 1002.0);
  ASSERT_TRUE(camera->set_exposure_us(10));
  EXPECT_DOUBLE_EQ(*camera->exposure_us(), 10.0);
  ASSERT_TRUE(camera->set_exposure_us(1e7));
  EXPECT_DOUBLE_EQ(*camera->exposure_us(), 1e7);
  ASSERT_TRUE(camera->set_gain_db(6.5));
  EXPECT_DOUBLE_EQ(*camera->gain_db(), 6.5);
  ASSERT_TRUE(camera->set_gain_db(3.3));
  EXPECT_NEAR(*camera->gain_db(), 3.3, 1e-6);  // float32 in the register
  // Black level in 1/4 DN: 10.3 becomes 41/4 = 10.25.
  ASSERT_TRUE(camera->set_black_level(10.3));
  EXPECT_DOUBLE_EQ(*camera->black_level(), 10.25);
  for (PixelFormat f : {PixelFormat::kMono8, PixelFormat::kMono16, PixelFormat::kMono12}) {
    ASSERT_TRUE(camera->set_pixel_format(f));
    EXPECT_EQ(*camera->pixel_format(), f);
  }
  const Roi roi{320, 100, 640, 480};
  ASSERT_TRUE(camera->set_roi(roi));
  EXPECT_EQ(*camera->roi(), roi);
  // A ROI at the far corner, from a ROI whose offsets would not allow the new size.
  const Roi corner{1264, 1022, 16, 2};
  ASSERT_TRUE(camera->set_roi(corner));
  EXPECT_EQ(*camera->roi(), corner);
  ASSERT_TRUE(camera->set_roi({0, 0, 1280, 1024}));
  EXPECT_EQ(*camera->roi(), (Roi{0, 0, 1280, 1024}));
  // The device's own registers agree.
  const auto s = rig.device->status();
  EXPECT_DOUBLE_EQ(s.exposure_us, 1e7);
  EXPECT_DOUBLE_EQ(s.black_level_dn, 10.25);
  EXPECT_EQ(s.format, sim::PixelFormat::kMono12);
}

TEST(U3vCamera, RangeErrorsNameTheFeatureAndTheBound) {
  CameraRig rig;
  auto camera = open_camera(rig);
  ASSERT_TRUE(camera);
  const auto expect_error = [](const Result<void>& r, std::initializer_list<const char*> parts) {
    ASSERT_FALSE(r);
    for (const char* p : parts)
      EXPECT_NE(r.error().message.find(p), std::string::npos)
          << "\"" << p << "\" not in: " << r.error().message;
  };
  expect_error(camera->set_exposure_us(5), {"ExposureTime", "10"});
  expect_error(camera->set_exposure_us(2e7), {"ExposureTime", "10000000"});
  expect_error(camera->set_gain_db(30), {"Gain", "24"});
  expect_error(camera->set_gain_db(-1), {"Gain", "0"});
  expect_error(camera->set_black_level(300), {"BlackLevel", "255"});
  expect_error(camera->set_roi({0, 0, 1300, 100}), {"Width", "1280"});
  expect_error(camera->set_roi({0, 0, 100, 100}), {"Width"});  // not a multiple of 16
  expect_error(camera->set_roi({1200, 0, 160, 100}), {"OffsetX", "1120"});
  expect_error(camera->set_exposure_us(std::nan("")), {"ExposureTime"});
  // Nothing was applied.
  EXPECT_DOUBLE_EQ(*camera->exposure_us(), 10000.0);
  EXPECT_DOUBLE_EQ(*camera->gain_db(), 0.0);
  EXPECT_EQ(camera->set_exposure_us(5).error().code, ErrorCode::kOutOfRange)
      << camera->set_exposure_us(5).error().message;
}

// The region rules come from the camera's GenICam nodes (the simulated camera's XML reads them
// from its registers through pMin and pInc): its default steps, then a camera with steps of 32
// and 4 for the sizes and 8 and 4 for the offsets, whose rules hold whatever region is set.
TEST(U3vCamera, RoiLimitsAreTheCamerasOwn) {
  {
    CameraRig rig;
    auto camera = open_camera(rig);
    ASSERT_TRUE(camera);
    auto limits = camera->roi_limits();
    ASSERT_TRUE(limits) << limits.error().message;
    EXPECT_EQ(limits->x, (RoiSpan{1280, 16, 16, 0, 16}));
    EXPECT_EQ(limits->y, (RoiSpan{1024, 2, 2, 0, 2}));
  }
  auto options = CameraRig::default_options();
  options.roi_steps = {32, 4, 8, 4};
  CameraRig rig(options);
  auto camera = open_camera(rig);
  ASSERT_TRUE(camera);
  for (const Roi& set : {Roi{0, 0, 1280, 1024}, Roi{904, 500, 320, 64}, Roi{8, 4, 32, 4}}) {
    ASSERT_TRUE(camera->set_roi(set));
    auto limits = camera->roi_limits();
    ASSERT_TRUE(limits) << limits.error().message;
    EXPECT_EQ(limits->x, (RoiSpan{1280, 32, 32, 0, 8})) << limits->describe();
    EXPECT_EQ(limits->y, (RoiSpan{1024, 4, 4, 0, 4})) << limits->describe();
    // What the rules allow, the camera takes; what they refuse, it refuses too.
    const Roi enclosing = limits->enclosing(101.5, 50.2, 203.1, 77.9);
    EXPECT_EQ(enclosing, (Roi{96, 48, 128, 32}));
    EXPECT_TRUE(camera->set_roi(enclosing));
    EXPECT_EQ(*camera->roi(), enclosing);
    for (const Roi& bad : {Roi{96, 48, 112, 32}, Roi{100, 48, 128, 32}, Roi{96, 48, 128, 30},
                           Roi{96, 2, 128, 32}, Roi{1248, 0, 64, 4}}) {
      EXPECT_FALSE(limits->check(bad));
      EXPECT_FALSE(camera->set_roi(bad))
          << bad.x << " " << bad.y << " " << bad.width << " " << bad.height;
    }
  }
}

TEST(U3vCamera, GrabsMono8Mono12Mono16WithRoiAsTheSourceMadeThem) {
  CameraRig rig;
  auto camera = open_camera(rig);
  ASSERT_TRUE(camera);
  ASSERT_TRUE(camera->set_exposure_us(2001));  // applied: 2002 µs
  ASSERT_TRUE(camera->set_gain_db(1.5));
  ASSERT_TRUE(camera->set_black_level(20));
  const Roi roi{64, 10, 160, 24};
  ASSERT_TRUE(camera->set_roi(roi));
  std::uint64_t last_block = 0;
  for (PixelFormat f : {PixelFormat::kMono8, PixelFormat::kMono12, PixelFormat::kMono16}) {
    ASSERT_TRUE(camera->set_pixel_format(f));
    for (int repeat = 0; repeat < 2; ++repeat) {
      auto frame = camera->grab(1000ms);
      ASSERT_TRUE(frame) << frame.error().message;
      EXPECT_EQ(frame->meta.format, f);
      EXPECT_EQ(frame->meta.roi, roi);
      EXPECT_DOUBLE_EQ(frame->meta.exposure_us, 2002.0);
      EXPECT_DOUBLE_EQ(frame->meta.gain_db, 1.5);
      EXPECT_DOUBLE_EQ(frame->meta.black_level, 20.0);
      EXPECT_GT(frame->meta.device_timestamp_ns, 0u);
      if (repeat == 0) {
        EXPECT_EQ(frame->meta.block_id, 0u);  // a new stream after each format change
      } else {
        EXPECT_EQ(frame->meta.block_id, last_block + 1);
      }
      last_block = frame->meta.block_id;
      const sim::ExposureRequest r = rig.last_request();
      EXPECT_DOUBLE_EQ(r.exposure_us, 2002.0);
      EXPECT_DOUBLE_EQ(r.gain_db, 1.5);
      ASSERT_EQ(frame->pixels.size(), std::size_t(roi.width) * roi.height);
      int mismatches = 0;
      for (int y = 0; y < roi.height; ++y)
        for (int x = 0; x < roi.width; ++x) {
          const std::uint32_t want =
              testing::synthetic_value(roi.x + x, roi.y + y, r.frame_index, sim_format(f));
          if (frame->pixels[std::size_t(y) * roi.width + x] != want) ++mismatches;
        }
      EXPECT_EQ(mismatches, 0) << gonio::to_string(f);
      const int bits = gonio::significant_bits(f);
      for (std::uint16_t v : frame->pixels)
        ASSERT_LT(v, 1u << bits);
    }
  }
  EXPECT_EQ(rig.device->status().frames_sent, 6u);
}

TEST(U3vCamera, TimesOutWhenTheTriggerIsSwallowedAndRecovers) {
  CameraRig rig;
  auto camera = open_camera(rig);
  ASSERT_TRUE(camera);
  ASSERT_TRUE(camera->set_roi({0, 0, 64, 16}));
  auto ok = camera->grab(1000ms);
  ASSERT_TRUE(ok) << ok.error().message;
  rig.device->swallow_triggers(1);
  auto lost = camera->grab(200ms);
  ASSERT_FALSE(lost);
  EXPECT_EQ(lost.error().code, ErrorCode::kTimeout);
  EXPECT_NE(lost.error().message.find("no frame within 210 ms"), std::string::npos)
      << lost.error().message;
  EXPECT_NE(lost.error().message.find("gonio-sim-camera TESTCAM42"), std::string::npos);
  auto again = camera->grab(1000ms);
  ASSERT_TRUE(again) << again.error().message;
  EXPECT_EQ(again->pixels.size(), 64u * 16);
}

// A frame that comes after its grab gave up must never be taken for the next grab's: the
// next grab returns the frame of its own trigger (the synthetic image encodes the index).
TEST(U3vCamera, ALateFrameIsNeverTakenForTheNextTriggersFrame) {
  CameraRig rig;
  auto camera = open_camera(rig);
  ASSERT_TRUE(camera);
  ASSERT_TRUE(camera->set_roi({0, 0, 64, 16}));
  ASSERT_TRUE(camera->set_exposure_us(1000));
  ASSERT_TRUE(camera->grab(1000ms));
  rig.delay_next_ms = 600;
  auto late = camera->grab(100ms);
  ASSERT_FALSE(late);
  EXPECT_EQ(late.error().code, ErrorCode::kTimeout);
  std::this_thread::sleep_for(800ms);  // the late frame is ready (and sent, if still armed)
  for (int i = 0; i < 2; ++i) {
    auto frame = camera->grab(1000ms);
    ASSERT_TRUE(frame) << frame.error().message;
    const std::uint64_t index = rig.last_request().frame_index;
    int mismatches = 0;
    for (int y = 0; y < 16; ++y)
      for (int x = 0; x < 64; ++x)
        if (frame->pixels[std::size_t(y) * 64 + x] !=
            testing::synthetic_value(x, y, index, sim::PixelFormat::kMono12))
          ++mismatches;
    EXPECT_EQ(mismatches, 0) << "grab " << i << " after the late one (frame index " << index
                             << ")";
  }
}

TEST(U3vCamera, ReconnectsAfterTheDeviceRestartsAndRestoresItsSettings) {
  CameraRig rig;
  auto camera = open_camera(rig);
  ASSERT_TRUE(camera);
  ASSERT_TRUE(camera->set_exposure_us(3000));
  ASSERT_TRUE(camera->set_roi({16, 2, 32, 4}));
  ASSERT_TRUE(camera->set_pixel_format(PixelFormat::kMono8));
  ASSERT_TRUE(camera->grab(1000ms));
  rig.restart();  // power-cycled: the device is back at its defaults
  EXPECT_DOUBLE_EQ(rig.device->status().exposure_us, 10000.0);
  auto frame = camera->grab(1000ms);
  ASSERT_TRUE(frame) << frame.error().message;
  EXPECT_EQ(camera->reconnects(), 1);
  EXPECT_EQ(frame->meta.roi, (Roi{16, 2, 32, 4}));
  EXPECT_EQ(frame->meta.format, PixelFormat::kMono8);
  EXPECT_DOUBLE_EQ(frame->meta.exposure_us, 3000.0);
  EXPECT_EQ(frame->meta.block_id, 0u);  // a new stream after the restart
  EXPECT_DOUBLE_EQ(rig.device->status().exposure_us, 3000.0);
}

TEST(U3vCamera, OpenFailsClearlyWithoutADevice) {
  testing::TempDir dir;
  auto camera = U3vCamera::open_socket(u3v::SocketPaths::in(dir.path(), "nothing"));
  ASSERT_FALSE(camera);
  EXPECT_EQ(camera.error().code, ErrorCode::kIo);
  EXPECT_NE(camera.error().message.find("nothing.control"), std::string::npos)
      << camera.error().message;
}

// A camera whose XML has no Gain and no BlackLevel: the setters say which feature is
// missing, and a grab reports them as NaN.
TEST(U3vCamera, MissingFeaturesAreClearErrors) {
  constexpr const char* kXml = R"(<?xml version="1.0" encoding="utf-8"?>
<RegisterDescription ModelName="Bare" VendorName="gonio" StandardNameSpace="None"
  SchemaMajorVersion="1" SchemaMinorVersion="1" SchemaSubMinorVersion="0" MajorVersion="1"
  MinorVersion="0" SubMinorVersion="0" ToolTip="test" ProductGuid="0" VersionGuid="0"
  xmlns="http://www.genicam.org/GenApi/Version_1_1">
  <Category Name="Root"><pFeature>ExposureTime</pFeature></Category>
  <Float Name="ExposureTime"><Value>100</Value><Min>10</Min><Max>1000</Max><Unit>us</Unit></Float>
  <Port Name="Device"/>
</RegisterDescription>
)";
  testing::TempDir dir;
  sim::U3vDeviceDescription d;
  d.model = "Bare";
  d.genicam.assign(kXml, kXml + std::char_traits<char>::length(kXml));
  auto device = sim::U3vDevice::start(u3v::SocketPaths::in(dir.path()), d);
  ASSERT_TRUE(device) << device.error().message;
  auto camera = U3vCamera::open_socket(u3v::SocketPaths::in(dir.path()));
  ASSERT_TRUE(camera) << camera.error().message;
  auto gain = (*camera)->set_gain_db(1);
  ASSERT_FALSE(gain);
  EXPECT_EQ(gain.error().code, ErrorCode::kNotReady);
  EXPECT_NE(gain.error().message.find("feature Gain is not in the camera's GenICam XML"),
            std::string::npos)
      << gain.error().message;
  auto black = (*camera)->black_level();
  ASSERT_FALSE(black);
  EXPECT_NE(black.error().message.find("BlackLevel"), std::string::npos);
  auto format = (*camera)->set_pixel_format(PixelFormat::kMono8);
  ASSERT_FALSE(format);
  EXPECT_NE(format.error().message.find("PixelFormat"), std::string::npos);
  auto grab = (*camera)->grab(100ms);
  ASSERT_FALSE(grab);
  EXPECT_NE(grab.error().message.find("TriggerSource"), std::string::npos) << grab.error().message;
  EXPECT_DOUBLE_EQ(*(*camera)->exposure_us(), 100.0);
  auto features = (*camera)->features();
  ASSERT_TRUE(features) << features.error().message;
  ASSERT_EQ(features->size(), 1u);
  EXPECT_EQ((*features)[0].name, "ExposureTime");
  EXPECT_EQ((*features)[0].unit, "us");
  EXPECT_EQ((*features)[0].range, "10 … 1000");
}

TEST(U3vCamera, FeatureListHasEveryFeatureWithValueRangeUnitAccess) {
  CameraRig rig;
  auto camera = open_camera(rig);
  ASSERT_TRUE(camera);
  auto features = camera->features();
  ASSERT_TRUE(features) << features.error().message;
  std::map<std::string, drivers::FeatureInfo> by_name;
  for (const auto& f : *features)
    by_name[f.name] = f;
  for (const char* name :
       {"SensorWidth", "Width", "Height", "OffsetX", "OffsetY", "PixelFormat", "PayloadSize",
        "AcquisitionMode", "AcquisitionStart", "AcquisitionStop", "TriggerMode", "TriggerSource",
        "TriggerSoftware", "ExposureTime", "Gain", "BlackLevel", "DeviceTemperature"})
    EXPECT_EQ(by_name.count(name), 1u) << name;
  EXPECT_EQ(by_name["Width"].value, "1280");
  EXPECT_EQ(by_name["Width"].range, "16 … 1280 step 16");
  EXPECT_EQ(by_name["Width"].unit, "px");
  EXPECT_EQ(by_name["Width"].access, "RW");
  EXPECT_EQ(by_name["SensorWidth"].access, "RO");
  EXPECT_EQ(by_name["ExposureTime"].range, "10 … 10000000");
  EXPECT_EQ(by_name["ExposureTime"].unit, "us");
  EXPECT_EQ(by_name["PixelFormat"].value, "Mono12");
  EXPECT_EQ(by_name["PixelFormat"].range, "Mono8|Mono12|Mono16");
  EXPECT_EQ(by_name["Gain"].range, "0 … 24");
  EXPECT_EQ(by_name["DeviceTemperature"].value.substr(0, 4), "38.5");
  EXPECT_EQ(by_name["AcquisitionStart"].access, "WO");
}

}  // namespace
}  // namespace gonio
