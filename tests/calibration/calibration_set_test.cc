// The stored calibration: round trip, a stable and content-sensitive id, every bad key
// named with the file, a newer format refused, and the run policy for missing, outdated and
// foreign calibrations.
#include "gonio/calibration/calibration_set.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "test_env.h"

namespace gonio::calibration {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

SensorCalibration example_sensor() {
  SensorCalibration c;
  c.format = gonio::PixelFormat::kMono12;
  c.gain_db = 1.5;
  c.black_level = 16;
  c.conversion_gain_e_per_dn = {2.519, 0.009, 24};
  c.read_noise_dn = {1.998, 0.010, 8};
  c.saturation_dn = {4009.9, 1.2, 4};
  c.saturation_point_dn = {3916, 5, 2};
  c.linearity_error_pct = {0.016, 0.012, 30};
  c.prnu_rms = {0.00498, 0.00003, 30};
  DarkModel& d = c.dark;
  d.format = c.format;
  d.gain_db = c.gain_db;
  d.black_level = 16;
  d.roi = {576, 480, 128, 64};
  d.quantisation_step_dn = 1;
  d.offset_dn = {15.988, 0.009, 8};
  d.rate_dn_per_s = {4.004, 0.003, 8};
  d.offset_rate_covariance = -1.5e-5;
  d.variance_at_zero_dn2 = {4.08, 0.04, 8};
  d.dark_shot_dn2_per_s = {1.6, 0.05, 8};
  d.dsnu_rms_dn = 0;
  d.uniformity = "uniform: excess -0.5 sigma";
  return c;
}

CalibrationSet example() {
  CalibrationSet s;
  s.created_utc = "2026-12-01T08:00:00Z";
  s.instrument_name = "ref4-sim";
  s.instrument_config_hash = "abc123";
  s.intrinsics.fx = 5208.1;
  s.intrinsics.k1 = -0.012;
  s.gantry[kLightZero] = 0.123456789012345;
  s.gantry[kSampleHeight] = -3.1e-4;
  s.gantry_stderr[kLightZero] = 1e-3;
  s.intrinsics_stddev = {1.04, 1.05, 0.87, 0.92, 0, 0, 0, 0, 0};
  s.intrinsics_rms_px = 0.0635;
  s.gantry_calibrated[kLightZero] = true;
  s.gantry_calibrated[kSampleHeight] = true;
  s.reprojection_rms_px = 0.0394;
  s.mirror_rms_px = 0.0702;
  s.sensor_calibration = example_sensor();
  s.white.constant = 2.26e8;
  s.white.constant_sigma = 7e3;
  s.white.pixels = 183000;
  s.white.joints = {{0, -45, 0, 0}};
  s.flat_field_model = FlatFieldModel::kCos4V2;
  s.flat_field = {-0.8, 0};
  s.v2_sigma = 0.004;
  return s;
}

TEST(CalibrationSet, SavesAndLoadsExactly) {
  gonio::testing::TempDir dir;
  CalibrationSet s = example();
  ASSERT_TRUE(s.save(dir.file("cal.json")));
  EXPECT_EQ(s.id.substr(0, 7), "sha256:");
  EXPECT_EQ(s.id.size(), 7u + 64u);
  auto back = CalibrationSet::load(dir.file("cal.json"));
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->id, s.id);
  EXPECT_EQ(back->to_json(), s.to_json());
  EXPECT_EQ(back->gantry[kLightZero], 0.123456789012345);
  EXPECT_EQ(back->sensor().conversion_gain_e_per_dn.value, 2.519);
  EXPECT_EQ(back->flat_field_model, FlatFieldModel::kCos4V2);
  // No temporary file is left beside it.
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 1);
}

