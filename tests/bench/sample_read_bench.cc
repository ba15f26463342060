// gonio-bench-samples: wall time of reading a sample file (read_sample_file, from the path to
// the SampleSet) and of converting it for the fitter (make_fit_data), on a synthetic file of
// --rows rows with the columns theta_i,phi_i,theta_o,phi_o,brdf,sigma written as gonio writes
// them (17 significant digits). A figure, not a test: nothing passes or fails.
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>

#include "gonio/brdf/fitter.h"
#include "gonio/brdf/sample_file.h"
#include "machine_info.h"
#include "sample_stats.h"

namespace {

using Clock = std::chrono::steady_clock;

// Random directions over the hemisphere and values of a plausible size, so that the numbers
// have all their digits (round grid values would parse faster than measured data).
gonio::brdf::SampleSet synthetic_set(std::size_t rows) {
  gonio::brdf::SampleSet set;
  set.has_brdf = set.has_sigma = true;
  std::mt19937_64 rng(20261224);
  std::uniform_real_distribution<double> theta(0, 89.9), phi(-180, 180), f(1e-3, 5);
  set.samples.resize(rows);
  for (auto& s : set.samples) {
    s.theta_i_deg = theta(rng);
    s.phi_i_deg = phi(rng);
    s.theta_o_deg = theta(rng);
    s.phi_o_deg = phi(rng);
    s.brdf = f(rng);
    s.sigma = 0.01 * s.brdf;
  }
  return set;
}

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  std::size_t rows = 200000;
  int repeats = 21;
  std::string dir = (std::filesystem::temp_directory_path() / "gonio-bench-samples").string();
  CLI::App app{"gonio-bench-samples: wall time of read_sample_file and make_fit_data"};
  app.add_option("--rows", rows, "rows in the file")->capture_default_str();
  app.add_option("--repeats", repeats, "reads timed")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--dir", dir, "where the file is written (removed afterwards)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  std::filesystem::create_directories(dir);
  const std::string path = (std::filesystem::path(dir) / "samples.csv").string();
  if (auto w = gonio::brdf::write_sample_file(path, synthetic_set(rows)); !w) {
    std::fprintf(stderr, "gonio-bench-samples: %s\n", w.error().message.c_str());
    return 1;
  }
  // The default read (one thread per core) and one on a single thread, in turns.
  gonio::bench::Samples read_ms, serial_ms, fit_data_ms;
  gonio::brdf::SampleReadOptions serial;
  serial.threads = 1;
  for (int r = 0; r < repeats; ++r) {
    auto t0 = Clock::now();
    auto set = gonio::brdf::read_sample_file(path);
    read_ms.add(ms_since(t0));
    if (!set || set->size() != rows) {
      std::fprintf(stderr, "gonio-bench-samples: %s\n",
                   set ? "wrong row count" : set.error().message.c_str());
      return 1;
    }
    t0 = Clock::now();
    auto data = gonio::brdf::make_fit_data(*set);
    fit_data_ms.add(ms_since(t0));
    if (!data) return 1;
    t0 = Clock::now();
    auto one = gonio::brdf::read_sample_file(path, serial);
    serial_ms.add(ms_since(t0));
    if (!one || one->size() != rows) return 1;
  }
  const auto bytes = std::filesystem::file_size(path);
  std::filesystem::remove(path);
  fmt::print("machine: {}\nload average: {}\n", gonio::bench::machine_description(),
             gonio::bench::load_average());
  fmt::print("file: {} rows, {:.1f} MB, {} reads (page cache warm after the first)\n", rows,
             static_cast<double>(bytes) / 1e6, repeats);
  fmt::print("| step | min ms | median ms | max ms |\n| --- | ---: | ---: | ---: |\n");
  fmt::print("| read_sample_file | {:.1f} | {:.1f} | {:.1f} |\n", read_ms.min(), read_ms.median(),
             read_ms.max());
  fmt::print("| read_sample_file, threads = 1 | {:.1f} | {:.1f} | {:.1f} |\n", serial_ms.min(),
             serial_ms.median(), serial_ms.max());
  fmt::print("| make_fit_data | {:.1f} | {:.1f} | {:.1f} |\n", fit_data_ms.min(),
             fit_data_ms.median(), fit_data_ms.max());
  return 0;
}
