#include "fit_bench_data.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <numbers>
#include <random>
#include <tuple>
#include <utility>

#include "gonio/brdf/sample_file.h"

namespace gonio::bench {
namespace {

constexpr char kMagic[8] = {'G', 'O', 'N', 'I', 'O', 'F', 'B', '1'};
constexpr double kEpsilon = 1e-3;  // sr⁻¹, as FitOptions::epsilon

Vec3<double> uniform_direction(std::mt19937_64& rng, double cos_max) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  // Uniform in solid angle: z uniform in [cos θ_max, 1].
  const double z = 1.0 - u(rng) * (1.0 - cos_max);
  const double s = std::sqrt(std::max(0.0, 1.0 - z * z));
  const double phi = 2 * std::numbers::pi * u(rng);
  return {s * std::cos(phi), s * std::sin(phi), z};
}

// The mirror direction of wi turned by δ about a random axis perpendicular to it.
Vec3<double> near_mirror(std::mt19937_64& rng, const Vec3<double>& wi) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Vec3<double> r{-wi.x, -wi.y, wi.z};
  const double lo = std::log(0.05), hi = std::log(20.0);
  const double delta = std::exp(lo + (hi - lo) * u(rng)) * std::numbers::pi / 180.0;
  const double psi = 2 * std::numbers::pi * u(rng);
  // An orthonormal pair e1, e2 perpendicular to r.
  const Vec3<double> a = std::abs(r.z) < 0.9 ? Vec3<double>{0, 0, 1} : Vec3<double>{1, 0, 0};
  Vec3<double> e1{a.y * r.z - a.z * r.y, a.z * r.x - a.x * r.z, a.x * r.y - a.y * r.x};
  const double l1 = std::sqrt(gonio::dot(e1, e1));
  e1 = (1.0 / l1) * e1;
  const Vec3<double> e2{r.y * e1.z - r.z * e1.y, r.z * e1.x - r.x * e1.z, r.x * e1.y - r.y * e1.x};
  const double c = std::cos(delta), s = std::sin(delta);
  return c * r + (s * std::cos(psi)) * e1 + (s * std::sin(psi)) * e2;
}

brdf::FitData draw(const brdf::Model& model, const Material& m, std::size_t n, std::uint64_t seed,
                   bool noisy) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double cos_max = std::cos(m.theta_max_deg * std::numbers::pi / 180.0);
  brdf::FitData d;
  d.wi.reserve(n);
  d.wo.reserve(n);
  d.f.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    Vec3<double> wi = uniform_direction(rng, cos_max);
    Vec3<double> wo;
    if (k % 2 == 0) {
      wo = uniform_direction(rng, cos_max);
    } else {
      do {
        wi = uniform_direction(rng, cos_max);
        wo = near_mirror(rng, wi);
      } while (!(wo.z > cos_max));
    }
    double f = model.eval(m.truth.data(), wi, wo);
    if (noisy) f *= std::exp(m.noise * gauss(rng));
    d.wi.push_back(wi);
    d.wo.push_back(wo);
    d.f.push_back(f);
  }
  return d;
}

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

void append_rows(const brdf::FitData& d, std::vector<double>* out) {
  for (std::size_t i = 0; i < d.size(); ++i) {
    const std::array<double, 7> row = {d.wi[i].x, d.wi[i].y, d.wi[i].z, d.wo[i].x,
                                       d.wo[i].y, d.wo[i].z, d.f[i]};
    out->insert(out->end(), row.begin(), row.end());
  }
}

// n rows from f into a FitData, through a small buffer (no copy of the whole file in memory:
// at 1.46e6 rows that copy alone is 82 MB of page faults).
bool read_rows(std::FILE* f, std::size_t n, brdf::FitData* d) {
  d->wi.resize(n);
  d->wo.resize(n);
  d->f.resize(n);
  constexpr std::size_t kChunk = 4096;
  std::vector<double> rows(7 * kChunk);
  for (std::size_t at = 0; at < n; at += kChunk) {
    const std::size_t m = std::min(kChunk, n - at);
    if (std::fread(rows.data(), sizeof(double), 7 * m, f) != 7 * m) return false;
    for (std::size_t k = 0; k < m; ++k) {
      const double* r = rows.data() + 7 * k;
      d->wi[at + k] = {r[0], r[1], r[2]};
      d->wo[at + k] = {r[3], r[4], r[5]};
      d->f[at + k] = r[6];
    }
  }
  return true;
}

// θ and φ of a unit vector in degrees, φ in (−180°, 180°].
std::pair<double, double> angles_deg(const Vec3<double>& w) {
  constexpr double kDeg = 180.0 / std::numbers::pi;
  return {kDeg * std::atan2(std::hypot(w.x, w.y), w.z), kDeg * std::atan2(w.y, w.x)};
}

}  // namespace