TEST(CalibrationSet, TakesTheWhiteReference) {
  CalibrationSet s = example();
  WhiteReference w;
  w.constant = 3e8;
  w.constant_sigma = 1e4;
  w.pixels = 1000;
  w.flat_field_model = FlatFieldModel::kCos4V2V4;
  w.flat_field = {-0.5, 0.2};
  w.v2_sigma = 0.01;
  w.v4_sigma = 0.3;
  WhiteCertificate cert;
  cert.reflectance_factor = 0.985;
  s.gantry = GantryParameters::nominal();
  s.set_white_reference(w, cert, {{0, -45, 0, 0}});
  EXPECT_EQ(s.white.constant, 3e8);
  EXPECT_EQ(s.white.reflectance_factor, 0.985);
  EXPECT_TRUE(s.white.table_file.empty());
  EXPECT_NEAR(s.white.theta_i_deg, 0, 1e-12);
  EXPECT_NEAR(s.white.theta_o_deg, 45, 1e-12);
  EXPECT_EQ(s.flat_field_model, FlatFieldModel::kCos4V2V4);
  const PipelineCalibration p = s.to_pipeline();
  EXPECT_EQ(p.instrument_constant, 3e8);
  EXPECT_EQ(p.instrument_constant_sigma, 1e4);
  EXPECT_EQ(p.flat_field.v4, 0.2);
  EXPECT_FALSE(p.relative);
  EXPECT_EQ(p.id, s.compute_id());
}

TEST(CalibrationSet, RecordsTheCertificateAndAddsItsUncertaintyToTheSystematicSigma) {
  gonio::testing::TempDir dir;
  CalibrationSet s = example();
  // Nothing stated: the file has only the keys it always had, so that a file written before
  // the others existed keeps its id.
  EXPECT_EQ(s.content()["white_reference"]["certificate"],
            (nlohmann::json{{"reflectance_factor", s.white.reflectance_factor},
                            {"table_file", s.white.table_file}}));
  WhiteReference w;
  w.constant = 3e8;
  w.constant_sigma = 3e8 * 4e-4;
  w.pixels = 1000;
  WhiteCertificate cert;
  cert.reflectance_factor = 0.95;
  cert.reflectance_factor_sigma = 0.95 * 3e-3;
  cert.serial = "SRS-95-0417";
  cert.certificate_date = "2026-03-01";
  s.set_white_reference(w, cert, {{0, -45, 0, 0}});
  EXPECT_NEAR(s.white.certificate_relative_sigma(), 3e-3, 1e-15);
  const PipelineCalibration p = s.to_pipeline();
  EXPECT_EQ(p.instrument_constant_sigma, w.constant_sigma);  // the measurement's alone
  EXPECT_NEAR(p.certificate_relative_sigma, 3e-3, 1e-15);
  ASSERT_TRUE(s.save(dir.file("cal.json")));
  auto back = CalibrationSet::load(dir.file("cal.json"));
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->id, s.id);
  EXPECT_EQ(back->white.reflectance_factor, 0.95);
  EXPECT_EQ(back->white.reflectance_factor_sigma, 0.95 * 3e-3);
  EXPECT_EQ(back->white.serial, "SRS-95-0417");
  EXPECT_EQ(back->white.certificate_date, "2026-03-01");
  EXPECT_EQ(back->white.describe_certificate(), cert.describe());

  // A run records the certificate in one line.
  RunCalibrationOptions o;
  o.instrument_name = s.instrument_name;
  o.now = *parse_utc("2026-12-02T08:00:00Z");  // a day after example()'s
  auto run = load_for_run(dir.file("cal.json"), o);
  ASSERT_TRUE(run) << run.error().message;
  EXPECT_EQ(run->white_standard, cert.describe());
  EXPECT_NEAR(run->calibration.certificate_relative_sigma, 3e-3, 1e-15);

  // A certified table: its file and relative uncertainty; R's σ is not carried.
  brdf::SampleSet nodes;
  nodes.origin = "srs95.csv";
  nodes.has_brdf = true;
  for (double to : {30.0, 60.0}) {
    brdf::Sample node;
    node.theta_o_deg = to;
    node.brdf = 0.3;
    nodes.samples.push_back(node);
  }
  auto table = CertifiedTable::from_samples(nodes);
  ASSERT_TRUE(table) << table.error().message;
  cert.table = *table;
  cert.reflectance_factor_sigma = 0;
  cert.table_relative_sigma = 5e-3;
  s.set_white_reference(w, cert, {{0, -45, 0, 0}});
  EXPECT_EQ(s.white.table_file, "srs95.csv");
  EXPECT_EQ(s.white.reflectance_factor_sigma, 0);
  EXPECT_EQ(s.to_pipeline().certificate_relative_sigma, 5e-3);

  // Edited by hand: every key checked.
  nlohmann::json j = s.to_json();
  j["white_reference"]["certificate"]["certificate_date"] = "2026-02-30";
  auto bad = CalibrationSet::from_json(j, "cal.json");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("white_reference.certificate.certificate_date"),
            std::string::npos)
      << bad.error().message;
  j = s.to_json();
  j["white_reference"]["certificate"]["table_relative_sigma"] = -0.1;
  bad = CalibrationSet::from_json(j, "cal.json");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("table_relative_sigma: -0.1 must be >= 0"), std::string::npos)
      << bad.error().message;
}

