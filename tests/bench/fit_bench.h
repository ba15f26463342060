// gonio-bench-fit: fit time against held-out error, gonio's Ceres fitter against a scipy
// least_squares baseline on the identical data (fit_bench.cc; bench/README.md says how to
// read it). Both fits run as their own processes, timed from outside by wall clock, so
// "whole process" means the same for both: start-up, reading the data file, the automatic
// start, the fit (and, for gonio, its covariance) and writing the result.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "gonio/brdf/fitter.h"

namespace gonio::bench {

struct FitBenchConfig {
  std::vector<std::size_t> sizes = {1000, 10000, 100000, 1460000};
  bool quick = false;                       // a few seconds: two small sizes, one material
  std::string out_dir = "fit-bench";        // data files (removed after use) and the tables
  std::string self;                         // this program, to run its --fit-one child
  std::string gonio_fit;                    // the product program, for the sample-file rows
  std::string python = "/usr/bin/python3";  // Debian's, with python3-scipy
  std::string scipy_script;                 // bench/scipy_fit_baseline.py
  bool scipy = true;
  bool hard = true;               // the success-rate table over hard materials
  std::size_t hard_size = 10000;  // samples per hard material
  std::size_t held_out = 20000;   // held-out directions per material
  bool keep_data = false;
  // Only the materials (main and hard) whose label or model contains one of these; empty:
  // all. E.g. {"blinn"} runs glossy-blinn-phong and the two Blinn-Phong hard materials.
  std::vector<std::string> materials;
  bool all_settings = true;  // false: only gonio's defaults at every size (no variants)
  bool binary = true;        // the binary-file rows (the fit alone, the --fit-one child)
  bool csv = true;           // the sample-file rows: gonio-fit and scipy each read the CSV
  // Each sample-file row runs gonio-fit and the script this many times, in turn, and keeps each
  // one's fastest run: on this project's virtual machines the same process's wall time moved by
  // up to 40 % from one run to the next, more than the differences the goal is about.
  int csv_runs = 3;
  // `gonio-fit --model auto` on a sample file of auto_size samples of each of these materials
  // (by label); empty: no such table.
  std::vector<std::string> auto_materials = {"plastic-ggx-schlick", "brushed-ggx-aniso"};
  std::size_t auto_size = 100000;
};

// Runs the benchmark, prints the tables on stdout (progress on stderr) and writes them to
// out_dir/fit-bench.md; 0 on success.
int run(const FitBenchConfig& config);

// The child: fits `model` to the fit rows of a data file with the given options and writes
// "key value" lines (params, termination, iterations, t_read, t_fit, t_total) to `result`.
struct FitOneConfig {
  std::string data;
  std::string model;
  std::string result;
  brdf::FitOptions options;
};
int fit_one(const FitOneConfig& config);

}  // namespace gonio::bench
