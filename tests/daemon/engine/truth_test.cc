// Each stored sample against the simulator's f_r at the sample's own directions: a run of the
// engine on gonio-sim with the truth calibration, on a glossy isotropic sample (Lambert
// ρ = 0.05 plus GGX k_s = 0.2, α = 0.2) and on an anisotropic one (GGX α_x = 0.15, α_y = 0.4,
// its α_x axis at 30° to the rotation stage's x axis) whose plan puts the sample's x axis at
// 20° to the stage's (so that axis is at 10° in the sample's frame).
// Where f_r depends on the direction, a sample whose directions were swapped, mirrored, taken
// from the wrong azimuth or from the plan rather than from its pixels would be far from the
// truth at its stored directions: the same statistics with the azimuths mirrored, or without the
// mount's 20°, must fail by far (else the test could not tell).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "engine_fixture.h"
#include "gonio/brdf/factory.h"
#include "gonio/kinematics/direction.h"

namespace gonio::engine {
namespace {

using namespace testing;

struct Material {
  const char* model;
  std::vector<std::pair<const char*, double>> params;
};

// The sim's [sim.camera] table for `m`.
std::string sim_material(const Material& m) {
  std::string text = fmt::format("[sim.camera]\nmodel = \"{}\"\nparams = {{ ", m.model);
  for (std::size_t k = 0; k < m.params.size(); ++k)
    text += fmt::format("{}\"{}\" = {}", k ? ", " : "", m.params[k].first, m.params[k].second);
  return text + " }\n";
}

// The plan: the pairs of `csv` as a list, the sample's x axis at `x_axis_deg` on the stage.
std::string list_plan(double x_axis_deg, bool isotropic) {
  std::string text = gonio::testing::plan_sample("truth", "engine test", "a marked edge", isotropic);
  text += fmt::format("x_axis_deg = {}\n", x_axis_deg);
  text += gonio::testing::plan_targets("list", "file = \"pairs.csv\"\n");
  return text + gonio::testing::plan_capture();
}

// How far the samples are from the truth at their directions, the azimuths (φ_i, φ_o) first
// passed through `azimuths`.
struct Agreement {
  std::size_t n = 0;
  double rms_z = 0, median_rel = 0, worst_rel = 0;
};
using Azimuths = std::function<std::pair<double, double>(double, double)>;

Agreement agreement(const std::vector<brdf::MeasuredSample>& samples, const brdf::Model& model,
                    const std::vector<double>& params, const Azimuths& azimuths) {
  Agreement a;
  std::vector<double> rel;
  double z2 = 0;
  for (const brdf::MeasuredSample& s : samples) {
    const auto [phi_i, phi_o] = azimuths(s.phi_i_deg, s.phi_o_deg);
    const Vec3d wi = kinematics::to_vector({s.theta_i_deg, phi_i});
    const Vec3d wo = kinematics::to_vector({s.theta_o_deg, phi_o});
    const double truth = model.eval(params.data(), wi, wo);
    const double z = (s.brdf - truth) / s.sigma;
    z2 += z * z;
    rel.push_back(std::abs(s.brdf / truth - 1));
  }
  a.n = rel.size();
  if (a.n == 0) return a;
  a.rms_z = std::sqrt(z2 / double(a.n));
  std::sort(rel.begin(), rel.end());
  a.median_rel = rel[rel.size() / 2];
  a.worst_rel = rel.back();
  return a;
}

// A run of `pairs` on gonio-sim with `material` mounted, its samples against the truth.
void measure_against_truth(const Material& material, const std::string& pairs, double x_axis_deg,
                           bool isotropic) {
  auto made = brdf::make_model(material.model);
  ASSERT_TRUE(made) << made.error().message;
  std::vector<double> params = made->default_parameters();
  for (const auto& [name, value] : material.params) {
    auto i = made->find_parameter(name);
    ASSERT_TRUE(i) << name;
    params[std::size_t(*i)] = value;
  }
  EngineSim rig(sim_material(material));
  ASSERT_NO_FATAL_FAILURE(rig.write_truth_calibration());
  auto engine = rig.open(rig.options());
  ASSERT_NE(engine, nullptr);
  ASSERT_TRUE(EngineSim::wait_idle_homed(*engine));
  auto submitted = engine->submit(request(list_plan(x_axis_deg, isotropic), "truth.toml", false,
                                            {{"pairs.csv", pairs}}));
  ASSERT_TRUE(submitted) << submitted.error().message;
  EXPECT_EQ(submitted->unreachable, 0);
  ASSERT_TRUE(run_ends_as(*engine, submitted->run));
  store::Store s = open_reader(*engine);
  auto targets = s.targets(submitted->run);
  ASSERT_TRUE(targets);
  std::vector<brdf::MeasuredSample> all;
  for (const store::TargetInfo& target : *targets) {
    const auto good = good_samples(s, submitted->run, target.index);
    EXPECT_GE(good.size(), 4u) << "target " << target.index;
    all.insert(all.end(), good.begin(), good.end());
  }
  // The stored azimuths are the sample's; the simulator's material is fixed to the rotation
  // stage's frame, where the sample's x axis is at x_axis_deg.
  const double x = x_axis_deg;
  const Agreement right = agreement(all, *made, params, [x](double pi, double po) {
    return std::pair{pi + x, po + x};
  });
  std::printf("%s, %zu targets: %zu samples, rms z %.2f, |f_r/truth − 1| median %.2e, worst %.2e\n",
              material.model, targets->size(), right.n, right.rms_z, right.median_rel,
              right.worst_rel);
  ASSERT_GE(right.n, 40u);
  EXPECT_LT(right.rms_z, 2.0);
  EXPECT_LT(right.median_rel, 5e-3);
  EXPECT_LT(right.worst_rel, 0.05);
  // Wrong directions fail by far: ω_o's azimuth 20° off; the azimuths mirrored and the
  // mount's turn left out (these two only for the anisotropic sample: an isotropic BRDF does
  // not change under either).
  std::vector<std::pair<std::string, Azimuths>> wrong = {
      {"phi_o 20° off", [x](double pi, double po) { return std::pair{pi + x, po + x + 20}; }}};
  if (!isotropic) {
    wrong.emplace_back("azimuths mirrored",
                       [x](double pi, double po) { return std::pair{x - pi, x - po}; });
    wrong.emplace_back("without the mount's turn",
                       [](double pi, double po) { return std::pair{pi, po}; });
  }
  for (const auto& [what, azimuths] : wrong) {
    const Agreement bad = agreement(all, *made, params, azimuths);
    std::printf("  %s: rms z %.1f, median %.2e\n", what.c_str(), bad.rms_z, bad.median_rel);
    EXPECT_GT(bad.rms_z, 10 * right.rms_z) << what;
  }
}

// One pair in the plane of incidence, five off it on both sides.
constexpr const char* kGlossyPairs =
    "theta_i,phi_i,theta_o,phi_o\n"
    "30,0,30,180\n"
    "30,0,30,160\n"
    "45,0,40,205\n"
    "20,0,35,150\n"
    "40,0,50,190\n"
    "30,0,20,215\n";

TEST(EngineTruth, GlossySamplesMatchTheTruthAtTheirDirections) {
  const Material glossy{"lambert+ggx", {{"lambert.rho", 0.05}, {"ggx.ks", 0.2}, {"ggx.alpha", 0.2}}};
  measure_against_truth(glossy, kGlossyPairs, 0, true);
}

// Near-specular pairs at several azimuths of the sample: the lobe's width changes with the
// azimuth of the half vector relative to the α_x axis.
constexpr const char* kAnisotropicPairs =
    "theta_i,phi_i,theta_o,phi_o\n"
    "30,0,30,180\n"
    "30,45,30,225\n"
    "30,90,30,270\n"
    "30,135,30,315\n"
    "40,20,35,215\n"
    "35,-60,40,105\n"
    "25,160,30,330\n";

TEST(EngineTruth, AnisotropicSamplesMatchTheTruthAtTheirDirections) {
  const Material brushed{"lambert+ggx_aniso",
                         {{"lambert.rho", 0.05},
                          {"ggx_aniso.ks", 0.2},
                          {"ggx_aniso.alpha_x", 0.15},
                          {"ggx_aniso.alpha_y", 0.4},
                          {"ggx_aniso.aniso_angle_deg", 30}}};
  measure_against_truth(brushed, kAnisotropicPairs, 20, false);
}

}  // namespace
}  // namespace gonio::engine
