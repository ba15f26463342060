// gonio-bench-fit's synthetic data: materials of known truth, directions as a real sweep
// takes them, the file that gonio's fit and the scipy baseline both read, and the held-out
// error against the true BRDF.
//
// Directions: half of the pairs uniform in solid angle over both hemispheres (θ up to
// theta_max_deg), half concentrated at the specular peak, as a sweep that knows where the
// mirror direction is but not the lobe's width: ω_i uniform, ω_o the mirror direction of ω_i
// turned by an angle δ log-uniform in [0.05°, 20°] about a uniformly random axis (pairs that
// fall beyond theta_max_deg are drawn again). Measurements: the true BRDF times
// exp(noise · N(0, 1)), a multiplicative (log-normal) noise, by default 1 %. Held-out
// directions are drawn the same way from another seed and carry the true, noise-free BRDF.
//
// The data file (read by bench/scipy_fit_baseline.py as well): the 8 bytes "GONIOFB1",
// n_fit and n_held as little-endian uint64, then n_fit + n_held rows of 7 little-endian
// float64: ω_i (x, y, z), ω_o (x, y, z), f in sr⁻¹.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "gonio/brdf/fitter.h"
#include "gonio/brdf/model.h"
#include "gonio/common/error.h"

namespace gonio::bench {

struct Material {
  std::string label;          // e.g. "plastic-ggx"
  std::string model;          // a gonio model name, "lambert+ggx"
  std::vector<double> truth;  // the model's parameters
  double theta_max_deg = 85.0;
  double noise = 0.01;  // σ of the log-normal factor
  std::uint64_t seed = 1;
};

struct SampleSetPair {
  brdf::FitData fit;       // measured (noisy) values
  brdf::FitData held_out;  // true values at other directions
};

// n_fit fit samples and n_held held-out ones of the material (deterministic in its seed).
SampleSetPair make_samples(const brdf::Model& model, const Material& material, std::size_t n_fit,
                           std::size_t n_held);

Result<void> write_data_file(const std::string& path, const SampleSetPair& data);
// The fit rows as a gonio sample file (docs/reference.md §5.1 and §5.2), written by gonio's
// own writer (17 significant digits): theta_i, phi_i, theta_o, phi_o in degrees and brdf, the
// file a lab would have from a sweep, for gonio-fit and the scipy script's --csv mode.
Result<void> write_sample_csv(const std::string& path, const brdf::FitData& fit);
// The fit rows, or also the held-out ones; the error names the file and what is wrong.
Result<SampleSetPair> read_data_file(const std::string& path, bool with_held_out);

// Error of a fitted model against the true BRDF on the held-out directions:
//   log_rmse  sqrt(mean((log(ε + m) − log(ε + t))²)),  ε = 1e-3 sr⁻¹ (the fit's)
//   rel_rms   sqrt(mean(((m − t) / (ε + t))²)),  rel_max  max |m − t| / (ε + t)
struct HeldOutError {
  double log_rmse = 0;
  double rel_rms = 0;
  double rel_max = 0;
};
HeldOutError held_out_error(const brdf::Model& model, const std::vector<double>& params,
                            const brdf::FitData& held_out);

// Seconds for one pass of the model in double over all samples (the machine's floor for a
// residual evaluation), the best of `repeats`, on one thread.
double one_pass_seconds(const brdf::Model& model, const std::vector<double>& params,
                        const brdf::FitData& data, int repeats);

}  // namespace gonio::bench
