// The instrument constant and the flat field from frames of the white reference standard.
#include "gonio/calibration/white_reference.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numbers>
#include <tuple>

#include "gonio/kinematics/direction.h"
#include "linear_image_check.h"

namespace gonio::calibration {
namespace {

// Index of the grid interval holding x and the weight of its upper node; clamps outside.
void locate(const std::vector<double>& grid, double x, std::size_t& i, double& t, bool& clamped) {
  if (grid.size() == 1) {
    i = 0;
    t = 0;
    return;
  }
  if (x <= grid.front()) {
    clamped = clamped || x < grid.front() - 1e-9;
    i = 0;
    t = 0;
    return;
  }
  if (x >= grid.back()) {
    clamped = clamped || x > grid.back() + 1e-9;
    i = grid.size() - 2;
    t = 1;
    return;
  }
  i = std::size_t(std::upper_bound(grid.begin(), grid.end(), x) - grid.begin()) - 1;
  t = (x - grid[i]) / (grid[i + 1] - grid[i]);
}

double folded_dphi(double phi_i, double phi_o) {
  double d = std::fmod(std::abs(phi_o - phi_i), 360.0);
  return d > 180.0 ? 360.0 - d : d;
}

// Solves the symmetric positive definite n × n system by Gauss–Jordan elimination with
// partial pivoting, also returning the inverse; false when singular.
template <std::size_t N>
bool invert(std::array<std::array<double, N>, N> a, std::array<std::array<double, N>, N>& inv,
            std::size_t n) {
  for (std::size_t r = 0; r < n; ++r) {
    for (std::size_t c = 0; c < n; ++c)
      inv[r][c] = r == c ? 1.0 : 0.0;
  }
  const double scale = std::max({std::abs(a[0][0]), 1e-300});
  for (std::size_t col = 0; col < n; ++col) {
    std::size_t pivot = col;
    for (std::size_t r = col + 1; r < n; ++r) {
      if (std::abs(a[r][col]) > std::abs(a[pivot][col])) pivot = r;
    }
    if (!(std::abs(a[pivot][col]) > 1e-13 * scale)) return false;
    std::swap(a[col], a[pivot]);
    std::swap(inv[col], inv[pivot]);
    const double p = a[col][col];
    for (std::size_t c = 0; c < n; ++c) {
      a[col][c] /= p;
      inv[col][c] /= p;
    }
    for (std::size_t r = 0; r < n; ++r) {
      if (r == col) continue;
      const double f = a[r][col];
      for (std::size_t c = 0; c < n; ++c) {
        a[r][c] -= f * a[col][c];
        inv[r][c] -= f * inv[col][c];
      }
    }
  }
  return true;
}

struct Observation {
  double rate;  // DN/(s·A)
  double var;   // its variance
  double g;     // cos⁴θ_c f_r,white cos θ_i / r_L²
  double t;     // ρ² / ρ²_scale
};

struct Fit {
  bool ok = false;
  std::size_t terms = 0;
  std::array<double, 3> b{};
  std::array<std::array<double, 3>, 3> cov{};
  double reduced_chi2 = 0;
};

// rate = g (b0 + b1 t + b2 t²) by least squares with weights that depend on the geometry
// alone: weighting by the pixels' own variances, which are estimated from their measured
// values, would bias C low by about 1/N_e (a pixel that came out high gets less weight).
// The covariance is the sandwich N⁻¹ (Σ g² var b bᵀ) N⁻¹ with N = Σ g² b bᵀ.
Fit fit_polynomial(const std::vector<Observation>& obs, std::size_t terms) {
  Fit f;
  f.terms = terms;
  std::array<std::array<double, 3>, 3> normal{}, meat{}, inv{};
  std::array<double, 3> rhs{};
  for (const Observation& o : obs) {
    const std::array<double, 3> basis{o.g, o.g * o.t, o.g * o.t * o.t};
    for (std::size_t r = 0; r < terms; ++r) {
      rhs[r] += basis[r] * o.rate;
      for (std::size_t c = 0; c < terms; ++c) {
        normal[r][c] += basis[r] * basis[c];
        meat[r][c] += o.var * basis[r] * basis[c];
      }
    }
  }
  if (!invert<3>(normal, inv, terms)) return f;
  for (std::size_t r = 0; r < terms; ++r) {
    for (std::size_t c = 0; c < terms; ++c)
      f.b[r] += inv[r][c] * rhs[c];
  }
  double chi2 = 0;
  for (const Observation& o : obs) {
    const double model = o.g * (f.b[0] + o.t * (f.b[1] + o.t * f.b[2]));
    chi2 += (o.rate - model) * (o.rate - model) / o.var;
  }
  const double dof = double(obs.size()) - double(terms);
  f.reduced_chi2 = dof > 0 ? chi2 / dof : 0.0;
  const double birge = std::max(1.0, f.reduced_chi2);
  for (std::size_t r = 0; r < terms; ++r) {
    for (std::size_t c = 0; c < terms; ++c) {
      double v = 0;
      for (std::size_t a = 0; a < terms; ++a) {
        for (std::size_t b = 0; b < terms; ++b)
          v += inv[r][a] * meat[a][b] * inv[b][c];
      }
      f.cov[r][c] = v * birge;
    }
  }
  f.ok = f.b[0] > 0;
  return f;
}

// Standard deviation of the fitted factor F = 1 + (b1 t + b2 t²)/b0 at t.
double factor_sigma(const Fit& f, double t) {
  const double b0 = f.b[0];
  const std::array<double, 3> grad{-(f.b[1] * t + f.b[2] * t * t) / (b0 * b0), t / b0, t * t / b0};
  double var = 0;
  for (std::size_t r = 0; r < f.terms; ++r) {
    for (std::size_t c = 0; c < f.terms; ++c)
      var += grad[r] * f.cov[r][c] * grad[c];
  }
  return std::sqrt(std::max(0.0, var));
}

double sensor_corner_rho(const CameraIntrinsics& c) {
  double best = 0;
  for (const double u : {0.0, double(c.width_px - 1)}) {
    for (const double v : {0.0, double(c.height_px - 1)}) {
      double x = 0, y = 0;
      if (c.undistort(u, v, x, y)) best = std::max(best, std::hypot(x, y));
    }
  }
  return best;
}

// A usable pixel of the standard: its rate and variance, the geometry factor g and ρ².
struct Raw {
  double rate, var, g, rho2;
};

// The usable pixels of frame f, appended to raw: on the standard's interior (within `half`
// of its centre), lit, unflagged, with a finite rate and a positive variance; at least one.
Result<void> frame_pixels(std::span<const WhiteFrame> frames, std::size_t f,
                          const InstrumentGeometry& geometry, const WhiteCertificate& certificate,
                          double half, PixelRows& rows, std::vector<Raw>& raw,
                          WhiteReference& out) {
  const LinearImage& image = frames[f].image;
  GONIO_TRY(check_linear_image(image, fmt::format("white reference: frame {}", f)));
  auto table = RayTable::create(geometry.intrinsics, image.roi);
  if (!table)
    return make_error(
        std::move(table).error().with_context(fmt::format("white reference: frame {}: ", f)));
  const PoseGeometry pose(geometry, FlatField{}, frames[f].joints);
  const std::size_t n = table->size();
  pose.compute(*table, 0, n, rows);
  std::size_t used = 0;
  for (std::size_t k = 0; k < n; ++k) {
    if (!rows.hit[k] || image.flags[k] != 0) continue;
    if (std::abs(rows.point_x[k]) > half || std::abs(rows.point_y[k]) > half) continue;
    if (!(rows.irradiance_geometry[k] > 0)) continue;
    const double var = image.variance[k];
    const double rate = image.rate[k];
    if (!(var > 0) || !std::isfinite(var) || !std::isfinite(rate)) continue;
    bool clamped = false;
    const double fw = certificate.eval({rows.wi_x[k], rows.wi_y[k], rows.wi_z[k]},
                                       {rows.wo_x[k], rows.wo_y[k], rows.wo_z[k]}, &clamped);
    if (clamped) ++out.table_clamped_pixels;
    const double g = rows.relative_etendue[k] * fw * rows.irradiance_geometry[k];
    if (!(g > 0)) continue;
    const double rho2 = table->x()[k] * table->x()[k] + table->y()[k] * table->y()[k];
    raw.push_back({rate, var, g, rho2});
    ++used;
  }
  if (used == 0) {
    return make_error(ErrorCode::kInvalidArgument,
                      "white reference: frame {} (joints {}°, {}°, {}°, {}°): no usable "
                      "pixel on the standard's interior",
                      f, frames[f].joints.light_deg, frames[f].joints.detector_deg,
                      frames[f].joints.tilt_deg, frames[f].joints.azimuth_deg);
  }
  return {};
}

// The span of ρ over the data and the evaluation radius into out; the scale ρ²_scale of
// the basis in t = ρ²/ρ²_scale, which keeps the normal equations well scaled.
double radius_scale(const std::vector<Raw>& raw, double rho_eval, WhiteReference& out) {
  double rho2_min = raw.front().rho2, rho2_max = raw.front().rho2;
  for (const Raw& r : raw) {
    rho2_min = std::min(rho2_min, r.rho2);
    rho2_max = std::max(rho2_max, r.rho2);
  }
  out.rho_min = std::sqrt(rho2_min);
  out.rho_max = std::sqrt(rho2_max);
  out.rho_eval = rho_eval;
  return rho_eval > 0 ? rho_eval * rho_eval : std::max(rho2_max, 1e-12);
}

// The vignetting polynomial, when asked for: the first of cos4+v2+v4 and cos4+v2 whose factor
// at the evaluation radius (t_eval) is known to the tolerance replaces `chosen` (cos4
// alone); out.report says which was chosen and why.
void choose_flat_field(const std::vector<Observation>& obs, double t_eval,
                       const WhiteReferenceOptions& options, Fit& chosen, WhiteReference& out) {
  out.report = "cos4 alone: flat-field fit not requested";
  if (!options.fit_flat_field) return;
  out.report = fmt::format(
      "cos4 alone: the data (ρ {:.4f} … {:.4f}) do not determine a vignetting polynomial to "
      "{:g} at ρ = {:.4f}",
      out.rho_min, out.rho_max, options.flat_field_tolerance, out.rho_eval);
  for (const std::size_t terms : {std::size_t{3}, std::size_t{2}}) {
    const Fit f = fit_polynomial(obs, terms);
    if (!f.ok) continue;
    const double s = factor_sigma(f, t_eval);
    if (s <= options.flat_field_tolerance) {
      chosen = f;
      out.flat_field_sigma = s;
      out.report = fmt::format(
          "{} fitted: the factor at ρ = {:.4f} is known to {:.2g} (tolerance {:g}; data ρ "
          "{:.4f} … {:.4f})",
          terms == 3 ? "cos4+v2+v4" : "cos4+v2", out.rho_eval, s, options.flat_field_tolerance,
          out.rho_min, out.rho_max);
      break;
    }
  }
}

// C and the chosen fit's flat field, with their standard errors, into out.
void take_fit(const Fit& chosen, double scale, WhiteReference& out) {
  const double b0 = chosen.b[0];
  out.constant = b0;
  out.constant_sigma = std::sqrt(chosen.cov[0][0]);
  out.reduced_chi2 = chosen.reduced_chi2;
  if (chosen.terms < 2) return;
  out.flat_field_model = chosen.terms == 3 ? FlatFieldModel::kCos4V2V4 : FlatFieldModel::kCos4V2;
  // v2 = b1/(b0 s), v4 = b2/(b0 s²); the delta method for their standard errors.
  out.flat_field.v2 = chosen.b[1] / (b0 * scale);
  out.flat_field.v4 = chosen.b[2] / (b0 * scale * scale);
  const auto sigma_ratio = [&](std::size_t j, double s) {
    const std::array<double, 2> grad{-chosen.b[j] / (b0 * b0), 1.0 / b0};
    const double var = grad[0] * grad[0] * chosen.cov[0][0] +
                       2 * grad[0] * grad[1] * chosen.cov[0][j] +
                       grad[1] * grad[1] * chosen.cov[j][j];
    return std::sqrt(std::max(0.0, var)) / s;
  };
  out.v2_sigma = sigma_ratio(1, scale);
  if (chosen.terms == 3) out.v4_sigma = sigma_ratio(2, scale * scale);
}

}  // namespace

std::string_view to_string(FlatFieldModel model) {
  switch (model) {
    case FlatFieldModel::kCos4:
      return "cos4";
    case FlatFieldModel::kCos4V2:
      return "cos4+v2";
    case FlatFieldModel::kCos4V2V4:
      return "cos4+v2+v4";
  }
  return "?";
}

Result<CertifiedTable> CertifiedTable::from_samples(const brdf::SampleSet& samples) {
  if (!samples.has_brdf) {
    return make_error(ErrorCode::kInvalidArgument, "{}: a certified BRDF table needs a brdf column",
                      samples.origin);
  }
  if (samples.samples.empty()) {
    return make_error(ErrorCode::kInvalidArgument, "{}: the certified BRDF table has no rows",
                      samples.origin);
  }
  // Grid values are matched to 1e-6°.
  const auto key = [](double deg) { return std::llround(deg * 1e6); };
  std::map<std::tuple<long long, long long, long long>, std::pair<double, std::size_t>> nodes;
  std::map<long long, double> ti, to, dp;
  for (const brdf::Sample& s : samples.samples) {
    const double d = folded_dphi(s.phi_i_deg, s.phi_o_deg);
    const auto k = std::make_tuple(key(s.theta_i_deg), key(s.theta_o_deg), key(d));
    if (auto it = nodes.find(k); it != nodes.end()) {
      return make_error(ErrorCode::kInvalidArgument,
                        "{}: line {}: node θ_i = {}°, θ_o = {}°, Δφ = {}° repeats line {}",
                        samples.origin, s.line, s.theta_i_deg, s.theta_o_deg, d, it->second.second);
    }
    nodes[k] = {s.brdf, s.line};
    ti[key(s.theta_i_deg)] = s.theta_i_deg;
    to[key(s.theta_o_deg)] = s.theta_o_deg;
    dp[key(d)] = d;
  }
  CertifiedTable t;
  t.origin_ = samples.origin;
  for (const auto& [k, v] : ti)
    t.theta_i_.push_back(v);
  for (const auto& [k, v] : to)
    t.theta_o_.push_back(v);
  for (const auto& [k, v] : dp)
    t.dphi_.push_back(v);
  t.values_.reserve(t.theta_i_.size() * t.theta_o_.size() * t.dphi_.size());
  for (const double a : t.theta_i_) {
    for (const double b : t.theta_o_) {
      for (const double c : t.dphi_) {
        const auto it = nodes.find(std::make_tuple(key(a), key(b), key(c)));
        if (it == nodes.end()) {
          return make_error(ErrorCode::kInvalidArgument,
                            "{}: the certified BRDF table is not a full grid of θ_i × θ_o × Δφ "
                            "({} × {} × {} nodes): θ_i = {}°, θ_o = {}°, Δφ = {}° is missing",
                            samples.origin, t.theta_i_.size(), t.theta_o_.size(), t.dphi_.size(), a,
                            b, c);
        }
        t.values_.push_back(it->second.first);
      }
    }
  }
  return t;
}

Result<CertifiedTable> CertifiedTable::read(const std::string& path) {
  auto samples = brdf::read_sample_file(path);
  if (!samples) return make_error(std::move(samples).error());
  return from_samples(*samples);
}

double CertifiedTable::eval(const Vec3d& wi, const Vec3d& wo, bool* clamped) const {
  const kinematics::Direction in = kinematics::to_direction(wi);
  const kinematics::Direction out = kinematics::to_direction(wo);
  bool c = false;
  std::size_t i = 0, o = 0, p = 0;
  double ti = 0, to = 0, tp = 0;
  locate(theta_i_, in.theta_deg, i, ti, c);
  locate(theta_o_, out.theta_deg, o, to, c);
  locate(dphi_, folded_dphi(in.phi_deg, out.phi_deg), p, tp, c);
  if (clamped) *clamped = c;
  const std::size_t no = theta_o_.size(), np = dphi_.size();
  const auto at = [&](std::size_t a, std::size_t b, std::size_t d) {
    a = std::min(a, theta_i_.size() - 1);
    b = std::min(b, no - 1);
    d = std::min(d, np - 1);
    return values_[(a * no + b) * np + d];
  };
  double sum = 0;
  for (int da = 0; da < 2; ++da) {
    for (int db = 0; db < 2; ++db) {
      for (int dd = 0; dd < 2; ++dd) {
        const double w = (da ? ti : 1 - ti) * (db ? to : 1 - to) * (dd ? tp : 1 - tp);
        if (w != 0) sum += w * at(i + da, o + db, p + dd);
      }
    }
  }
  return sum;
}

Result<void> check_iso_date(std::string_view text) {
  const auto digits = [&](std::size_t at, std::size_t n, int& out) {
    out = 0;
    for (std::size_t k = at; k < at + n; ++k) {
      if (text[k] < '0' || text[k] > '9') return false;
      out = out * 10 + (text[k] - '0');
    }
    return true;
  };
  int year = 0, month = 0, day = 0;
  if (text.size() != 10 || text[4] != '-' || text[7] != '-' || !digits(0, 4, year) ||
      !digits(5, 2, month) || !digits(8, 2, day)) {
    return make_error(ErrorCode::kInvalidArgument, "\"{}\" is not a date YYYY-MM-DD", text);
  }
  const bool leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
  constexpr std::array<int, 12> kDays = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  if (month < 1 || month > 12 || day < 1 ||
      day > kDays[std::size_t(month - 1)] + (month == 2 && leap ? 1 : 0)) {
    return make_error(ErrorCode::kInvalidArgument, "\"{}\": no such day", text);
  }
  return {};
}

Result<void> WhiteCertificate::validate() const {
  const auto bad = [](std::string_view what, const auto& value, std::string_view bound) {
    return make_error(ErrorCode::kInvalidArgument, "white standard's certificate: {} = {}: {}",
                      what, value, bound);
  };
  if (!std::isfinite(reflectance_factor) || reflectance_factor <= 0 || reflectance_factor > 1.2)
    return bad("reflectance factor R(0°/45°)", reflectance_factor, "must be in (0, 1.2]");
  if (!std::isfinite(reflectance_factor_sigma) || reflectance_factor_sigma < 0 ||
      reflectance_factor_sigma > 0.5 * reflectance_factor) {
    return bad("reflectance_factor_sigma", reflectance_factor_sigma,
               fmt::format("must be in [0, {}] (half of R; a standard uncertainty, k = 1)",
                           0.5 * reflectance_factor));
  }
  if (!std::isfinite(table_relative_sigma) || table_relative_sigma < 0 ||
      table_relative_sigma > 0.5)
    return bad("table_relative_sigma", table_relative_sigma, "must be in [0, 0.5]");
  if (table_relative_sigma > 0 && !table)
    return bad("table_relative_sigma", table_relative_sigma, "given without a certified table");
  if (reflectance_factor_sigma > 0 && table)
    return bad("reflectance_factor_sigma", reflectance_factor_sigma,
               "given with a certified table (which replaces R: give table_relative_sigma)");
  if (serial.size() > 64 || std::any_of(serial.begin(), serial.end(), [](char c) {
        return static_cast<unsigned char>(c) < 0x20 || c == 0x7f;
      }))
    return bad("serial", fmt::format("\"{}\"", serial), "must be at most 64 printable characters");
  if (!certificate_date.empty()) {
    if (auto d = check_iso_date(certificate_date); !d)
      return make_error(ErrorCode::kInvalidArgument,
                        "white standard's certificate: certificate_date {}", d.error().message);
  }
  return {};
}

double WhiteCertificate::eval(const Vec3d& wi, const Vec3d& wo, bool* clamped) const {
  if (table) return table->eval(wi, wo, clamped);
  if (clamped) *clamped = false;
  return reflectance_factor / std::numbers::pi;
}

double WhiteCertificate::relative_sigma() const {
  return table ? table_relative_sigma : reflectance_factor_sigma / reflectance_factor;
}

std::string describe_certificate(double reflectance_factor, double reflectance_factor_sigma,
                                 std::string_view table_file, double table_relative_sigma,
                                 std::string_view serial, std::string_view certificate_date) {
  const double u = table_file.empty() ? reflectance_factor_sigma : table_relative_sigma;
  std::string s = !table_file.empty() ? fmt::format("certified table {}", table_file)
                                      : fmt::format("R(0°/45°) = {:.6g}", reflectance_factor);
  if (u == 0)
    s += ", uncertainty not stated";
  else if (table_file.empty())
    s += fmt::format(" ± {:.3g} (k = 1)", u);
  else
    s += fmt::format(" (± {:.3g} %, k = 1)", 100 * u);
  s += serial.empty() ? ", serial not stated" : fmt::format(", serial {}", serial);
  s += certificate_date.empty() ? ", certificate date not stated"
                                : fmt::format(", certificate of {}", certificate_date);
  return s;
}

std::string WhiteCertificate::table_name() const {
  if (!table) return {};
  if (!table_file.empty()) return table_file;
  return table->origin().empty() ? std::string("certified table") : table->origin();
}

std::string WhiteCertificate::describe() const {
  return describe_certificate(reflectance_factor, reflectance_factor_sigma, table_name(),
                              table_relative_sigma, serial, certificate_date);
}

Result<void> WhiteReferenceOptions::validate() const {
  if (!(standard_size_m > 0) || !std::isfinite(standard_size_m)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "white reference: standard_size_m = {} must be positive", standard_size_m);
  }
  if (!(edge_margin_m >= 0) || !(2 * edge_margin_m < standard_size_m)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "white reference: edge_margin_m = {} must be in [0, {}) (half the "
                      "standard_size_m)",
                      edge_margin_m, 0.5 * standard_size_m);
  }
  if (!(flat_field_tolerance > 0) || !std::isfinite(flat_field_tolerance)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "white reference: flat_field_tolerance = {} must be positive",
                      flat_field_tolerance);
  }
  if (!std::isfinite(flat_field_rho) || flat_field_rho > 1) {
    return make_error(ErrorCode::kInvalidArgument,
                      "white reference: flat_field_rho = {} must be at most 1 (negative: the "
                      "sensor's corner)",
                      flat_field_rho);
  }
  if (min_pixels < 1) {
    return make_error(ErrorCode::kInvalidArgument, "white reference: min_pixels must be >= 1");
  }
  return {};
}