void expect_same(const Measured& a, const Measured& b, const char* what) {
  EXPECT_EQ(a.value, b.value) << what;
  EXPECT_EQ(a.standard_error, b.standard_error) << what;
  EXPECT_EQ(a.frames, b.frames) << what;
}

TEST(CalibrationSet, StoresTheSensorCalibrationAndTheGeometrysErrorsTyped) {
  gonio::testing::TempDir dir;
  CalibrationSet s = example();
  ASSERT_TRUE(s.save(dir.file("cal.json")));
  auto back = CalibrationSet::load(dir.file("cal.json"));
  ASSERT_TRUE(back) << back.error().message;
  const SensorCalibration& a = s.sensor();
  const SensorCalibration& b = back->sensor();
  EXPECT_EQ(b.format, gonio::PixelFormat::kMono12);
  EXPECT_EQ(b.gain_db, 1.5);
  EXPECT_EQ(b.black_level, 16);
  expect_same(a.conversion_gain_e_per_dn, b.conversion_gain_e_per_dn, "K");
  expect_same(a.read_noise_dn, b.read_noise_dn, "read noise");
  expect_same(a.saturation_dn, b.saturation_dn, "saturation");
  expect_same(a.saturation_point_dn, b.saturation_point_dn, "saturation point");
  expect_same(a.linearity_error_pct, b.linearity_error_pct, "linearity");
  expect_same(a.prnu_rms, b.prnu_rms, "prnu");
  expect_same(a.dark.offset_dn, b.dark.offset_dn, "offset");
  expect_same(a.dark.rate_dn_per_s, b.dark.rate_dn_per_s, "rate");
  expect_same(a.dark.variance_at_zero_dn2, b.dark.variance_at_zero_dn2, "var0");
  expect_same(a.dark.dark_shot_dn2_per_s, b.dark.dark_shot_dn2_per_s, "v_D");
  EXPECT_EQ(b.dark.roi, (gonio::Roi{576, 480, 128, 64}));
  EXPECT_EQ(b.dark.offset_rate_covariance, -1.5e-5);
  EXPECT_EQ(b.dark.uniformity, "uniform: excess -0.5 sigma");
  EXPECT_FALSE(b.dark.non_uniform);
  EXPECT_TRUE(b.dark.offset_map.empty());
  EXPECT_TRUE(b.points.empty());  // the photon-transfer points are not stored
  // The noise model the merge uses is the same after the round trip.
  EXPECT_EQ(b.variance_dn2(1000, 0.01), a.variance_dn2(1000, 0.01));
  EXPECT_EQ(back->intrinsics_stddev, s.intrinsics_stddev);
  EXPECT_EQ(back->intrinsics_rms_px, 0.0635);
  EXPECT_EQ(back->reprojection_rms_px, 0.0394);
  EXPECT_EQ(back->mirror_rms_px, 0.0702);
  EXPECT_EQ(back->gantry_calibrated, s.gantry_calibrated);
  const json j = back->to_json();
  EXPECT_EQ(j["gantry"]["calibrated"], json({"light_zero_deg", "sample_height_m"}));
  // The pipeline gets the PRNU; a run gets the sensor calibration for the planner.
  EXPECT_EQ(back->to_pipeline().prnu_rms, 0.00498);
  RunCalibrationOptions o;
  o.instrument_name = "ref4-sim";
  o.now = *parse_utc("2026-12-02T08:00:00Z");
  auto run = load_for_run(dir.file("cal.json"), o);
  ASSERT_TRUE(run) << run.error().message;
  EXPECT_EQ(run->sensor.conversion_gain_e_per_dn.value, 2.519);
  EXPECT_EQ(run->calibration.prnu_rms, 0.00498);
}

