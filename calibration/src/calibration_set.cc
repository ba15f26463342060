// The stored calibration: the set made from the calibrations, its atomic save and its load,
// and the run policy for missing, outdated and foreign calibrations. The file's JSON (every
// key checked, the version, the content the id hashes) is calibration_set_json.cc.
#include "gonio/calibration/calibration_set.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "calibration_set_json.h"
#include "gonio/common/sha256.h"
#include "gonio/kinematics/direction.h"

namespace gonio::calibration {
namespace {

using detail::offset_map_bytes;
using detail::offset_map_name;
using nlohmann::json;

Result<void> write_atomically(const std::string& path, const std::string& text) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  const std::string tmp =
      (dir / ("." + target.filename().string() + ".tmp." + std::to_string(::getpid()))).string();
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    return make_error(ErrorCode::kIo, "calibration {}: cannot create {}: {}", path, tmp,
                      std::strerror(errno));
  }
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int e = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      return make_error(ErrorCode::kIo, "calibration {}: writing {}: {}", path, tmp,
                        std::strerror(e));
    }
    done += std::size_t(n);
  }
  if (::fsync(fd) != 0) {
    const int e = errno;
    ::close(fd);
    ::unlink(tmp.c_str());
    return make_error(ErrorCode::kIo, "calibration {}: fsync of {}: {}", path, tmp,
                      std::strerror(e));
  }
  ::close(fd);
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    return make_error(ErrorCode::kIo, "calibration {}: rename from {}: {}", path, tmp,
                      std::strerror(e));
  }
  // The rename itself is durable once the folder is synced.
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return {};
}

}  // namespace

