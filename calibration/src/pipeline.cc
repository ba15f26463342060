// The pixel pipeline: per-pixel f_r from the calibrated geometry and the instrument
// constant, accumulated into patches with their flags.
#include "gonio/calibration/pipeline.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>

#include "gonio/kinematics/direction.h"
#include "gonio/kinematics/rotation.h"
#include "linear_image_check.h"
#include "patch_curvature.h"

namespace gonio::calibration {
namespace {

constexpr std::pair<std::uint16_t, const char*> kFlagNames[] = {
    {kPatchSaturated, "saturated"},  {kPatchShadowed, "shadowed"},
    {kPatchOffSample, "off_sample"}, {kPatchGrazing, "grazing"},
    {kPatchTooFewPixels, "too_few"}, {kPatchDefect, "defect"},
    {kPatchNoSignal, "no_signal"},   {kPatchRelative, "relative"},
    {kPatchNegative, "negative"},    {kPatchUncorrected, "uncorrected"}};

// Sums of a set of pixels' image positions, for their mean and covariance.
struct PositionSum {
  int n = 0;
  double u = 0, v = 0, uu = 0, uv = 0, vv = 0;

  void add(double u_px, double v_px) {
    ++n;
    u += u_px;
    v += v_px;
    uu += u_px * u_px;
    uv += u_px * v_px;
    vv += v_px * v_px;
  }
  PatchMoments moments() const {
    PatchMoments m;
    if (n == 0) return m;
    m.u = u / n;
    m.v = v / n;
    m.suu = std::max(0.0, uu / n - m.u * m.u);
    m.suv = uv / n - m.u * m.v;
    m.svv = std::max(0.0, vv / n - m.v * m.v);
    return m;
  }
};

// Sums of a set of pixels' geometry, for their mean directions and positions.
struct GeometrySum {
  int n = 0;
  double wi[3] = {0, 0, 0}, wo[3] = {0, 0, 0};
  double px = 0, py = 0, u = 0, v = 0;

