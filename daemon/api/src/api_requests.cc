// The decoders of api_json.h: the request bodies goniod accepts, checked strictly.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <string>

#include "gonio/api/api_json.h"
#include "gonio/brdf/sample_file.h"
#include "gonio/calibration/white_reference.h"

namespace gonio::api {

using json = nlohmann::ordered_json;
namespace {

tl::unexpected<Error> bad(std::string message) {
  return tl::unexpected<Error>(Error{ErrorCode::kInvalidArgument, std::move(message)});
}

// The deepest nesting of arrays and objects in `text`, counted outside strings; stops
// counting once past `limit`.
int nesting_depth(std::string_view text, int limit) {
  int depth = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (char c : text) {
    if (in_string) {
      if (escaped)
        escaped = false;
      else if (c == '\\')
        escaped = true;
      else if (c == '"')
        in_string = false;
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
      if (deepest > limit) return deepest;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return deepest;
}

// The fields of one JSON object, read by name with their path ("body.joints") in errors.
class Fields {
 public:
  Fields(const json& object, std::string path) : object_(object), path_(std::move(path)) {}

  std::string where(std::string_view key) const { return path_ + "." + std::string(key); }
  bool has(std::string_view key) const { return object_.contains(std::string(key)); }

  Result<void> expect_only(std::initializer_list<std::string_view> known) const {
    for (const auto& [key, value] : object_.items()) {
      if (std::find(known.begin(), known.end(), key) != known.end()) continue;
      std::string list;
      for (std::string_view k : known)
        list += (list.empty() ? "" : ", ") + std::string(k);
      return bad(fmt::format("{}: unknown key (known keys: {})", where(describe_key(key)),
                             list.empty() ? "none" : list));
    }
    return {};
  }

  Result<std::optional<double>> number(std::string_view key) const {
    if (!has(key)) return std::optional<double>();
    const json& v = object_.at(std::string(key));
    if (!v.is_number())
      return bad(fmt::format("{} = {}: must be a number", where(key), describe_value(v)));
    const double d = v.get<double>();
    if (!std::isfinite(d))
      return bad(fmt::format("{} = {}: must be finite", where(key), describe_value(v)));
    return std::optional<double>(d);
  }
  Result<double> required_number(std::string_view key) const {
    auto v = number(key);
    if (!v) return tl::unexpected(std::move(v.error()));
    if (!*v) return bad(fmt::format("{}: required number is missing", where(key)));
    return **v;
  }
  Result<double> number_in(std::string_view key, double lo, double hi) const {
    auto v = required_number(key);
    if (v && !(*v >= lo && *v <= hi))
      return bad(fmt::format("{} = {}: must be in [{}, {}]", where(key),
                             describe_value(object_.at(std::string(key))), lo, hi));
    return v;
  }

  Result<std::optional<std::string>> string(std::string_view key) const {
    if (!has(key)) return std::optional<std::string>();
    const json& v = object_.at(std::string(key));
    if (!v.is_string())
      return bad(fmt::format("{} = {}: must be a string", where(key), describe_value(v)));
    return std::optional<std::string>(v.get<std::string>());
  }
  Result<std::string> required_string(std::string_view key) const {
    auto v = string(key);
    if (!v) return tl::unexpected(std::move(v.error()));
    if (!*v) return bad(fmt::format("{}: required string is missing", where(key)));
    return std::move(**v);
  }

  Result<std::optional<bool>> boolean(std::string_view key) const {
    if (!has(key)) return std::optional<bool>();
    const json& v = object_.at(std::string(key));
    if (!v.is_boolean())
      return bad(fmt::format("{} = {}: must be true or false", where(key), describe_value(v)));
    return std::optional<bool>(v.get<bool>());
  }

  Result<const json*> object(std::string_view key) const {
    if (!has(key)) return static_cast<const json*>(nullptr);
    const json& v = object_.at(std::string(key));
    if (!v.is_object())
      return bad(fmt::format("{} = {}: must be an object", where(key), describe_value(v)));
    return &v;
  }

  // A key as it appears in a path: quoted when it is not a plain word.
  static std::string describe_key(const std::string& key) {
    const bool plain = !key.empty() && std::all_of(key.begin(), key.end(), [](char c) {
      return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
    });
    return plain ? key : describe_value(json(key), 60);
  }

 private:
  const json& object_;
  std::string path_;
};

// A name the plan may use for a file it refers to: relative, inside its folder.
bool plain_relative_path(const std::string& name) {
  if (name.empty() || name.size() > 255 || name.front() == '/') return false;
  if (name.find('\0') != std::string::npos || name.find('\\') != std::string::npos) return false;
  std::size_t start = 0;
  while (start <= name.size()) {
    const std::size_t end = std::min(name.find('/', start), name.size());
    const std::string_view part(name.data() + start, end - start);
    if (part.empty() || part == "." || part == "..") return false;
    start = end + 1;
  }
  return true;
}

}  // namespace

Result<json> parse_body(std::string_view text) {
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos) return json::object();
  if (nesting_depth(text, kMaxBodyDepth) > kMaxBodyDepth)
    return bad(fmt::format("body: nested deeper than {} levels", kMaxBodyDepth));
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    // what() is "[json.exception.parse_error.101] parse error at …" (or out_of_range.406
    // for a number beyond a double): keep the sentence.
    std::string what = e.what();
    if (const auto at = what.find("] "); at != std::string::npos) what = what.substr(at + 2);
    return bad("body: malformed JSON: " + what);
  }
  if (!j.is_object())
    return bad(fmt::format("body = {}: must be a JSON object", describe_value(j)));
  return j;
}

Result<engine::SubmitRequest> parse_submit_request(std::string_view body) {
  auto j = parse_body(body);
  if (!j) return tl::unexpected(std::move(j.error()));
  const Fields f(*j, "body");
  GONIO_TRY(f.expect_only({"plan", "plan_name", "files", "allow_uncalibrated"}));
  engine::SubmitRequest r;
  auto plan = f.required_string("plan");
  if (!plan) return tl::unexpected(std::move(plan.error()));
  if (plan->find_first_not_of(" \t\r\n") == std::string::npos)
    return bad("body.plan: empty: it must be the plan file's text");
  r.plan_text = std::move(*plan);
  auto name = f.string("plan_name");
  if (!name) return tl::unexpected(std::move(name.error()));
  if (*name) {
    if (!plain_relative_path(**name) || (*name)->find('/') != std::string::npos)
      return bad(fmt::format("body.plan_name = {}: must be a plain file name (no folders)",
                             describe_value(json(**name))));
    r.plan_name = **name;
  }
  auto files = f.object("files");
  if (!files) return tl::unexpected(std::move(files.error()));
  if (*files) {
    for (const auto& [file, text] : (*files)->items()) {
      const std::string where = "body.files[" + describe_value(json(file), 60) + "]";
      if (!plain_relative_path(file))
        return bad(where +
                   ": must be a relative path inside the plan's folder (no '..', no "
                   "leading '/')");
      if (!text.is_string())
        return bad(fmt::format("{} = {}: must be a string (the file's text)", where,
                               describe_value(text)));
      r.files.emplace(file, text.get<std::string>());
    }
  }
  auto allow = f.boolean("allow_uncalibrated");
  if (!allow) return tl::unexpected(std::move(allow.error()));
  r.allow_uncalibrated = allow->value_or(false);
  return r;
}

Result<engine::PauseMode> parse_pause_request(std::string_view body) {
  auto j = parse_body(body);
  if (!j) return tl::unexpected(std::move(j.error()));
  const Fields f(*j, "body");
  GONIO_TRY(f.expect_only({"mode"}));
  auto mode = f.string("mode");
  if (!mode) return tl::unexpected(std::move(mode.error()));
  if (!*mode || **mode == "boundary") return engine::PauseMode::kAtBoundary;
  if (**mode == "now") return engine::PauseMode::kNow;
  return bad(
      fmt::format("body.mode = {}: must be \"boundary\" or \"now\"", describe_value(json(**mode))));
}

Result<std::string> parse_continue_request(std::string_view body) {
  auto j = parse_body(body);
  if (!j) return tl::unexpected(std::move(j.error()));
  const Fields f(*j, "body");
  GONIO_TRY(f.expect_only({"request"}));
  auto id = f.required_string("request");
  if (id && id->empty()) return bad("body.request = \"\": must name the waiting request");
  return id;
}

Result<engine::MoveRequest> parse_move_request(std::string_view body) {
  auto j = parse_body(body);
  if (!j) return tl::unexpected(std::move(j.error()));
  const Fields f(*j, "body");
  GONIO_TRY(f.expect_only({"theta_i", "phi_i", "theta_o", "phi_o", "joints"}));
  engine::MoveRequest r;
  const bool angles = f.has("theta_i") || f.has("phi_i") || f.has("theta_o") || f.has("phi_o");
  if (angles && f.has("joints")) return bad("body: give the four angles or \"joints\", not both");
  if (!angles && !f.has("joints"))
    return bad("body: give theta_i, phi_i, theta_o, phi_o (degrees) or \"joints\"");
  if (angles) {
    kinematics::DirectionPair p;
    auto ti = f.number_in("theta_i", 0, 90);
    if (!ti) return tl::unexpected(std::move(ti.error()));
    auto pi = f.number_in("phi_i", -360, 360);
    if (!pi) return tl::unexpected(std::move(pi.error()));
    auto to = f.number_in("theta_o", 0, 90);
    if (!to) return tl::unexpected(std::move(to.error()));
    auto po = f.number_in("phi_o", -360, 360);
    if (!po) return tl::unexpected(std::move(po.error()));
    p.in = {*ti, *pi};
    p.out = {*to, *po};
    r.pair = p;
    return r;
  }
  auto joints = f.object("joints");
  if (!joints) return tl::unexpected(std::move(joints.error()));
  const Fields jf(**joints, "body.joints");
  GONIO_TRY(jf.expect_only({"light", "detector", "tilt", "azimuth"}));
  kinematics::Joints k;
  double* slots[] = {&k.light_deg, &k.detector_deg, &k.tilt_deg, &k.azimuth_deg};
  const char* names[] = {"light", "detector", "tilt", "azimuth"};
  for (int i = 0; i < 4; ++i) {
    auto v = jf.number_in(names[i], -3600, 3600);
    if (!v) return tl::unexpected(std::move(v.error()));
    *slots[i] = *v;
  }
  r.joints = k;
  return r;
}

Result<engine::CaptureRequest> parse_capture_request(std::string_view body) {
  auto j = parse_body(body);
  if (!j) return tl::unexpected(std::move(j.error()));
  const Fields f(*j, "body");
  GONIO_TRY(f.expect_only({"exposure_us", "dark"}));
  engine::CaptureRequest r;
  auto exposure = f.number("exposure_us");
  if (!exposure) return tl::unexpected(std::move(exposure.error()));
  if (*exposure) {
    if (!(**exposure > 0 && **exposure <= 3.6e9))
      return bad(
          fmt::format("body.exposure_us = {}: must be in (0, 3.6e9] (microseconds)", **exposure));
    r.exposure_us = **exposure;
  }
  auto dark = f.boolean("dark");
  if (!dark) return tl::unexpected(std::move(dark.error()));
  r.dark = dark->value_or(false);
  return r;
}

// body.white_standard of POST /calibrate (docs/api.md): the whole certificate, R or a table.
Result<calibration::WhiteCertificate> parse_white_standard(const json& object) {
  const Fields f(object, "body.white_standard");
  GONIO_TRY(f.expect_only({"reflectance_factor", "reflectance_factor_sigma", "table", "table_name",
                           "table_relative_sigma", "serial", "certificate_date"}));
  if (f.has("table") && f.has("reflectance_factor"))
    return bad(
        "body.white_standard: give either reflectance_factor or a certified table, not "
        "both (the table replaces R/π)");
  if (!f.has("table") && !f.has("reflectance_factor"))
    return bad(
        "body.white_standard: a certificate states reflectance_factor or a certified "
        "table (the whole certificate: what is not given takes the defaults, not the "
        "configuration's)");
  if (f.has("table") && f.has("reflectance_factor_sigma"))
    return bad(
        "body.white_standard.reflectance_factor_sigma: given with a certified table "
        "(which replaces R: give table_relative_sigma)");
  calibration::WhiteCertificate c;
  const auto number = [&](std::string_view key, double lo, double hi, double& out) -> Result<void> {
    if (!f.has(key)) return {};
    auto v = f.number_in(key, lo, hi);
    if (!v) return tl::unexpected(std::move(v.error()));
    out = *v;
    return {};
  };
  GONIO_TRY(number("reflectance_factor", 1e-3, 1.2, c.reflectance_factor));
  GONIO_TRY(number("reflectance_factor_sigma", 0, 0.5 * c.reflectance_factor,
                   c.reflectance_factor_sigma));
  auto table = f.string("table");
  if (!table) return tl::unexpected(std::move(table.error()));
  auto table_name = f.string("table_name");
  if (!table_name) return tl::unexpected(std::move(table_name.error()));
  if (*table_name && !*table) return bad("body.white_standard.table_name: given without a table");
  if (f.has("table_relative_sigma") && !*table)
    return bad("body.white_standard.table_relative_sigma: given without a table");
  GONIO_TRY(number("table_relative_sigma", 0, 0.5, c.table_relative_sigma));
  if (*table_name && (!plain_relative_path(**table_name) ||
                      (*table_name)->find('/') != std::string::npos || (*table_name)->size() > 128))
    return bad(
        fmt::format("body.white_standard.table_name = {}: must be a plain file name (no "
                    "folders, at most 128 characters)",
                    describe_value(json(**table_name))));
  if (*table) {
    c.table_file = *table_name ? **table_name : std::string("certified-table.csv");
    auto samples = brdf::parse_samples(**table, "body.white_standard.table (" + c.table_file + ")");
    if (!samples) return bad(samples.error().message);
    auto t = calibration::CertifiedTable::from_samples(*samples);
    if (!t) return bad(t.error().message);
    c.table = std::move(*t);
  }
  auto serial = f.string("serial");
  if (!serial) return tl::unexpected(std::move(serial.error()));
  if (*serial) c.serial = **serial;
  auto date = f.string("certificate_date");
  if (!date) return tl::unexpected(std::move(date.error()));
  if (*date) c.certificate_date = **date;
  if (auto valid = c.validate(); !valid)
    return bad("body.white_standard: " + valid.error().message);
  return c;
}

Result<engine::CalibrateRequest> parse_calibrate_request(std::string_view body) {
  auto j = parse_body(body);
  if (!j) return tl::unexpected(std::move(j.error()));
  const Fields f(*j, "body");
  GONIO_TRY(f.expect_only({"instrument_name", "white_standard"}));
  engine::CalibrateRequest r;
  auto white = f.object("white_standard");
  if (!white) return tl::unexpected(std::move(white.error()));
  if (*white) {
    auto certificate = parse_white_standard(**white);
    if (!certificate) return tl::unexpected(std::move(certificate.error()));
    r.white_standard = std::move(*certificate);
  }
  auto name = f.string("instrument_name");
  if (!name) return tl::unexpected(std::move(name.error()));
  if (*name) {
    const std::string& n = **name;
    const bool ok = !n.empty() && n.size() <= 64 && std::all_of(n.begin(), n.end(), [](char c) {
      return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
             c == '-' || c == '_' || c == '.';
    });
    if (!ok)
      return bad(
          fmt::format("body.instrument_name = {}: must be 1 to 64 letters, digits, '-', "
                      "'_' or '.'",
                      describe_value(json(n))));
    r.instrument_name = n;
  }
  return r;
}

Result<FitRequest> parse_fit_request(std::string_view body) {
  auto j = parse_body(body);
  if (!j) return tl::unexpected(std::move(j.error()));
  const Fields f(*j, "body");
  GONIO_TRY(f.expect_only({"model", "loss"}));
  FitRequest r;
  auto model = f.string("model");
  if (!model) return tl::unexpected(std::move(model.error()));
  if (*model) {
    if ((*model)->empty()) return bad("body.model = \"\": must name a model or be \"auto\"");
    r.model = **model;
  }
  auto loss = f.string("loss");
  if (!loss) return tl::unexpected(std::move(loss.error()));
  if (*loss) {
    if (**loss != "log" && **loss != "relative" && **loss != "cosine")
      return bad(fmt::format("body.loss = {}: must be \"log\", \"relative\" or \"cosine\"",
                             describe_value(json(**loss))));
    r.loss = **loss;
  }
  return r;
}

Result<void> parse_empty_request(std::string_view body) {
  auto j = parse_body(body);
  if (!j) return tl::unexpected(std::move(j.error()));
  return Fields(*j, "body").expect_only({});
}

}  // namespace gonio::api
