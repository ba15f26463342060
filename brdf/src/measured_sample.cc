#include "gonio/brdf/measured_sample.h"

#include <fmt/format.h>

#include <cmath>

namespace gonio::brdf {

bool MeasuredSample::finite() const {
  for (const double v : {theta_i_deg, phi_i_deg, theta_o_deg, phi_o_deg, brdf, sigma, sigma_sys,
                         x_mm, y_mm, u_px, v_px}) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

SampleSet measured_sample_set(std::string origin, std::vector<std::string> leading) {
  SampleSet set;
  set.origin = std::move(origin);
  set.has_brdf = true;
  set.has_sigma = true;
  set.has_sigma_sys = true;
  set.extra_columns = std::move(leading);
  for (const std::string_view c : kMeasuredColumns)
    set.extra_columns.emplace_back(c);
  return set;
}

void append_measured(SampleSet& set, const MeasuredSample& m,
                     std::vector<std::string> leading_values) {
  Sample s;
  s.theta_i_deg = m.theta_i_deg;
  s.phi_i_deg = m.phi_i_deg;
  s.theta_o_deg = m.theta_o_deg;
  s.phi_o_deg = m.phi_o_deg;
  s.brdf = m.brdf;
  s.sigma = m.sigma;
  s.sigma_sys = m.sigma_sys;
  s.line = set.samples.size() + 1;
  set.samples.push_back(s);
  std::vector<std::string> extra = std::move(leading_values);
  extra.push_back(fmt::format("{}", m.sigma_sys));
  extra.push_back(std::to_string(m.pixels));
  extra.push_back(std::to_string(m.flags));
  for (const double v : {m.x_mm, m.y_mm, m.u_px, m.v_px})
    extra.push_back(fmt::format("{}", v));
  set.extra_values.push_back(std::move(extra));
}

}  // namespace gonio::brdf