std::string format_utc(std::chrono::system_clock::time_point t) {
  const std::time_t s = std::chrono::system_clock::to_time_t(t);
  std::tm tm{};
  ::gmtime_r(&s, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

Result<std::chrono::system_clock::time_point> parse_utc(const std::string& text) {
  std::tm tm{};
  std::istringstream in(text);
  in >> std::get_time(&tm, "%Y-%m-%dT%H:%M:%SZ");
  if (in.fail() || text.size() != 20 || text.back() != 'Z') {
    return make_error(ErrorCode::kInvalidArgument,
                      "\"{}\" is not a UTC time of the form 2026-12-13T13:10:05Z", text);
  }
  // The clock's nanoseconds reach the year 2262; a calibration is made after 1970.
  if (tm.tm_year + 1900 < 1970 || tm.tm_year + 1900 > 2200) {
    return make_error(ErrorCode::kInvalidArgument, "\"{}\": the year must be within 1970 … 2200",
                      text);
  }
  const std::time_t s = ::timegm(&tm);
  const auto t = std::chrono::system_clock::from_time_t(s);
  // timegm normalises 2026-02-30 into March: such a time is not the one written.
  if (format_utc(t) != text)
    return make_error(ErrorCode::kInvalidArgument, "\"{}\": no such time", text);
  return t;
}

void CalibrationSet::set_geometry(const GeometricCalibration& g) {
  intrinsics = g.intrinsics;
  intrinsics_stddev = g.intrinsics_stddev;
  intrinsics_rms_px = g.intrinsics_rms_px;
  gantry = g.gantry;
  gantry_stderr = g.stderr_;
  gantry_calibrated = g.calibrated;
  reprojection_rms_px = g.reprojection_rms_px;
  mirror_rms_px = g.mirror_rms_px;
}

std::string CalibrationSet::offset_map_file() const {
  const auto& map = sensor_calibration.dark.offset_map;
  if (map.empty()) return {};
  return offset_map_name(sha256_hex(offset_map_bytes(map)));
}

void CalibrationSet::set_white_reference(const WhiteReference& reference,
                                         const WhiteCertificate& certificate,
                                         std::vector<Joints> joints) {
  white.constant = reference.constant;
  white.constant_sigma = reference.constant_sigma;
  white.pixels = reference.pixels;
  white.reflectance_factor = certificate.reflectance_factor;
  white.reflectance_factor_sigma = certificate.table ? 0 : certificate.reflectance_factor_sigma;
  white.table_file = certificate.table_name();
  white.table_relative_sigma = certificate.table ? certificate.table_relative_sigma : 0;
  white.serial = certificate.serial;
  white.certificate_date = certificate.certificate_date;
  white.joints = std::move(joints);
  if (!white.joints.empty()) {
    // The standard's geometry at its centre, from this set's calibrated chain.
    const PoseGeometry pose(InstrumentGeometry{intrinsics, gantry}, {}, white.joints.front());
    white.theta_i_deg = kinematics::polar_angle_deg(pose.light_sample());
    white.theta_o_deg = kinematics::polar_angle_deg(pose.camera_sample());
  }
  flat_field_model = reference.flat_field_model;
  flat_field = reference.flat_field;
  v2_sigma = reference.v2_sigma;
  v4_sigma = reference.v4_sigma;
}

Result<void> CalibrationSet::save(const std::string& path) {
  if (created_utc.empty()) created_utc = format_utc(std::chrono::system_clock::now());
  if (auto t = parse_utc(created_utc); !t) {
    return make_error(ErrorCode::kInvalidArgument, "calibration {}: created: {}", path,
                      t.error().message);
  }
  id = compute_id();
  if (const std::string map = offset_map_file(); !map.empty()) {
    const std::filesystem::path target(path);
    const std::string map_path =
        (target.has_parent_path() ? target.parent_path() / map : std::filesystem::path(map))
            .string();
    GONIO_TRY(write_atomically(map_path, offset_map_bytes(sensor_calibration.dark.offset_map)));
  }
  return write_atomically(path, to_json().dump(2) + "\n");
}

Result<CalibrationSet> CalibrationSet::load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return make_error(ErrorCode::kNotReady, "calibration {}: cannot open: {}", path,
                      std::strerror(errno));
  }
  std::stringstream buffer;
  buffer << in.rdbuf();
  const json j = json::parse(buffer.str(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    return make_error(ErrorCode::kInvalidArgument, "calibration {}: not valid JSON", path);
  }
  const std::filesystem::path p(path);
  return from_json(j, path, p.has_parent_path() ? p.parent_path().string() : std::string("."));
}

PipelineCalibration CalibrationSet::to_pipeline() const {
  PipelineCalibration p;
  p.geometry.intrinsics = intrinsics;
  p.geometry.gantry = gantry;
  p.flat_field = flat_field;
  p.instrument_constant = white.constant;
  p.instrument_constant_sigma = white.constant_sigma;
  p.certificate_relative_sigma = white.certificate_relative_sigma();
  p.prnu_rms = sensor_calibration.prnu_rms.value;
  p.relative = false;
  p.id = id.empty() ? compute_id() : id;
  return p;
}

Result<RunCalibration> load_for_run(const std::string& path, const RunCalibrationOptions& options) {
  const auto uncalibrated = [&](const std::string& why) -> Result<RunCalibration> {
    if (!options.allow_uncalibrated) {
      return make_error(ErrorCode::kNotReady,
                        "{}; calibrate the instrument, or ask for an uncalibrated run "
                        "(nominal geometry, f_r in relative units)",
                        why);
    }
    RunCalibration r;
    r.calibration.relative = true;
    r.calibration.instrument_constant = 1;
    r.calibration.id = "uncalibrated";
    r.id = "uncalibrated";
    r.note = why;
    r.uncalibrated = true;
    return r;
  };
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    return uncalibrated(fmt::format("calibration {}: no such file", path));
  }
  auto set = CalibrationSet::load(path);
  if (!set) return make_error(std::move(set).error());
  if (set->instrument_name != options.instrument_name) {
    return uncalibrated(fmt::format("calibration {} ({}) is for instrument \"{}\", not \"{}\"",
                                    path, set->id, set->instrument_name, options.instrument_name));
  }
  if (!options.instrument_config_hash.empty() &&
      set->instrument_config_hash != options.instrument_config_hash) {
    return uncalibrated(
        fmt::format("calibration {} ({}) was made with instrument configuration {}, the run has {}",
                    path, set->id, set->instrument_config_hash, options.instrument_config_hash));
  }
  const auto now = options.now.value_or(std::chrono::system_clock::now());
  const auto created = *parse_utc(set->created_utc);  // checked by load()
  const auto age = std::chrono::duration_cast<std::chrono::seconds>(now - created);
  if (age > options.validity) {
    return uncalibrated(fmt::format(
        "calibration {} ({}) is outdated: created {}, {:.1f} days ago, valid for {:.1f} days", path,
        set->id, set->created_utc, double(age.count()) / 86400.0,
        double(options.validity.count()) / 86400.0));
  }
  RunCalibration r;
  r.calibration = set->to_pipeline();
  r.sensor = set->sensor();
  r.id = set->id;
  r.white_standard = set->white.describe_certificate();
  r.white = set->white;
  return r;
}

}  // namespace gonio::calibration
