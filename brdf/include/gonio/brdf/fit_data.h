// The samples as the fitter uses them (FitData): unit directions in the sample frame, the
// measured values, their σ and weights, and nothing else; from a SampleSet, or read from a
// sample file straight into these arrays.
//
//   FitData d = *make_fit_data(*read_sample_file(path));  // the rows kept as well
//   FitData d = *read_fit_data(path);                     // the same arrays, no rows kept
//
// read_fit_data and parse_fit_data read and check the file exactly as read_sample_file and
// parse_samples do (the same rows accepted, the same errors with the same line numbers) and
// give the FitData that make_fit_data gives of what they read, bit for bit, without holding
// the rows as Samples in between: on a file of 1.46 million rows, those were 140 MB written
// once and read once, most of a fresh process's time in the kernel zeroing fresh pages. The
// channel and the extra columns are checked for their count only, and not kept.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "gonio/brdf/sample_file.h"
#include "gonio/common/error.h"
#include "gonio/common/vec3.h"

namespace gonio::brdf {

struct FitData {
  std::vector<Vec3<double>> wi, wo;
  std::vector<double> f;       // sr⁻¹
  std::vector<double> sigma;   // empty when not given
  std::vector<double> weight;  // empty: all 1
  // The systematic σ of each value (Sample::sigma_sys): one error common to every sample, a
  // scale error of the data, which the fit's total standard errors propagate (fitter.h).
  // Empty when not given.
  std::vector<double> sigma_sys;
  std::size_t size() const { return f.size(); }
};

// From a sample file's rows (which the reader has validated); the error names the origin.
Result<FitData> make_fit_data(const SampleSet& samples);

// A sample file read into a FitData; options.require_brdf is taken as true (a fit needs the
// values), the others as read_sample_file takes them.
Result<FitData> parse_fit_data(std::string_view text, std::string origin,
                               const SampleReadOptions& options = {});
Result<FitData> read_fit_data(const std::string& path, const SampleReadOptions& options = {});

}  // namespace gonio::brdf