Result<WhiteReference> measure_white_reference(std::span<const WhiteFrame> frames,
                                               const InstrumentGeometry& geometry,
                                               const WhiteCertificate& certificate,
                                               const WhiteReferenceOptions& options) {
  GONIO_TRY(options.validate());
  GONIO_TRY(certificate.validate());
  if (frames.empty()) {
    return make_error(ErrorCode::kInvalidArgument, "white reference: no frames of the standard");
  }
  const double half = 0.5 * options.standard_size_m - options.edge_margin_m;
  const double rho_eval =
      options.flat_field_rho >= 0 ? options.flat_field_rho : sensor_corner_rho(geometry.intrinsics);

  std::vector<Raw> raw;
  WhiteReference out;
  out.frames = frames.size();
  PixelRows rows;
  for (std::size_t f = 0; f < frames.size(); ++f)
    GONIO_TRY(frame_pixels(frames, f, geometry, certificate, half, rows, raw, out));
  out.pixels = raw.size();
  if (raw.size() < options.min_pixels) {
    return make_error(ErrorCode::kInvalidArgument,
                      "white reference: {} usable pixels on the standard, need at least {}",
                      raw.size(), options.min_pixels);
  }
  const double scale = radius_scale(raw, rho_eval, out);
  std::vector<Observation> obs;
  obs.reserve(raw.size());
  for (const Raw& r : raw)
    obs.push_back({r.rate, r.var, r.g, r.rho2 / scale});
  const double t_eval = rho_eval * rho_eval / scale;

  Fit chosen = fit_polynomial(obs, 1);
  if (!chosen.ok) {
    return make_error(ErrorCode::kInvalidArgument,
                      "white reference: the fitted instrument constant is {} (not "
                      "positive): is the lamp on and the standard mounted?",
                      chosen.b[0]);
  }
  choose_flat_field(obs, t_eval, options, chosen, out);
  take_fit(chosen, scale, out);
  return out;
}

}  // namespace gonio::calibration