  void add(const PixelRows& rows, std::size_t k, double u_px, double v_px) {
    ++n;
    wi[0] += rows.wi_x[k];
    wi[1] += rows.wi_y[k];
    wi[2] += rows.wi_z[k];
    wo[0] += rows.wo_x[k];
    wo[1] += rows.wo_y[k];
    wo[2] += rows.wo_z[k];
    px += rows.point_x[k];
    py += rows.point_y[k];
    u += u_px;
    v += v_px;
  }
  // Mean directions (unnormalised: their sums), the point in mm and the image position.
  void into(PatchSample& s, Vec3d& sum_wi, Vec3d& sum_wo) const {
    sum_wi = {wi[0], wi[1], wi[2]};
    sum_wo = {wo[0], wo[1], wo[2]};
    s.x_mm = 1e3 * px / n;
    s.y_mm = 1e3 * py / n;
    s.u_px = u / n;
    s.v_px = v / n;
  }
};

// Sums over one bin's pixels.
struct Accumulator {
  double sum_f = 0, sum_var = 0;
  PositionSum used;       // the pixels averaged (their directions: the ray through their mean)
  GeometrySum on_sample;  // those that meet the sample (directions for a patch with none used)
  std::uint16_t flags = 0;
};

// What decides whether a pixel is used, and its f_r (pipeline.h).
struct PixelRules {
  double half = 0;         // the sample's half side, m
  double inner = 0;        // the same less the edge margin
  double cos_limit = 0;    // of the grazing limit
  double inv_c = 0;        // 1/C
  double rel_sigma_c = 0;  // σ_C/C
  double prnu2 = 0;        // prnu_rms²
};

PixelRules pixel_rules(const PipelineOptions& o, const PipelineCalibration& calibration) {
  PixelRules p;
  p.half = 0.5e-3 * o.sample_size_mm;
  p.inner = p.half - 1e-3 * o.edge_margin_mm;
  p.cos_limit = std::cos(o.grazing_limit_deg * std::numbers::pi / 180.0);
  p.inv_c = 1.0 / calibration.instrument_constant;
  p.rel_sigma_c = std::hypot(calibration.instrument_constant_sigma * p.inv_c,
                             calibration.certificate_relative_sigma);
  p.prnu2 = calibration.prnu_rms * calibration.prnu_rms;
  return p;
}

// Pixel k of `rows` into its bin's accumulator: the patch flag of the first rule that
// leaves it out, else its f_r = rate/(C g) and var(f_r) = var(rate)/(C g)² + (f_r prnu)².
void accumulate_pixel(const PixelRules& p, const PixelRows& rows, std::size_t k, double rate,
                      double var, std::uint8_t pixel_flags, double u_px, double v_px,
                      Accumulator& a) {
  const double px = rows.point_x[k], py = rows.point_y[k];
  if (!rows.hit[k] || std::abs(px) > p.half || std::abs(py) > p.half) {
    a.flags |= kPatchOffSample;
    return;
  }
  a.on_sample.add(rows, k, u_px, v_px);
  if (std::abs(px) > p.inner || std::abs(py) > p.inner) {
    a.flags |= kPatchOffSample;
    return;
  }
  const double irr = rows.irradiance_geometry[k];
  if (!(irr > 0)) {
    a.flags |= kPatchShadowed;
    return;
  }
  if (rows.wi_z[k] < p.cos_limit || rows.wo_z[k] < p.cos_limit) {
    a.flags |= kPatchGrazing;
    return;
  }
  if (pixel_flags & kPixelSaturated) {
    a.flags |= kPatchSaturated;
    return;
  }
  if (pixel_flags & kPixelDefect) {
    a.flags |= kPatchDefect;
    return;
  }
  if (pixel_flags & kPixelNoSignal) a.flags |= kPatchNoSignal;
  const double g = rows.relative_etendue[k] * irr;
  if (!(g > 0) || !std::isfinite(rate) || !std::isfinite(var)) {
    a.flags |= kPatchDefect;
    return;
  }
  const double inv_g = p.inv_c / g;
  const double f_px = rate * inv_g;
  a.sum_f += f_px;
  a.sum_var += var * inv_g * inv_g + p.prnu2 * f_px * f_px;
  a.used.add(u_px, v_px);
}

// One row of bins: the image's rows row0 … row0 + rows_here − 1, whose geometry is in
// `rows`, into one accumulator per bin.
void accumulate_bin_row(const PixelRules& p, const LinearImage& image, const PixelRows& rows,
                        int row0, int rows_here, int bin, std::vector<Accumulator>& acc) {
  const int width = image.roi.width;
  const std::size_t begin = std::size_t(row0) * std::size_t(width);
  const float* rate = image.rate.data() + begin;
  const float* var = image.variance.data() + begin;
  const std::uint8_t* pflags = image.flags.data() + begin;
  for (int r = 0; r < rows_here; ++r) {
    const double v_px = image.roi.y + row0 + r;
    for (int c = 0; c < width; ++c) {
      const std::size_t k = std::size_t(r) * std::size_t(width) + std::size_t(c);
      const double u_px = image.roi.x + c;
      accumulate_pixel(p, rows, k, double(rate[k]), double(var[k]), pflags[k], u_px, v_px,
                       acc[std::size_t(c / bin)]);
    }
  }
}

// A bin's place in the ROI's tiling and its centre in sensor pixels.
struct BinPlace {
  int col = 0, row = 0;
  double centre_u = 0, centre_v = 0;
};

// The ray through the patch's image position (u_px, v_px) into its directions and point; false
// where it misses the sample plane.
bool ray_geometry(const PoseGeometry& pose, PatchSample& s, Vec3d& wi, Vec3d& wo) {
  const PixelRay ray = pose.at(s.u_px, s.v_px);
  if (!ray.hit) return false;
  wi = ray.wi;
  wo = ray.wo;
  s.x_mm = 1e3 * ray.point.x;
  s.y_mm = 1e3 * ray.point.y;
  return true;
}

// The patch's directions (unnormalised) and position: those of the ray through the used
// pixels' mean position (where the curvature-corrected value belongs), else the means of
// the pixels on the sample (the used ones among them), else the bin's centre ray.
void patch_geometry(const Accumulator& a, const BinPlace& place, const PoseGeometry& pose,
                    PatchSample& s, Vec3d& wi, Vec3d& wo) {
  if (a.used.n > 0) {
    s.u_px = a.used.u / a.used.n;
    s.v_px = a.used.v / a.used.n;
    if (ray_geometry(pose, s, wi, wo)) return;
  }
  if (a.on_sample.n > 0) {
    const double u = s.u_px, v = s.v_px;
    a.on_sample.into(s, wi, wo);
    if (a.used.n > 0) {
      s.u_px = u;
      s.v_px = v;
    }
    return;
  }
  s.u_px = place.centre_u;
  s.v_px = place.centre_v;
  if (!ray_geometry(pose, s, wi, wo)) {
    // The ray misses the plane: the directions from the sample's centre.
    wi = pose.light_sample();
    wo = pose.camera_sample();
  }
}

// The patch of one bin: the plain mean of its pixels' f_r, σ = sqrt(Σ var)/n, its flags and
// directions (process() corrects the value for curvature, then sets sigma_sys and negative).
PatchSample patch_of(const Accumulator& a, const BinPlace& place, const PoseGeometry& pose,
                     int min_pixels, bool relative) {
  PatchSample s;
  s.bin_col = place.col;
  s.bin_row = place.row;
  s.pixels = a.used.n;
  s.flags = a.flags;
  if (relative) s.flags |= kPatchRelative;
  if (a.used.n < min_pixels) s.flags |= kPatchTooFewPixels;
  if (a.used.n > 0) {
    const double n = a.used.n;
    s.brdf = a.sum_f / n;
    s.sigma = std::sqrt(a.sum_var) / n;
  }
  Vec3d wi{}, wo{};
  patch_geometry(a, place, pose, s, wi, wo);
  const kinematics::Direction in = kinematics::to_direction(wi);
  const kinematics::Direction outd = kinematics::to_direction(wo);
  s.theta_i_deg = in.theta_deg;
  s.phi_i_deg = in.phi_deg;
  s.theta_o_deg = outd.theta_deg;
  s.phi_o_deg = outd.phi_deg;
  return s;
}

}  // namespace

std::string describe_patch_flags(std::uint16_t flags) {
  std::string out;
  for (const auto& [bit, name] : kFlagNames) {
    if (flags & bit) {
      if (!out.empty()) out += '|';
      out += name;
    }
  }
  return out.empty() ? "none" : out;
}

Result<void> PipelineOptions::validate() const {
  if (bin_px < 1 || bin_px > 1024) {
    return make_error(ErrorCode::kInvalidArgument, "pipeline: bin_px = {} must be in [1, 1024]",
                      bin_px);
  }
  if (!(grazing_limit_deg > 0 && grazing_limit_deg <= 90)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "pipeline: grazing_limit_deg = {} must be in (0, 90]", grazing_limit_deg);
  }
  if (!(sample_size_mm > 0) || !std::isfinite(sample_size_mm)) {
    return make_error(ErrorCode::kInvalidArgument, "pipeline: sample_size_mm = {} must be positive",
                      sample_size_mm);
  }
  if (!(edge_margin_mm >= 0) || !(2 * edge_margin_mm < sample_size_mm)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "pipeline: edge_margin_mm = {} must be in [0, {}) (half sample_size_mm)",
                      edge_margin_mm, 0.5 * sample_size_mm);
  }
  if (min_pixels < 1 || min_pixels > bin_px * bin_px) {
    return make_error(ErrorCode::kInvalidArgument,
                      "pipeline: min_pixels = {} must be in [1, {}] (bin_px²)", min_pixels,
                      bin_px * bin_px);
  }
  return {};
}

