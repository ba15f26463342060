// libFuzzer target for sample files (docs/reference.md §5.1, brdf/sample_file.h): the input is
// read as a sample file, with and without the brdf column required, and by parse_fit_data.
// Beyond never crashing or hanging, it checks the readers' promises: parse_fit_data accepts
// exactly what parse_samples accepts with the brdf column required, with the same message on
// refusal and the same doubles as make_fit_data on success; and a set that was read writes
// (format_samples) and reads back to the same values bit for bit. A broken promise aborts.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string_view>
#include <utility>
#include <vector>

#include "gonio/brdf/fit_data.h"
#include "gonio/brdf/sample_file.h"

namespace {

using gonio::brdf::FitData;
using gonio::brdf::Sample;
using gonio::brdf::SampleSet;

[[noreturn]] void broken(const char* what) {
  std::fprintf(stderr, "sample_file_fuzz: %s\n", what);
  std::abort();
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool same_values(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k)
    if (!same_bits(a[k], b[k])) return false;
  return true;
}

bool same_data(const FitData& a, const FitData& b) {
  if (a.size() != b.size() || a.wi.size() != b.wi.size() || a.wo.size() != b.wo.size())
    return false;
  for (std::size_t k = 0; k < a.wi.size(); ++k) {
    for (const auto& [p, q] : {std::pair{&a.wi[k], &b.wi[k]}, std::pair{&a.wo[k], &b.wo[k]}})
      if (!same_bits(p->x, q->x) || !same_bits(p->y, q->y) || !same_bits(p->z, q->z))
        return false;
  }
  return same_values(a.f, b.f) && same_values(a.sigma, b.sigma) &&
         same_values(a.weight, b.weight) && same_values(a.sigma_sys, b.sigma_sys);
}

bool same_samples(const SampleSet& a, const SampleSet& b) {
  if (a.size() != b.size() || a.has_brdf != b.has_brdf || a.has_sigma != b.has_sigma ||
      a.has_weight != b.has_weight || a.has_channel != b.has_channel ||
      a.has_sigma_sys != b.has_sigma_sys || a.extra_columns != b.extra_columns ||
      a.extra_values != b.extra_values)
    return false;
  for (std::size_t k = 0; k < a.size(); ++k) {
    const Sample &s = a.samples[k], &t = b.samples[k];
    for (const auto& [x, y] :
         {std::pair{s.theta_i_deg, t.theta_i_deg}, std::pair{s.phi_i_deg, t.phi_i_deg},
          std::pair{s.theta_o_deg, t.theta_o_deg}, std::pair{s.phi_o_deg, t.phi_o_deg},
          std::pair{s.brdf, t.brdf}, std::pair{s.sigma, t.sigma}, std::pair{s.weight, t.weight},
          std::pair{s.sigma_sys, t.sigma_sys}})
      if (!same_bits(x, y)) return false;
    if (s.channel != t.channel) return false;
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  gonio::brdf::SampleReadOptions one_thread;
  one_thread.threads = 1;
  auto samples = gonio::brdf::parse_samples(text, "fuzz.csv", one_thread);
  auto fit = gonio::brdf::parse_fit_data(text, "fuzz.csv", one_thread);
  if (bool(samples) != bool(fit)) broken("parse_fit_data and parse_samples disagree");
  if (!samples) {
    if (samples.error().message != fit.error().message)
      broken("parse_fit_data and parse_samples refuse with different messages");
  } else {
    auto made = gonio::brdf::make_fit_data(*samples);
    if (!made || !same_data(*made, *fit)) broken("parse_fit_data differs from make_fit_data");
    auto back = gonio::brdf::parse_samples(gonio::brdf::format_samples(*samples), "fuzz.csv",
                                           one_thread);
    if (!back || !same_samples(*samples, *back)) broken("a written set does not read back");
  }
  gonio::brdf::SampleReadOptions directions = one_thread;
  directions.require_brdf = false;
  (void)gonio::brdf::parse_samples(text, "fuzz.csv", directions);
  return 0;
}