TEST(CalibrationSet, StoresADarkOffsetMapBesideTheFileWithItsChecksum) {
  gonio::testing::TempDir dir;
  CalibrationSet s = example();
  DarkModel& d = s.sensor_calibration.dark;
  d.roi = {0, 0, 32, 16};
  d.non_uniform = true;
  d.dsnu_rms_dn = 1.41;
  for (int k = 0; k < 32 * 16; ++k)
    d.offset_map.push_back(16.0f + 0.001f * float(k) - 0.25f * float(k % 3));
  ASSERT_TRUE(s.save(dir.file("cal.json")));
  const std::string map_file = s.offset_map_file();
  EXPECT_EQ(map_file.substr(0, 16), "dark-offset-map-");
  EXPECT_EQ(std::filesystem::file_size(dir.file(map_file)), 32u * 16u * 4u);
  auto back = CalibrationSet::load(dir.file("cal.json"));
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->sensor().dark.offset_map, d.offset_map);
  EXPECT_TRUE(back->sensor().dark.non_uniform);
  EXPECT_EQ(back->id, s.id);
  // A changed map value is noticed, naming the key and the file.
  {
    std::fstream f(dir.file(map_file), std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(40);
    f.put('\x7f');
  }
  auto edited = CalibrationSet::load(dir.file("cal.json"));
  ASSERT_FALSE(edited);
  EXPECT_NE(edited.error().message.find("key sensor.dark.offset_map.sha256: "), std::string::npos)
      << edited.error().message;
  EXPECT_NE(edited.error().message.find(map_file), std::string::npos);
  // A missing one too.
  std::filesystem::remove(dir.file(map_file));
  auto missing = CalibrationSet::load(dir.file("cal.json"));
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("key sensor.dark.offset_map.file: cannot open"),
            std::string::npos)
      << missing.error().message;
}

TEST(CalibrationSet, IdIsStableAndContentSensitive) {
  const CalibrationSet a = example();
  EXPECT_EQ(a.compute_id(), example().compute_id());
  CalibrationSet b = example();
  b.white.constant *= 1 + 1e-15;
  EXPECT_NE(a.compute_id(), b.compute_id());
  CalibrationSet c = example();
  c.sensor_calibration.dark.rate_dn_per_s.standard_error = 0.0031;
  EXPECT_NE(a.compute_id(), c.compute_id());
}

class BadKey : public ::testing::Test {
 protected:
  std::string load_error(const json& j) {
    const std::string path = dir_.file("bad.json");
    std::ofstream(path) << j.dump(2);
    auto r = CalibrationSet::load(path);
    EXPECT_FALSE(r);
    return r ? std::string() : r.error().message;
  }
  json good() {
    CalibrationSet s = example();
    return s.to_json();
  }
  gonio::testing::TempDir dir_;
};