Result<void> PipelineCalibration::validate() const {
  GONIO_TRY(geometry.intrinsics.validate());
  for (std::size_t i = 0; i < kGantryParameterCount; ++i) {
    if (!std::isfinite(geometry.gantry[i])) {
      return make_error(ErrorCode::kInvalidArgument, "pipeline calibration: gantry {} = {}",
                        kGantryParameterNames[i], geometry.gantry[i]);
    }
  }
  if (!std::isfinite(flat_field.v2) || !std::isfinite(flat_field.v4)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "pipeline calibration: flat field v2 = {}, v4 = {} must be finite",
                      flat_field.v2, flat_field.v4);
  }
  if (!(instrument_constant > 0) || !std::isfinite(instrument_constant)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "pipeline calibration: instrument constant {} must be positive",
                      instrument_constant);
  }
  if (!(prnu_rms >= 0) || !(prnu_rms < 1)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "pipeline calibration: prnu_rms = {} must be in [0, 1)", prnu_rms);
  }
  if (!(instrument_constant_sigma >= 0) || !std::isfinite(instrument_constant_sigma)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "pipeline calibration: instrument constant σ {} must be >= 0",
                      instrument_constant_sigma);
  }
  if (!(certificate_relative_sigma >= 0) || !(certificate_relative_sigma <= 0.5)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "pipeline calibration: the certificate's relative σ {} must be in [0, 0.5]",
                      certificate_relative_sigma);
  }
  return {};
}

Result<Pipeline> Pipeline::create(const PipelineCalibration& calibration,
                                  const PipelineOptions& options) {
  GONIO_TRY(options.validate());
  GONIO_TRY(calibration.validate());
  return Pipeline(calibration, options);
}

Result<void> Pipeline::ensure_table(const Roi& roi) {
  if (!table_ || !(table_->roi() == roi)) {
    auto t = RayTable::create(calibration_.geometry.intrinsics, roi);
    if (!t) return make_error(std::move(t).error().with_context("pipeline: "));
    table_ = std::move(*t);
  }
  return {};
}

