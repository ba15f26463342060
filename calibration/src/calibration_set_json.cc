// The calibration file's JSON: every key checked on reading (the message names the file and
// the key's full path), the format version, the sensor object with its dark offset map
// beside the file, and the content that the id hashes.
#include "calibration_set_json.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "gonio/calibration/calibration_set.h"
#include "gonio/common/sha256.h"

namespace gonio::calibration {
namespace detail {

// The offset map as stored: little-endian IEEE 754 float32, row-major over the dark ROI.
std::string offset_map_bytes(const std::vector<float>& map) {
  std::string out(map.size() * 4, '\0');
  for (std::size_t i = 0; i < map.size(); ++i) {
    std::uint32_t bits = 0;
    std::memcpy(&bits, &map[i], 4);
    for (int b = 0; b < 4; ++b)
      out[4 * i + std::size_t(b)] = char((bits >> (8 * b)) & 0xFF);
  }
  return out;
}

std::string offset_map_name(const std::string& sha) {
  return "dark-offset-map-" + sha.substr(0, 16) + ".f32";
}

}  // namespace detail

namespace {

using detail::offset_map_bytes;
using detail::offset_map_name;
using nlohmann::json;

// Checked access to one JSON object: every message names the file and the key's full path.
class ObjectReader {
 public:
  ObjectReader(const json& j, std::string origin, std::string path)
      : j_(j), origin_(std::move(origin)), path_(std::move(path)) {}

  Result<void> is_object() const {
    if (!j_.is_object()) return fail("", fmt::format("expected an object, got {}", j_.type_name()));
    return {};
  }
  // Refuses keys other than `known`.
  Result<void> only(std::initializer_list<std::string_view> known) const {
    const std::set<std::string_view> k(known);
    for (const auto& [key, value] : j_.items()) {
      if (!k.contains(key)) return fail(key, "unknown key");
    }
    return {};
  }
  bool has(std::string_view key) const { return j_.contains(key); }
  Result<const json*> member(std::string_view key) const {
    const auto it = j_.find(key);
    if (it == j_.end()) return fail(key, "missing");
    return &*it;
  }
  Result<double> number(std::string_view key) const {
    auto m = member(key);
    if (!m) return make_error(std::move(m).error());
    if (!(*m)->is_number()) {
      return fail(key,
                  fmt::format("expected a number, got {} {}", (*m)->type_name(), (*m)->dump()));
    }
    const double v = (*m)->get<double>();
    if (!std::isfinite(v)) return fail(key, fmt::format("{} is not finite", v));
    return v;
  }
  Result<double> non_negative(std::string_view key) const {
    auto v = number(key);
    if (v && *v < 0) return fail(key, fmt::format("{} must be >= 0", *v));
    return v;
  }
  Result<long long> integer(std::string_view key) const {
    auto m = member(key);
    if (!m) return make_error(std::move(m).error());
    if (!(*m)->is_number_integer()) {
      return fail(key,
                  fmt::format("expected an integer, got {} {}", (*m)->type_name(), (*m)->dump()));
    }
    return (*m)->get<long long>();
  }
  Result<bool> boolean(std::string_view key) const {
    auto m = member(key);
    if (!m) return make_error(std::move(m).error());
    if (!(*m)->is_boolean()) {
      return fail(
          key, fmt::format("expected true or false, got {} {}", (*m)->type_name(), (*m)->dump()));
    }
    return (*m)->get<bool>();
  }
  // {"value", "standard_error", "frames"}
  Result<Measured> measured(std::string_view key) const {
    auto r = object(key);
    if (!r) return make_error(std::move(r).error());
    GONIO_TRY(r->only({"value", "standard_error", "frames"}));
    Measured m;
    auto v = r->number("value");
    if (!v) return make_error(std::move(v).error());
    auto e = r->non_negative("standard_error");
    if (!e) return make_error(std::move(e).error());
    auto f = r->integer("frames");
    if (!f) return make_error(std::move(f).error());
    if (*f < 0 || *f > 100000000) {
      return r->fail("frames", fmt::format("{} not in 0 … 100000000", *f));
    }
    m.value = *v;
    m.standard_error = *e;
    m.frames = int(*f);
    return m;
  }
  Result<std::string> string(std::string_view key) const {
    auto m = member(key);
    if (!m) return make_error(std::move(m).error());
    if (!(*m)->is_string()) {
      return fail(key,
                  fmt::format("expected a string, got {} {}", (*m)->type_name(), (*m)->dump()));
    }
    return (*m)->get<std::string>();
  }
  Result<ObjectReader> object(std::string_view key) const {
    auto m = member(key);
    if (!m) return make_error(std::move(m).error());
    ObjectReader r(**m, origin_, full(key));
    GONIO_TRY(r.is_object());
    return r;
  }
  std::string full(std::string_view key) const {
    if (path_.empty()) return std::string(key);
    if (key.empty()) return path_;
    return path_ + "." + std::string(key);
  }
  tl::unexpected<Error> fail(std::string_view key, const std::string& what) const {
    return make_error(ErrorCode::kInvalidArgument, "{}: key {}: {}", origin_, full(key), what);
  }
  const json& value() const { return j_; }