SampleSetPair make_samples(const brdf::Model& model, const Material& material, std::size_t n_fit,
                           std::size_t n_held) {
  SampleSetPair out;
  out.fit = draw(model, material, n_fit, material.seed, true);
  out.held_out = draw(model, material, n_held, material.seed ^ 0x9e3779b97f4a7c15ULL, false);
  return out;
}

// The file is written and read on the same (little-endian x86-64) machine; the format says
// little-endian so that numpy's "<f8" reads it anywhere.
Result<void> write_data_file(const std::string& path, const SampleSetPair& data) {
  File f(std::fopen(path.c_str(), "wb"));
  if (!f) return make_error(ErrorCode::kIo, "{}: cannot create: {}", path, std::strerror(errno));
  const std::uint64_t counts[2] = {data.fit.size(), data.held_out.size()};
  std::vector<double> rows;
  rows.reserve(7 * (counts[0] + counts[1]));
  append_rows(data.fit, &rows);
  append_rows(data.held_out, &rows);
  if (std::fwrite(kMagic, 1, 8, f.get()) != 8 || std::fwrite(counts, 8, 2, f.get()) != 2 ||
      std::fwrite(rows.data(), sizeof(double), rows.size(), f.get()) != rows.size() ||
      std::fflush(f.get()) != 0)
    return make_error(ErrorCode::kIo, "{}: write failed: {}", path, std::strerror(errno));
  return {};
}

Result<void> write_sample_csv(const std::string& path, const brdf::FitData& fit) {
  brdf::SampleSet set;
  set.origin = path;
  set.has_brdf = true;
  set.samples.resize(fit.size());
  for (std::size_t i = 0; i < fit.size(); ++i) {
    brdf::Sample& s = set.samples[i];
    std::tie(s.theta_i_deg, s.phi_i_deg) = angles_deg(fit.wi[i]);
    std::tie(s.theta_o_deg, s.phi_o_deg) = angles_deg(fit.wo[i]);
    s.brdf = fit.f[i];
  }
  return brdf::write_sample_file(path, set);
}

Result<SampleSetPair> read_data_file(const std::string& path, bool with_held_out) {
  File f(std::fopen(path.c_str(), "rb"));
  if (!f) return make_error(ErrorCode::kIo, "{}: cannot open: {}", path, std::strerror(errno));
  char magic[8];
  std::uint64_t counts[2];
  if (std::fread(magic, 1, 8, f.get()) != 8 || std::memcmp(magic, kMagic, 8) != 0)
    return make_error(ErrorCode::kInvalidArgument, "{}: not a gonio-bench-fit data file (magic)",
                      path);
  if (std::fread(counts, 8, 2, f.get()) != 2 || counts[0] > (1ULL << 32) ||
      counts[1] > (1ULL << 32))
    return make_error(ErrorCode::kInvalidArgument, "{}: bad sample counts in the header", path);
  const std::size_t n = counts[0] + (with_held_out ? counts[1] : 0);
  SampleSetPair out;
  if (!read_rows(f.get(), counts[0], &out.fit) ||
      (with_held_out && !read_rows(f.get(), counts[1], &out.held_out)))
    return make_error(ErrorCode::kInvalidArgument, "{}: truncated: {} rows expected", path, n);
  return out;
}

HeldOutError held_out_error(const brdf::Model& model, const std::vector<double>& params,
                            const brdf::FitData& held_out) {
  HeldOutError e;
  double sl = 0, sr = 0;
  for (std::size_t i = 0; i < held_out.size(); ++i) {
    const double m = model.eval(params.data(), held_out.wi[i], held_out.wo[i]);
    const double t = held_out.f[i];
    const double l = std::log(kEpsilon + std::max(m, 0.0)) - std::log(kEpsilon + t);
    const double r = std::abs(m - t) / (kEpsilon + t);
    sl += l * l;
    sr += r * r;
    e.rel_max = std::max(e.rel_max, std::isfinite(r) ? r : HUGE_VAL);
  }
  const double n = static_cast<double>(std::max<std::size_t>(1, held_out.size()));
  e.log_rmse = std::isfinite(sl) ? std::sqrt(sl / n) : HUGE_VAL;
  e.rel_rms = std::isfinite(sr) ? std::sqrt(sr / n) : HUGE_VAL;
  return e;
}

double one_pass_seconds(const brdf::Model& model, const std::vector<double>& params,
                        const brdf::FitData& data, int repeats) {
  double best = HUGE_VAL;
  volatile double sink = 0;
  for (int k = 0; k < repeats; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    double s = 0;
    for (std::size_t i = 0; i < data.size(); ++i)
      s += model.eval(params.data(), data.wi[i], data.wo[i]);
    const auto t1 = std::chrono::steady_clock::now();
    sink = sink + s;
    best = std::min(best, std::chrono::duration<double>(t1 - t0).count());
  }
  return best;
}

}  // namespace gonio::bench
