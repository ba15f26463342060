// BRDF sample files (docs/reference.md §5.1 and §5.2): CSV, UTF-8, `#` starts a comment line,
// a first comment line `# gonio samples format_version=1` (accepted when absent), a header row.
//
// Columns, in any order: theta_i, phi_i, theta_o, phi_o in degrees (always); brdf in sr⁻¹
// (required for fitting, absent or ignored in a file of directions for --eval); optional
// sigma (one standard deviation of brdf), channel (text), weight. Unknown columns are
// carried along, so a file read and written again keeps them.
//
// Nothing is dropped silently: a row with a NaN, an Inf, a negative BRDF, sigma or weight,
// or an angle out of range makes the whole read fail, and the error lists the offending
// rows by their line number in the file and the column, e.g.
//   samples.csv: 2 bad rows: line 7: theta_i = 95: must be in [0, 90]; line 12: brdf =
//   nan: not a finite number
// Fields may be quoted ("..." with "" for a quote), as spreadsheets write them.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "gonio/common/error.h"

namespace gonio::brdf {

struct Sample {
  double theta_i_deg = 0;
  double phi_i_deg = 0;
  double theta_o_deg = 0;
  double phi_o_deg = 0;
  double brdf = 0;    // sr⁻¹; 0 in a file without a brdf column
  double sigma = 0;   // 0 when the file has no sigma column
  double weight = 1;  // 1 when the file has no weight column
  std::string channel;
  std::size_t line = 0;  // where it was in the file, for messages
  // The systematic standard deviation common to the run (the radiometric scale's: a fully
  // correlated error of every brdf, docs/pipeline.md), from an extra column `sigma_sys`
  // (gonio's pipeline writes it), read as a number ≥ 0; 0 without one.
  double sigma_sys = 0;
};

struct SampleSet {
  std::string origin;  // file name or a label, for messages
  std::vector<Sample> samples;
  bool has_brdf = false;
  bool has_sigma = false;
  bool has_weight = false;
  bool has_channel = false;
  bool has_sigma_sys = false;  // an extra column sigma_sys, also read into Sample::sigma_sys
  // Columns the format does not know, kept in file order with their values per sample.
  std::vector<std::string> extra_columns;
  // [sample][extra column]; empty when there are no extra columns.
  std::vector<std::vector<std::string>> extra_values;

  std::size_t size() const { return samples.size(); }
};

struct SampleReadOptions {
  bool require_brdf = true;  // false for a file of directions (gonio-fit --eval)
  // A row whose angle pair lies beyond this polar angle is refused (the measurement
  // cannot have come from there); 90° is the horizon.
  double max_theta_deg = 90.0;
  std::size_t max_listed_errors = 20;  // the message lists this many rows, then counts
  // The data rows are read in chunks on this many threads (0: one per core), each chunk at
  // least min_chunk_bytes long, so that a small file is read on one: the rows, their line
  // numbers and the messages are the same as a read on one thread.
  int threads = 0;
  std::size_t min_chunk_bytes = 1 << 20;
  // Map a regular file instead of reading it into memory: on a file of a million rows, half
  // of a fresh process's read time was the kernel zeroing the buffer's pages. But a file cut
  // short by another program while it is mapped ends the process (SIGBUS), so only a program
  // that reads a file once and is done (gonio-fit) asks for it; the daemon never does.
  bool map_file = false;
};

Result<SampleSet> parse_samples(std::string_view text, std::string origin,
                                const SampleReadOptions& options = {});
Result<SampleSet> read_sample_file(const std::string& path,
                                   const SampleReadOptions& options = {});

// Writes the format_version line, the header (the standard columns that the set has, then
// its extra columns) and one row per sample, with 17 significant digits, so that reading
// it back gives the same doubles.
std::string format_samples(const SampleSet& set);
Result<void> write_sample_file(const std::string& path, const SampleSet& set);

}  // namespace gonio::brdf