TEST_F(BadKey, EveryKeyIsNamedWithTheFile) {
  const std::vector<std::string> keys = {"format_version", "id",     "created", "instrument",
                                         "intrinsics",     "gantry", "sensor",  "white_reference",
                                         "flat_field"};
  for (const std::string& key : keys) {
    json j = good();
    j.erase(key);
    const std::string m = load_error(j);
    EXPECT_NE(m.find("bad.json: key " + key + ": missing"), std::string::npos) << m;
  }
  const std::vector<std::pair<std::string, std::string>> nested = {
      {"/intrinsics/fx", "intrinsics.fx"},
      {"/gantry/parameters/light_zero_deg", "gantry.parameters.light_zero_deg"},
      {"/gantry/stderr/sample_height_m", "gantry.stderr.sample_height_m"},
      {"/white_reference/constant", "white_reference.constant"},
      {"/white_reference/certificate/reflectance_factor",
       "white_reference.certificate.reflectance_factor"},
      {"/white_reference/geometry/joints", "white_reference.geometry.joints"},
      {"/flat_field/v2", "flat_field.v2"}};
  for (const auto& [pointer, name] : nested) {
    json j = good();
    j[json::json_pointer(pointer)] = "oops";
    const std::string m = load_error(j);
    EXPECT_NE(m.find("key " + name + ": expected"), std::string::npos) << m;
    EXPECT_NE(m.find("bad.json"), std::string::npos);
  }
  const std::vector<std::pair<std::string, std::string>> sensor_keys = {
      {"/sensor/conversion_gain_e_per_dn/value", "sensor.conversion_gain_e_per_dn.value"},
      {"/sensor/prnu_rms/standard_error", "sensor.prnu_rms.standard_error"},
      {"/sensor/read_noise_dn/frames", "sensor.read_noise_dn.frames"},
      {"/sensor/dark/offset_dn/value", "sensor.dark.offset_dn.value"},
      {"/sensor/dark/roi/width", "sensor.dark.roi.width"},
      {"/sensor/dark/non_uniform", "sensor.dark.non_uniform"},
      {"/sensor/dark/uniformity", "sensor.dark.uniformity"},
      {"/sensor/gain_db", "sensor.gain_db"},
      {"/intrinsics/stddev/cx", "intrinsics.stddev.cx"},
      {"/intrinsics/rms_px", "intrinsics.rms_px"},
      {"/gantry/reprojection_rms_px", "gantry.reprojection_rms_px"}};
  for (const auto& [pointer, name] : sensor_keys) {
    json j = good();
    j[json::json_pointer(pointer)] = json::array();
    const std::string m = load_error(j);
    EXPECT_NE(m.find("bad.json: key " + name + ": expected"), std::string::npos) << m;
  }
  for (const std::string key :
       {"/sensor/dark", "/sensor/saturation_dn", "/sensor/dark/rate_dn_per_s/frames",
        "/sensor/dark/offset_map", "/intrinsics/stddev"}) {
    json j = good();
    const json::json_pointer ptr(key);
    j[ptr.parent_pointer()].erase(ptr.back());
    const std::string path = key.substr(1);
    std::string dotted = path;
    std::replace(dotted.begin(), dotted.end(), '/', '.');
    const std::string m = load_error(j);
    EXPECT_NE(m.find("key " + dotted + ": missing"), std::string::npos) << m;
  }
  {
    json j = good();
    j["sensor"]["pixel_format"] = "Mono10";
    EXPECT_NE(load_error(j).find("sensor.pixel_format: \"Mono10\" is not Mono8, Mono12 or Mono16"),
              std::string::npos);
    j = good();
    j["sensor"]["conversion_gain_e_per_dn"]["value"] = 0;
    EXPECT_NE(load_error(j).find("sensor.conversion_gain_e_per_dn.value: 0 must be positive"),
              std::string::npos);
    j = good();
    j["sensor"]["prnu_rms"]["standard_error"] = -1;
    EXPECT_NE(load_error(j).find("sensor.prnu_rms.standard_error: -1 must be >= 0"),
              std::string::npos);
    j = good();
    j["sensor"]["dark"]["colour"] = 1;
    EXPECT_NE(load_error(j).find("sensor.dark.colour: unknown key"), std::string::npos);
    j = good();
    j["sensor"]["dark"]["non_uniform"] = true;
    EXPECT_NE(load_error(j).find("sensor.dark.offset_map: null, but non_uniform is true"),
              std::string::npos);
    j = good();
    j["gantry"]["calibrated"] = {"lamp_zero_deg"};
    EXPECT_NE(load_error(j).find("gantry.calibrated[0]: \"lamp_zero_deg\" is not a gantry "
                                 "parameter"),
              std::string::npos);
  }
  json j = good();
  j["instrument"]["name"] = 5;
  EXPECT_NE(load_error(j).find("key instrument.name: expected a string, got number 5"),
            std::string::npos);
  j = good();
  j["white_reference"]["geometry"]["joints"][0]["tilt_deg"] = "x";
  EXPECT_NE(load_error(j).find("white_reference.geometry.joints[0].tilt_deg"), std::string::npos);
  j = good();
  j["white_reference"]["constant"] = -1;
  EXPECT_NE(load_error(j).find("white_reference.constant: -1 must be positive"), std::string::npos);
  j = good();
  j["flat_field"]["model"] = "cos3";
  EXPECT_NE(load_error(j).find("flat_field.model: \"cos3\""), std::string::npos);
  j = good();
  j["gantry"]["parameters"]["lamp_zero_deg"] = 0;
  EXPECT_NE(load_error(j).find("gantry.parameters.lamp_zero_deg: unknown gantry parameter"),
            std::string::npos);
  j = good();
  j["colour"] = 1;
  EXPECT_NE(load_error(j).find("key colour: unknown key"), std::string::npos);
  j = good();
  j["created"] = "yesterday";
  EXPECT_NE(load_error(j).find("key created: \"yesterday\" is not a UTC time"), std::string::npos);
  j = good();
  j["intrinsics"]["cx"] = 5000;
  EXPECT_NE(load_error(j).find("principal point"), std::string::npos);
}