 private:
  const json& j_;
  std::string origin_;
  std::string path_;
};

// The certificate's stated parts only (CalibrationSet::White): a file written before the others
// existed reads back with the same id.
json certificate_json(const CalibrationSet::White& w) {
  json c = {{"reflectance_factor", w.reflectance_factor}, {"table_file", w.table_file}};
  if (w.reflectance_factor_sigma > 0) c["reflectance_factor_sigma"] = w.reflectance_factor_sigma;
  if (w.table_relative_sigma > 0) c["table_relative_sigma"] = w.table_relative_sigma;
  if (!w.serial.empty()) c["serial"] = w.serial;
  if (!w.certificate_date.empty()) c["certificate_date"] = w.certificate_date;
  return c;
}

json joints_json(const Joints& j) {
  return {{"light_deg", j.light_deg},
          {"detector_deg", j.detector_deg},
          {"tilt_deg", j.tilt_deg},
          {"azimuth_deg", j.azimuth_deg}};
}

json measured_json(const Measured& m) {
  return {{"value", m.value}, {"standard_error", m.standard_error}, {"frames", m.frames}};
}

std::vector<float> offset_map_values(const std::string& bytes) {
  std::vector<float> out(bytes.size() / 4);
  for (std::size_t i = 0; i < out.size(); ++i) {
    std::uint32_t bits = 0;
    for (int b = 0; b < 4; ++b)
      bits |= std::uint32_t(std::uint8_t(bytes[4 * i + std::size_t(b)])) << (8 * b);
    std::memcpy(&out[i], &bits, 4);
  }
  return out;
}

json roi_json(const Roi& r) {
  return {{"x", r.x}, {"y", r.y}, {"width", r.width}, {"height", r.height}};
}

json sensor_json(const SensorCalibration& c) {
  const DarkModel& d = c.dark;
  json map = nullptr;
  if (!d.offset_map.empty()) {
    const std::string sha = sha256_hex(offset_map_bytes(d.offset_map));
    map = {{"file", offset_map_name(sha)}, {"sha256", sha}, {"values", d.offset_map.size()}};
  }
  return {{"pixel_format", std::string(gonio::to_string(c.format))},
          {"gain_db", c.gain_db},
          {"black_level", c.black_level},
          {"conversion_gain_e_per_dn", measured_json(c.conversion_gain_e_per_dn)},
          {"read_noise_dn", measured_json(c.read_noise_dn)},
          {"saturation_dn", measured_json(c.saturation_dn)},
          {"saturation_point_dn", measured_json(c.saturation_point_dn)},
          {"linearity_error_pct", measured_json(c.linearity_error_pct)},
          {"prnu_rms", measured_json(c.prnu_rms)},
          {"dark",
           {{"pixel_format", std::string(gonio::to_string(d.format))},
            {"gain_db", d.gain_db},
            {"black_level", d.black_level},
            {"roi", roi_json(d.roi)},
            {"quantisation_step_dn", d.quantisation_step_dn},
            {"offset_dn", measured_json(d.offset_dn)},
            {"rate_dn_per_s", measured_json(d.rate_dn_per_s)},
            {"offset_rate_covariance", d.offset_rate_covariance},
            {"variance_at_zero_dn2", measured_json(d.variance_at_zero_dn2)},
            {"dark_shot_dn2_per_s", measured_json(d.dark_shot_dn2_per_s)},
            {"dsnu_rms_dn", d.dsnu_rms_dn},
            {"non_uniform", d.non_uniform},
            {"offset_map", map},
            {"offset_map_variance_dn2", d.offset_map_variance_dn2},
            {"uniformity", d.uniformity}}}};
}

Result<PixelFormat> pixel_format_at(const ObjectReader& r, std::string_view key) {
  auto name = r.string(key);
  if (!name) return make_error(std::move(name).error());
  auto f = gonio::parse_pixel_format(*name);
  if (!f) return r.fail(key, fmt::format("\"{}\" is not Mono8, Mono12 or Mono16", *name));
  return *f;
}

Result<Roi> roi_at(const ObjectReader& parent, std::string_view key) {
  auto r = parent.object(key);
  if (!r) return make_error(std::move(r).error());
  GONIO_TRY(r->only({"x", "y", "width", "height"}));
  Roi roi;
  const std::pair<const char*, int*> fields[] = {
      {"x", &roi.x}, {"y", &roi.y}, {"width", &roi.width}, {"height", &roi.height}};
  for (const auto& [name, target] : fields) {
    auto v = r->integer(name);
    if (!v) return make_error(std::move(v).error());
    if (*v < 0 || *v > 65535) return r->fail(name, fmt::format("{} not in 0 … 65535", *v));
    *target = int(*v);
  }
  return roi;
}

Result<std::string> read_binary(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    return make_error(ErrorCode::kNotReady, "cannot open {}: {}", path, std::strerror(errno));
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

// The sensor object's own values: settings, Measured quantities and their bounds.
Result<void> sensor_values_from(const ObjectReader& r, SensorCalibration& c) {
  auto format = pixel_format_at(r, "pixel_format");
  if (!format) return make_error(std::move(format).error());
  c.format = *format;
  auto gain = r.number("gain_db");
  if (!gain) return make_error(std::move(gain).error());
  c.gain_db = *gain;
  auto black = r.non_negative("black_level");
  if (!black) return make_error(std::move(black).error());
  c.black_level = *black;
  const std::pair<const char*, Measured*> measured[] = {
      {"conversion_gain_e_per_dn", &c.conversion_gain_e_per_dn},
      {"read_noise_dn", &c.read_noise_dn},
      {"saturation_dn", &c.saturation_dn},
      {"saturation_point_dn", &c.saturation_point_dn},
      {"linearity_error_pct", &c.linearity_error_pct},
      {"prnu_rms", &c.prnu_rms}};
  for (const auto& [name, target] : measured) {
    auto m = r.measured(name);
    if (!m) return make_error(std::move(m).error());
    *target = *m;
  }
  if (!(c.conversion_gain_e_per_dn.value > 0)) {
    return r.fail("conversion_gain_e_per_dn.value",
                  fmt::format("{} must be positive", c.conversion_gain_e_per_dn.value));
  }
  if (!(c.saturation_dn.value > 0)) {
    return r.fail("saturation_dn.value", fmt::format("{} must be positive", c.saturation_dn.value));
  }
  if (c.read_noise_dn.value < 0) {
    return r.fail("read_noise_dn.value", fmt::format("{} must be >= 0", c.read_noise_dn.value));
  }
  if (c.prnu_rms.value < 0) {
    return r.fail("prnu_rms.value", fmt::format("{} must be >= 0", c.prnu_rms.value));
  }
  return {};
}

// The "dark" object but its offset map.
Result<void> dark_from(const ObjectReader& d, DarkModel& m) {
  GONIO_TRY(d.only({"pixel_format", "gain_db", "black_level", "roi", "quantisation_step_dn",
                    "offset_dn", "rate_dn_per_s", "offset_rate_covariance", "variance_at_zero_dn2",
                    "dark_shot_dn2_per_s", "dsnu_rms_dn", "non_uniform", "offset_map",
                    "offset_map_variance_dn2", "uniformity"}));
  auto dformat = pixel_format_at(d, "pixel_format");
  if (!dformat) return make_error(std::move(dformat).error());
  m.format = *dformat;
  auto roi = roi_at(d, "roi");
  if (!roi) return make_error(std::move(roi).error());
  m.roi = *roi;
  const std::pair<const char*, double*> numbers[] = {
      {"gain_db", &m.gain_db},
      {"black_level", &m.black_level},
      {"quantisation_step_dn", &m.quantisation_step_dn},
      {"offset_rate_covariance", &m.offset_rate_covariance},
      {"dsnu_rms_dn", &m.dsnu_rms_dn},
      {"offset_map_variance_dn2", &m.offset_map_variance_dn2}};
  for (const auto& [name, target] : numbers) {
    auto v = d.number(name);
    if (!v) return make_error(std::move(v).error());
    *target = *v;
  }
  if (!(m.quantisation_step_dn > 0)) {
    return d.fail("quantisation_step_dn",
                  fmt::format("{} must be positive", m.quantisation_step_dn));
  }
  const std::pair<const char*, Measured*> dmeasured[] = {
      {"offset_dn", &m.offset_dn},
      {"rate_dn_per_s", &m.rate_dn_per_s},
      {"variance_at_zero_dn2", &m.variance_at_zero_dn2},
      {"dark_shot_dn2_per_s", &m.dark_shot_dn2_per_s}};
  for (const auto& [name, target] : dmeasured) {
    auto v = d.measured(name);
    if (!v) return make_error(std::move(v).error());
    *target = *v;
  }
  auto non_uniform = d.boolean("non_uniform");
  if (!non_uniform) return make_error(std::move(non_uniform).error());
  m.non_uniform = *non_uniform;
  auto uniformity = d.string("uniformity");
  if (!uniformity) return make_error(std::move(uniformity).error());
  m.uniformity = *uniformity;
  return {};
}

// The dark object's "offset_map": null, or the file beside the JSON (read from `folder`)
// with its size and SHA-256, checked against the file's content.
Result<void> offset_map_from(const ObjectReader& d, const std::string& folder, DarkModel& m) {
  auto map = d.member("offset_map");
  if (!map) return make_error(std::move(map).error());
  if ((*map)->is_null()) {
    if (m.non_uniform) return d.fail("offset_map", "null, but non_uniform is true");
    return {};
  }
  auto mr = d.object("offset_map");
  if (!mr) return make_error(std::move(mr).error());
  GONIO_TRY(mr->only({"file", "sha256", "values"}));
  auto file = mr->string("file");
  if (!file) return make_error(std::move(file).error());
  auto sha = mr->string("sha256");
  if (!sha) return make_error(std::move(sha).error());
  auto values = mr->integer("values");
  if (!values) return make_error(std::move(values).error());
  const long long expected = static_cast<long long>(m.roi.width) * m.roi.height;
  if (*values != expected || expected == 0) {
    return mr->fail("values", fmt::format("{} is not the dark ROI's {} × {} = {} pixels", *values,
                                          m.roi.width, m.roi.height, expected));
  }
  if (sha->size() != 64 || *file != offset_map_name(*sha)) {
    return mr->fail("file",
                    fmt::format("\"{}\" is not the name its sha256 gives ({})", *file,
                                sha->size() == 64 ? offset_map_name(*sha) : "a 64-digit hash"));
  }
  if (folder.empty()) return mr->fail("file", "no folder to read it from");
  const std::string path = (std::filesystem::path(folder) / *file).string();
  auto bytes = read_binary(path);
  if (!bytes) return mr->fail("file", bytes.error().message);
  if (bytes->size() != std::size_t(expected) * 4) {
    return mr->fail("file",
                    fmt::format("{} has {} bytes, expected {}", path, bytes->size(), expected * 4));
  }
  const std::string actual = sha256_hex(*bytes);
  if (actual != *sha) {
    return mr->fail("sha256",
                    fmt::format("{} does not match {}'s content ({})", *sha, path, actual));
  }
  m.offset_map = offset_map_values(*bytes);
  for (std::size_t i = 0; i < m.offset_map.size(); ++i) {
    if (!std::isfinite(m.offset_map[i])) {
      return mr->fail("file", fmt::format("{}: value {} is not finite", path, i));
    }
  }
  return {};
}

// The "sensor" object; the offset map's file is read from `folder`.
Result<SensorCalibration> sensor_from(const ObjectReader& r, const std::string& folder) {
  SensorCalibration c;
  GONIO_TRY(
      r.only({"pixel_format", "gain_db", "black_level", "conversion_gain_e_per_dn", "read_noise_dn",
              "saturation_dn", "saturation_point_dn", "linearity_error_pct", "prnu_rms", "dark"}));
  GONIO_TRY(sensor_values_from(r, c));
  auto dr = r.object("dark");
  if (!dr) return make_error(std::move(dr).error());
  GONIO_TRY(dark_from(*dr, c.dark));
  GONIO_TRY(offset_map_from(*dr, folder, c.dark));
  return c;
}

Result<FlatFieldModel> flat_field_model_from(const std::string& s) {
  for (const FlatFieldModel m :
       {FlatFieldModel::kCos4, FlatFieldModel::kCos4V2, FlatFieldModel::kCos4V2V4}) {
    if (to_string(m) == s) return m;
  }
  return make_error(ErrorCode::kInvalidArgument, "\"{}\" is not cos4, cos4+v2 or cos4+v2+v4", s);
}

// The steps of CalibrationSet::from_json, one per top-level key. GONIO_GET(var, expr): the
// value of a Result, or return its error.
#define GONIO_GET(var, expr)                                   \
  auto var##_r = (expr);                                       \
  if (!var##_r) return make_error(std::move(var##_r).error()); \
  auto var = *var##_r

// The version first: a newer file may have other keys.
Result<void> check_version(const ObjectReader& top) {
  GONIO_GET(version, top.integer("format_version"));
  if (version < 1 || version > CalibrationSet::kFormatVersion) {
    return top.fail("format_version",
                    fmt::format("{} is not supported (this gonio reads 1 … {}); a newer "
                                "calibration needs a newer gonio",
                                version, CalibrationSet::kFormatVersion));
  }
  return {};
}

Result<void> created_from(const ObjectReader& top, CalibrationSet& s) {
  GONIO_GET(created, top.string("created"));
  if (auto t = parse_utc(created); !t) return top.fail("created", t.error().message);
  s.created_utc = created;
  return {};
}

Result<void> instrument_from(const ObjectReader& top, CalibrationSet& s) {
  GONIO_GET(inst, top.object("instrument"));
  GONIO_TRY(inst.only({"name", "configuration_hash"}));
  GONIO_GET(inst_name, inst.string("name"));
  GONIO_GET(inst_hash, inst.string("configuration_hash"));
  s.instrument_name = inst_name;
  s.instrument_config_hash = inst_hash;
  return {};
}

Result<void> intrinsics_from(const ObjectReader& top, CalibrationSet& s) {
  GONIO_GET(in, top.object("intrinsics"));
  GONIO_TRY(in.only({"width_px", "height_px", "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3",
                     "stddev", "rms_px"}));
  GONIO_GET(width, in.integer("width_px"));
  GONIO_GET(height, in.integer("height_px"));
  if (width < 1 || width > 65535) return in.fail("width_px", fmt::format("{} out of range", width));
  if (height < 1 || height > 65535) {
    return in.fail("height_px", fmt::format("{} out of range", height));
  }
  s.intrinsics.width_px = int(width);
  s.intrinsics.height_px = int(height);
  const std::pair<const char*, double*> fields[] = {
      {"fx", &s.intrinsics.fx}, {"fy", &s.intrinsics.fy}, {"cx", &s.intrinsics.cx},
      {"cy", &s.intrinsics.cy}, {"k1", &s.intrinsics.k1}, {"k2", &s.intrinsics.k2},
      {"p1", &s.intrinsics.p1}, {"p2", &s.intrinsics.p2}, {"k3", &s.intrinsics.k3}};
  for (const auto& [name, target] : fields) {
    GONIO_GET(v, in.number(name));
    *target = v;
  }
  if (auto ok = s.intrinsics.validate(); !ok) return in.fail("", ok.error().message);
  GONIO_GET(stddev, in.object("stddev"));
  GONIO_TRY(stddev.only({"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"}));
  for (std::size_t i = 0; i < kIntrinsicNames.size(); ++i) {
    GONIO_GET(v, stddev.non_negative(kIntrinsicNames[i]));
    s.intrinsics_stddev[i] = v;
  }
  GONIO_GET(intrinsics_rms, in.non_negative("rms_px"));
  s.intrinsics_rms_px = intrinsics_rms;
  return {};
}

// The gantry's "calibrated": an array of parameter names.
Result<void> gantry_calibrated_from(const ObjectReader& gantry, CalibrationSet& s) {
  GONIO_GET(calibrated, gantry.member("calibrated"));
  if (!calibrated->is_array()) {
    return gantry.fail("calibrated",
                       fmt::format("expected an array, got {}", calibrated->type_name()));
  }
  for (std::size_t k = 0; k < calibrated->size(); ++k) {
    const json& name = (*calibrated)[k];
    const std::string where = fmt::format("calibrated[{}]", k);
    if (!name.is_string()) {
      return gantry.fail(where, fmt::format("expected a parameter name, got {}", name.dump()));
    }
    std::size_t found = kGantryParameterCount;
    for (std::size_t i = 0; i < kGantryParameterCount; ++i)
      if (kGantryParameterNames[i] == name.get<std::string>()) found = i;
    if (found == kGantryParameterCount) {
      return gantry.fail(where, fmt::format("{} is not a gantry parameter", name.dump()));
    }
    s.gantry_calibrated[found] = true;
  }
  return {};
}

// The gantry's "parameters" and "stderr": every parameter, and no other key.
Result<void> gantry_parameters_from(const ObjectReader& gantry, CalibrationSet& s) {
  GONIO_GET(values, gantry.object("parameters"));
  GONIO_GET(sigmas, gantry.object("stderr"));
  for (const ObjectReader* r : {&values, &sigmas}) {
    for (const auto& [key, value] : r->value().items()) {
      bool known = false;
      for (const std::string_view n : kGantryParameterNames)
        known = known || n == key;
      if (!known) return r->fail(key, "unknown gantry parameter");
    }
  }
  for (std::size_t i = 0; i < kGantryParameterCount; ++i) {
    GONIO_GET(v, values.number(kGantryParameterNames[i]));
    GONIO_GET(e, sigmas.non_negative(kGantryParameterNames[i]));
    s.gantry[i] = v;
    s.gantry_stderr[i] = e;
  }
  for (const std::size_t i : {std::size_t{kLightDistance}, std::size_t{kCameraDistance}}) {
    if (!(s.gantry[i] > 0)) {
      return values.fail(kGantryParameterNames[i], fmt::format("{} must be positive", s.gantry[i]));
    }
  }
  return {};
}

Result<void> gantry_from(const ObjectReader& top, CalibrationSet& s) {
  GONIO_GET(gantry, top.object("gantry"));
  GONIO_TRY(
      gantry.only({"parameters", "stderr", "calibrated", "reprojection_rms_px", "mirror_rms_px"}));
  GONIO_GET(reprojection_rms, gantry.non_negative("reprojection_rms_px"));
  GONIO_GET(mirror_rms, gantry.non_negative("mirror_rms_px"));
  s.reprojection_rms_px = reprojection_rms;
  s.mirror_rms_px = mirror_rms;
  GONIO_TRY(gantry_calibrated_from(gantry, s));
  return gantry_parameters_from(gantry, s);
}

// The white reference's geometry: the standard's angles and the poses of its frames.
Result<void> white_geometry_from(const ObjectReader& white, const std::string& origin,
                                 CalibrationSet& s) {
  GONIO_GET(geo, white.object("geometry"));
  GONIO_TRY(geo.only({"theta_i_deg", "theta_o_deg", "joints"}));
  GONIO_GET(ti, geo.number("theta_i_deg"));
  GONIO_GET(to, geo.number("theta_o_deg"));
  s.white.theta_i_deg = ti;
  s.white.theta_o_deg = to;
  GONIO_GET(poses, geo.member("joints"));
  if (!poses->is_array()) {
    return geo.fail("joints", fmt::format("expected an array, got {}", poses->type_name()));
  }
  for (std::size_t k = 0; k < poses->size(); ++k) {
    const ObjectReader p((*poses)[k], origin, geo.full(fmt::format("joints[{}]", k)));
    GONIO_TRY(p.is_object());
    GONIO_TRY(p.only({"light_deg", "detector_deg", "tilt_deg", "azimuth_deg"}));
    GONIO_GET(a, p.number("light_deg"));
    GONIO_GET(b, p.number("detector_deg"));
    GONIO_GET(c, p.number("tilt_deg"));
    GONIO_GET(d, p.number("azimuth_deg"));
    s.white.joints.push_back({a, b, c, d});
  }
  return {};
}

Result<void> white_from(const ObjectReader& top, const std::string& origin, CalibrationSet& s) {
  GONIO_GET(white, top.object("white_reference"));
  GONIO_TRY(white.only({"constant", "constant_sigma", "pixels", "certificate", "geometry"}));
  GONIO_GET(constant, white.number("constant"));
  if (!(constant > 0)) return white.fail("constant", fmt::format("{} must be positive", constant));
  GONIO_GET(constant_sigma, white.non_negative("constant_sigma"));
  GONIO_GET(pixels, white.integer("pixels"));
  if (pixels < 0) return white.fail("pixels", fmt::format("{} must be >= 0", pixels));
  s.white.constant = constant;
  s.white.constant_sigma = constant_sigma;
  s.white.pixels = std::size_t(pixels);
  GONIO_GET(cert, white.object("certificate"));
  GONIO_TRY(cert.only({"reflectance_factor", "reflectance_factor_sigma", "table_file",
                       "table_relative_sigma", "serial", "certificate_date"}));
  GONIO_GET(r, cert.number("reflectance_factor"));
  if (!(r > 0 && r <= 1.2))
    return cert.fail("reflectance_factor", fmt::format("{} not in (0, 1.2]", r));
  GONIO_GET(table_file, cert.string("table_file"));
  s.white.reflectance_factor = r;
  s.white.table_file = table_file;
  // Stated parts of the certificate (absent from files written before they existed).
  if (cert.has("reflectance_factor_sigma")) {
    GONIO_GET(u, cert.non_negative("reflectance_factor_sigma"));
    if (!(u <= 0.5 * r))
      return cert.fail("reflectance_factor_sigma", fmt::format("{} is over half of R", u));
    s.white.reflectance_factor_sigma = u;
  }
  if (cert.has("table_relative_sigma")) {
    GONIO_GET(u, cert.non_negative("table_relative_sigma"));
    if (!(u <= 0.5)) return cert.fail("table_relative_sigma", fmt::format("{} is over 0.5", u));
    s.white.table_relative_sigma = u;
  }
  if (cert.has("serial")) {
    GONIO_GET(serial, cert.string("serial"));
    if (serial.size() > 64 || std::any_of(serial.begin(), serial.end(), [](char c) {
          return static_cast<unsigned char>(c) < 0x20 || c == 0x7f;
        }))
      return cert.fail("serial", "must be at most 64 printable characters");
    s.white.serial = serial;
  }
  if (cert.has("certificate_date")) {
    GONIO_GET(date, cert.string("certificate_date"));
    if (auto d = check_iso_date(date); !d) return cert.fail("certificate_date", d.error().message);
    s.white.certificate_date = date;
  }
  return white_geometry_from(white, origin, s);
}

Result<void> flat_field_from(const ObjectReader& top, CalibrationSet& s) {
  GONIO_GET(ff, top.object("flat_field"));
  GONIO_TRY(ff.only({"model", "v2", "v4", "v2_sigma", "v4_sigma"}));
  GONIO_GET(model, ff.string("model"));
  auto m = flat_field_model_from(model);
  if (!m) return ff.fail("model", m.error().message);
  s.flat_field_model = *m;
  GONIO_GET(v2, ff.number("v2"));
  GONIO_GET(v4, ff.number("v4"));
  GONIO_GET(v2s, ff.non_negative("v2_sigma"));
  GONIO_GET(v4s, ff.non_negative("v4_sigma"));
  s.flat_field = {v2, v4};
  s.v2_sigma = v2s;
  s.v4_sigma = v4s;
  return {};
}

}  // namespace

json CalibrationSet::content() const {
  json gantry_values = json::object(), gantry_sigma = json::object();
  json calibrated = json::array();
  for (std::size_t i = 0; i < kGantryParameterCount; ++i) {
    const std::string name(kGantryParameterNames[i]);
    gantry_values[name] = gantry[i];
    gantry_sigma[name] = gantry_stderr[i];
    if (gantry_calibrated[i]) calibrated.push_back(name);
  }
  json stddev = json::object();
  for (std::size_t i = 0; i < kIntrinsicNames.size(); ++i)
    stddev[kIntrinsicNames[i]] = intrinsics_stddev[i];
  json poses = json::array();
  for (const Joints& j : white.joints)
    poses.push_back(joints_json(j));
  const CameraIntrinsics& c = intrinsics;
  return {
      {"format_version", kFormatVersion},
      {"created", created_utc},
      {"instrument", {{"name", instrument_name}, {"configuration_hash", instrument_config_hash}}},
      {"intrinsics",
       {{"width_px", c.width_px},
        {"height_px", c.height_px},
        {"fx", c.fx},
        {"fy", c.fy},
        {"cx", c.cx},
        {"cy", c.cy},
        {"k1", c.k1},
        {"k2", c.k2},
        {"p1", c.p1},
        {"p2", c.p2},
        {"k3", c.k3},
        {"stddev", stddev},
        {"rms_px", intrinsics_rms_px}}},
      {"gantry",
       {{"parameters", gantry_values},
        {"stderr", gantry_sigma},
        {"calibrated", calibrated},
        {"reprojection_rms_px", reprojection_rms_px},
        {"mirror_rms_px", mirror_rms_px}}},
      {"sensor", sensor_json(sensor_calibration)},
      {"white_reference",
       {{"constant", white.constant},
        {"constant_sigma", white.constant_sigma},
        {"pixels", white.pixels},
        {"certificate", certificate_json(white)},
        {"geometry",
         {{"theta_i_deg", white.theta_i_deg},
          {"theta_o_deg", white.theta_o_deg},
          {"joints", poses}}}}},
      {"flat_field",
       {{"model", std::string(to_string(flat_field_model))},
        {"v2", flat_field.v2},
        {"v4", flat_field.v4},
        {"v2_sigma", v2_sigma},
        {"v4_sigma", v4_sigma}}}};
}

std::string CalibrationSet::compute_id() const {
  // nlohmann::json keeps object keys sorted, and dump() writes doubles to round-trip.
  return "sha256:" + sha256_hex(content().dump());
}

json CalibrationSet::to_json() const {
  json j = content();
  j["id"] = compute_id();
  return j;
}

Result<CalibrationSet> CalibrationSet::from_json(const json& j, const std::string& origin,
                                                 const std::string& folder) {
  const ObjectReader top(j, origin, "");
  GONIO_TRY(top.is_object());
  GONIO_TRY(check_version(top));
  GONIO_TRY(top.only({"format_version", "id", "created", "instrument", "intrinsics", "gantry",
                      "sensor", "white_reference", "flat_field"}));
  CalibrationSet s;
  GONIO_GET(id, top.string("id"));
  GONIO_TRY(created_from(top, s));
  GONIO_TRY(instrument_from(top, s));
  GONIO_TRY(intrinsics_from(top, s));
  GONIO_TRY(gantry_from(top, s));
  GONIO_GET(sensor_reader, top.object("sensor"));
  GONIO_GET(sensor, sensor_from(sensor_reader, folder));
  s.sensor_calibration = std::move(sensor);
  GONIO_TRY(white_from(top, origin, s));
  GONIO_TRY(flat_field_from(top, s));
#undef GONIO_GET

  s.id = s.compute_id();
  if (id != s.id) {
    return top.fail("id", fmt::format("{} does not match the content ({}): the file was edited "
                                      "after it was written",
                                      id, s.id));
  }
  return s;
}

}  // namespace gonio::calibration