Result<std::vector<std::uint8_t>> Pipeline::sample_mask(const Roi& roi,
                                                        const Joints& joints) {
  GONIO_TRY(ensure_table(roi));
  const PoseGeometry pose(calibration_.geometry, calibration_.flat_field, joints);
  const double inner = 0.5e-3 * options_.sample_size_mm - 1e-3 * options_.edge_margin_mm;
  const double cos_limit = std::cos(options_.grazing_limit_deg * std::numbers::pi / 180.0);
  std::vector<std::uint8_t> mask(table_->size(), 0);
  const std::size_t width = std::size_t(roi.width);
  for (std::size_t begin = 0; begin < mask.size(); begin += width) {
    pose.compute(*table_, begin, width, rows_);
    for (std::size_t k = 0; k < width; ++k) {
      mask[begin + k] = rows_.hit[k] && std::abs(rows_.point_x[k]) <= inner &&
                        std::abs(rows_.point_y[k]) <= inner && rows_.irradiance_geometry[k] > 0 &&
                        rows_.wi_z[k] >= cos_limit && rows_.wo_z[k] >= cos_limit;
    }
  }
  return mask;
}

Result<std::vector<PatchSample>> Pipeline::process(const LinearImage& image, const Joints& joints) {
  GONIO_TRY(check_linear_image(image, "pipeline"));
  GONIO_TRY(ensure_table(image.roi));
  const RayTable& table = *table_;
  const PoseGeometry pose(calibration_.geometry, calibration_.flat_field, joints);
  const PixelRules rules = pixel_rules(options_, calibration_);
  const int width = image.roi.width, height = image.roi.height;
  const int bin = options_.bin_px;
  const int bins_x = (width + bin - 1) / bin;
  const int bins_y = (height + bin - 1) / bin;

  std::vector<PatchSample> out;
  std::vector<PatchMoments> moments;
  PatchGrid grid{bins_x, bins_y, std::vector<int>(std::size_t(bins_x) * std::size_t(bins_y), -1)};
  std::vector<Accumulator> acc;
  for (int by = 0; by < bins_y; ++by) {
    const int row0 = by * bin;
    const int rows_here = std::min(bin, height - row0);
    pose.compute(table, std::size_t(row0) * std::size_t(width),
                 std::size_t(rows_here) * std::size_t(width), rows_);
    acc.assign(std::size_t(bins_x), Accumulator{});
    accumulate_bin_row(rules, image, rows_, row0, rows_here, bin, acc);
    for (int bx = 0; bx < bins_x; ++bx) {
      const Accumulator& a = acc[std::size_t(bx)];
      if (a.on_sample.n == 0 && !options_.keep_off_sample_bins) continue;
      const BinPlace place{bx, by,
                           image.roi.x + bx * bin + 0.5 * (std::min(bin, width - bx * bin) - 1),
                           image.roi.y + row0 + 0.5 * (rows_here - 1)};
      grid.index[std::size_t(by) * std::size_t(bins_x) + std::size_t(bx)] = int(out.size());
      out.push_back(patch_of(a, place, pose, options_.min_pixels, calibration_.relative));
      moments.push_back(a.used.moments());
    }
  }
  correct_curvature(out, moments, grid, bin, options_.min_pixels);
  for (PatchSample& s : out) {
    s.sigma_sys = std::abs(s.brdf) * rules.rel_sigma_c;
    if (s.pixels > 0 && s.brdf < 0) s.flags |= kPatchNegative;
  }
  return out;
}

Result<std::vector<PatchSample>> process(const LinearImage& image, const Joints& joints,
                                         const PipelineCalibration& calibration,
                                         const PipelineOptions& options) {
  auto pipeline = Pipeline::create(calibration, options);
  if (!pipeline) return make_error(std::move(pipeline).error());
  return pipeline->process(image, joints);
}

brdf::SampleSet to_sample_set(std::span<const PatchSample> patches, std::string origin,
                              SampleFileLeftOut* left_out) {
  brdf::SampleSet set = brdf::measured_sample_set(std::move(origin));
  SampleFileLeftOut left;
  for (const PatchSample& p : patches) {
    if (p.pixels == 0) {
      ++left.no_pixels;
      continue;
    }
    if (!(p.theta_i_deg <= 90) || !(p.theta_o_deg <= 90)) {
      ++left.beyond_horizon;
      continue;
    }
    brdf::MeasuredSample m = p;
    m.brdf = std::max(0.0, p.brdf);
    brdf::append_measured(set, m);
  }
  if (left_out) *left_out = left;
  return set;
}

}  // namespace gonio::calibration