TEST_F(BadKey, EditedContentAndNewerVersionsAreRefused) {
  json j = good();
  j["white_reference"]["constant"] = 2.27e8;
  EXPECT_NE(load_error(j).find("key id: sha256:"), std::string::npos);
  j = good();
  j["format_version"] = 2;
  const std::string m = load_error(j);
  EXPECT_NE(m.find("key format_version: 2 is not supported (this gonio reads 1 … 1)"),
            std::string::npos)
      << m;
  const std::string path = dir_.file("junk.json");
  std::ofstream(path) << "{ not json";
  auto r = CalibrationSet::load(path);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("junk.json: not valid JSON"), std::string::npos);
}

TEST(CalibrationSet, RunPolicy) {
  gonio::testing::TempDir dir;
  CalibrationSet s = example();
  ASSERT_TRUE(s.save(dir.file("cal.json")));
  RunCalibrationOptions o;
  o.instrument_name = "ref4-sim";
  o.instrument_config_hash = "abc123";
  o.now = *parse_utc("2026-12-10T08:00:00Z");
  auto ok = load_for_run(dir.file("cal.json"), o);
  ASSERT_TRUE(ok) << ok.error().message;
  EXPECT_EQ(ok->id, s.id);
  EXPECT_FALSE(ok->uncalibrated);
  EXPECT_EQ(ok->calibration.instrument_constant, 2.26e8);
  EXPECT_EQ(ok->calibration.id, s.id);

  // Outdated (validity 30 days, 40 days old), missing, another instrument: errors...
  RunCalibrationOptions late = o;
  late.now = *parse_utc("2027-01-10T08:00:00Z");
  auto old = load_for_run(dir.file("cal.json"), late);
  ASSERT_FALSE(old);
  EXPECT_NE(old.error().message.find("is outdated: created 2026-12-01T08:00:00Z, 40.0 days ago, "
                                     "valid for 30.0 days"),
            std::string::npos)
      << old.error().message;
  auto missing = load_for_run(dir.file("none.json"), o);
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("none.json: no such file"), std::string::npos);
  RunCalibrationOptions other = o;
  other.instrument_name = "ref4-lab2";
  auto foreign = load_for_run(dir.file("cal.json"), other);
  ASSERT_FALSE(foreign);
  EXPECT_NE(foreign.error().message.find("is for instrument \"ref4-sim\", not \"ref4-lab2\""),
            std::string::npos);
  RunCalibrationOptions config = o;
  config.instrument_config_hash = "def456";
  EXPECT_FALSE(load_for_run(dir.file("cal.json"), config));

  // ...unless the run allows uncalibrated operation: relative units, and it says why.
  late.allow_uncalibrated = true;
  auto rel = load_for_run(dir.file("cal.json"), late);
  ASSERT_TRUE(rel);
  EXPECT_TRUE(rel->uncalibrated);
  EXPECT_TRUE(rel->calibration.relative);
  EXPECT_EQ(rel->id, "uncalibrated");
  EXPECT_NE(rel->note.find("outdated"), std::string::npos);
  // A broken file is an error even then.
  std::ofstream(dir.file("cal.json")) << "[]";
  auto broken = load_for_run(dir.file("cal.json"), late);
  ASSERT_FALSE(broken);
  EXPECT_NE(broken.error().message.find("expected an object"), std::string::npos);
}

TEST(CalibrationSet, UtcTimes) {
  auto t = parse_utc("2026-12-13T13:10:05Z");
  ASSERT_TRUE(t);
  EXPECT_EQ(format_utc(*t), "2026-12-13T13:10:05Z");
  EXPECT_FALSE(parse_utc("2026-12-13 13:10:05"));
  EXPECT_FALSE(parse_utc("2026-12-13T13:10:05+01:00"));
  // Beyond what the clock holds (found by the calibration file's fuzz target), and days that
  // are not.
  EXPECT_FALSE(parse_utc("4052-12-24T21:00:00Z"));
  EXPECT_FALSE(parse_utc("1969-12-31T23:59:59Z"));
  EXPECT_FALSE(parse_utc("2026-02-30T10:00:00Z"));
  EXPECT_FALSE(parse_utc("2026-12-13T24:00:00Z"));
  EXPECT_TRUE(parse_utc("2200-12-31T23:59:59Z"));
}

}  // namespace
}  // namespace gonio::calibration
