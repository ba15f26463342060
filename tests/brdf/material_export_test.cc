// Exports of a fitted model: MERL tables written and read back against the model at the cell
// centres, anisotropic fits refused; Mitsuba 3 and pbrt-v4 materials with the parameters in
// the renderers' conventions, parsed back (pugixml for Mitsuba), approximations stated with
// their size, unsupported models refused with the reason.
#include "gonio/brdf/material_export.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <pugixml.hpp>
#include <random>
#include <vector>

#include "gonio/brdf/factory.h"
#include "gonio/brdf/fresnel.h"
#include "test_env.h"

namespace gonio::brdf {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

Model model(const char* name) {
  return *make_model(name);
}

TEST(MerlExport, WrittenTableReadsBackAsTheModelAtCellCentres) {
  testing::TempDir dir;
  const Model m = model("lambert+ggx");
  const std::vector<double> p = {0.3, 0.5, 0.15};
  const std::string path = dir.file("fit.binary");
  ASSERT_TRUE(export_merl(m, p, path));
  EXPECT_EQ(std::filesystem::file_size(path), 12u + 3u * 90u * 90u * 180u * 8u);
  auto table = MerlTable::read(path);
  ASSERT_TRUE(table) << table.error().message;
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> h(0, 89), d(0, 89), q(0, 179);
  int checked = 0;
  for (int k = 0; k < 2000; ++k) {
    const int ih = h(rng), id = d(rng), ip = q(rng);
    const auto [wi, wo] = from_half_difference(MerlTable::cell_centre(ih, id, ip));
    if (wi.z < 1e-3 || wo.z < 1e-3) continue;  // sampled just above the horizon
    const double f = m.eval(p.data(), wi, wo);
    for (int c = 0; c < 3; ++c) {
      // The stored value times the channel's scale is the model; all three channels alike.
      EXPECT_NEAR(table->stored(c, ih, id, ip) * MerlTable::kChannelScale[c], f, 1e-12 * f)
          << "channel " << c << " cell " << ih << "," << id << "," << ip;
      EXPECT_NEAR(table->eval(c, wi, wo), f, 1e-12 * f);
    }
    ++checked;
  }
  EXPECT_GT(checked, 1300);
  // The channels differ only by MERL's scales: red / blue stored = 1.66.
  EXPECT_NEAR(table->stored(0, 10, 20, 30) / table->stored(2, 10, 20, 30), 1.66, 1e-12);
}

TEST(MerlExport, AnisotropicFitIsRefusedWithTheReason) {
  const Model m = model("lambert+ggx_aniso");
  auto t = export_merl_table(m, std::vector<double>{0.2, 0.5, 0.1, 0.3, 20.0});
  ASSERT_FALSE(t);
  EXPECT_THAT(t.error().message, HasSubstr("anisotropic"));
  EXPECT_THAT(t.error().message, HasSubstr("no phi_h axis"));
  // Equal roughnesses make the same model isotropic: exported.
  EXPECT_TRUE(export_merl_table(m, std::vector<double>{0.2, 0.5, 0.1, 0.1, 20.0}));
  // Parameters outside the domain are named.
  auto bad = export_merl_table(model("ggx"), std::vector<double>{0.5, -1.0});
  ASSERT_FALSE(bad);
  EXPECT_THAT(bad.error().message, HasSubstr("alpha"));
}

TEST(MitsubaExport, LambertPlusGgxIsAnExactBlend) {
  const Model m = model("lambert+ggx_conductor");
  auto e = export_mitsuba(m, std::vector<double>{0.2, 0.4, 0.12, 0.2, 3.9});
  ASSERT_TRUE(e) << e.error().message;
  EXPECT_TRUE(e->notes.empty());
  EXPECT_THAT(e->text, HasSubstr("exact"));
  pugi::xml_document doc;
  ASSERT_TRUE(doc.load_string(e->text.c_str()));
  const pugi::xml_node blend = doc.child("bsdf");
  EXPECT_STREQ(blend.attribute("type").value(), "blendbsdf");
  EXPECT_STREQ(blend.attribute("id").value(), "gonio_fit");
  const double w =
      blend.find_child_by_attribute("float", "name", "weight").attribute("value").as_double();
  EXPECT_DOUBLE_EQ(w, 0.4);
  const pugi::xml_node diffuse = blend.find_child_by_attribute("bsdf", "type", "diffuse");
  const pugi::xml_node lobe = blend.find_child_by_attribute("bsdf", "type", "roughconductor");
  ASSERT_TRUE(diffuse && lobe);
  // (1 - w) * rho' = 0.2: the diffuse term is kept exactly.
  const std::string refl =
      diffuse.find_child_by_attribute("rgb", "name", "reflectance").attribute("value").value();
  EXPECT_NEAR((1 - w) * std::stod(refl), 0.2, 1e-9);
  EXPECT_STREQ(
      lobe.find_child_by_attribute("string", "name", "distribution").attribute("value").value(),
      "ggx");
  EXPECT_DOUBLE_EQ(
      lobe.find_child_by_attribute("float", "name", "alpha").attribute("value").as_double(), 0.12);
  EXPECT_DOUBLE_EQ(
      lobe.find_child_by_attribute("float", "name", "eta").attribute("value").as_double(), 0.2);
  EXPECT_DOUBLE_EQ(
      lobe.find_child_by_attribute("float", "name", "k").attribute("value").as_double(), 3.9);
}

TEST(MitsubaExport, LobeAloneKeepsItsScaleAndAnisotropy) {
  auto e =
      export_mitsuba(model("ggx_aniso_dielectric"), std::vector<double>{0.7, 0.05, 0.2, 0.0, 1.5});
  ASSERT_TRUE(e) << e.error().message;
  pugi::xml_document doc;
  ASSERT_TRUE(doc.load_string(e->text.c_str()));
  const pugi::xml_node lobe = doc.child("bsdf");
  EXPECT_STREQ(lobe.attribute("type").value(), "roughconductor");
  EXPECT_DOUBLE_EQ(
      lobe.find_child_by_attribute("float", "name", "alpha_u").attribute("value").as_double(),
      0.05);
  EXPECT_DOUBLE_EQ(
      lobe.find_child_by_attribute("float", "name", "alpha_v").attribute("value").as_double(), 0.2);
  // A dielectric's reflection is the conductor formula with k = 0.
  EXPECT_DOUBLE_EQ(
      lobe.find_child_by_attribute("float", "name", "k").attribute("value").as_double(), 0.0);
  EXPECT_NEAR(fresnel_conductor(1.5, 0.0, 0.6), fresnel_dielectric(1.5, 0.6), 1e-14);
  EXPECT_STREQ(lobe.find_child_by_attribute("rgb", "name", "specular_reflectance")
                   .attribute("value")
                   .value(),
               "0.7, 0.7, 0.7");
}

TEST(MitsubaExport, ApproximationsAreStatedWithTheirSize) {
  auto e = export_mitsuba(model("lambert+ggx_schlick"), std::vector<double>{0.3, 0.5, 0.2, 0.04});
  ASSERT_TRUE(e) << e.error().message;
  ASSERT_EQ(e->notes.size(), 1u);
  EXPECT_THAT(e->notes[0], HasSubstr("approximate: Mitsuba 3 has no Schlick Fresnel"));
  const FresnelDeviation d = schlick_as_conductor_deviation(0.04);
  EXPECT_THAT(e->notes[0], HasSubstr(fmt::format("{:.4f}", d.max_abs)));
  EXPECT_THAT(e->text, HasSubstr("note: approximate"));
  // Equal at normal incidence, different towards grazing.
  const double k = 2 * std::sqrt(0.04) / std::sqrt(0.96);
  EXPECT_NEAR(fresnel_conductor(1.0, k, 1.0), 0.04, 1e-12);
  EXPECT_GT(d.max_abs, 0.01);
  EXPECT_LT(d.max_abs, 0.2);
  EXPECT_GT(d.at_theta_d_deg, 45.0);
  // Beckmann: Mitsuba's G1 is a rational fit.
  auto b = export_mitsuba(model("beckmann_conductor"), std::vector<double>{1.0, 0.2, 0.2, 3.0});
  ASSERT_TRUE(b);
  EXPECT_THAT(b->text, HasSubstr("value=\"beckmann\""));
  EXPECT_THAT(b->notes.at(0), HasSubstr("< 0.35 %"));
}

TEST(MaterialExport, ModelsWithoutCounterpartAreRefused) {
  for (const char* name : {"lambert+ward", "phong", "lambert+lafortune", "ashikhmin_shirley"}) {
    const Model m = model(name);
    const std::vector<double> p = m.default_parameters();
    auto mi = export_mitsuba(m, p);
    ASSERT_FALSE(mi) << name;
    EXPECT_THAT(mi.error().message, HasSubstr("has no counterpart in Mitsuba 3")) << name;
    auto pb = export_pbrt(m, p);
    ASSERT_FALSE(pb) << name;
    EXPECT_THAT(pb.error().message, HasSubstr("has no counterpart in pbrt-v4")) << name;
  }
  auto two =
      export_mitsuba(model("lambert+ggx+ggx"), std::vector<double>{0.1, 0.2, 0.05, 0.3, 0.3});
  ASSERT_FALSE(two);
  EXPECT_THAT(two.error().message, HasSubstr("two specular lobes (ggx[1] and ggx[2])"));
  auto beck = export_pbrt(model("beckmann"), std::vector<double>{0.5, 0.1});
  ASSERT_FALSE(beck);
  EXPECT_THAT(beck.error().message, HasSubstr("only the Trowbridge-Reitz"));
  auto bright = export_pbrt(model("lambert+ggx"), std::vector<double>{0.7, 0.5, 0.1});
  ASSERT_FALSE(bright);
  EXPECT_THAT(bright.error().message, HasSubstr("lambert.rho + ggx.ks = 0.7 + 0.5 exceeds 1"));
}

TEST(PbrtExport, ConductorWithRoughnessAsAlphaAndTheGDifference) {
  auto e = export_pbrt(model("ggx_conductor"), std::vector<double>{1.0, 0.3, 0.2, 3.9});
  ASSERT_TRUE(e) << e.error().message;
  EXPECT_THAT(e->text, HasSubstr("\"string type\" \"conductor\""));
  EXPECT_THAT(e->text, HasSubstr("\"float roughness\" [ 0.3 ]"));
  EXPECT_THAT(e->text, HasSubstr("\"bool remaproughness\" false"));
  EXPECT_THAT(e->text, HasSubstr("\"spectrum eta\" [ 360 0.2 830 0.2 ]"));
  EXPECT_THAT(e->text, HasSubstr("\"spectrum k\" [ 360 3.9 830 3.9 ]"));
  EXPECT_THAT(e->text, HasSubstr("NamedMaterial \"gonio_fit_lobe\""));
  EXPECT_THAT(e->text, Not(HasSubstr("mix")));  // ks = 1: no mix needed
  ASSERT_EQ(e->notes.size(), 1u);
  EXPECT_THAT(e->notes[0], HasSubstr("height-correlated Smith G"));
  // The stated size: Λ_iΛ_o/(1+Λ_i+Λ_o) at 80°, checked against G1·G1 and the correlated G.
  const double t = std::tan(80 * M_PI / 180), a = 0.3;
  const double lambda = 0.5 * (std::sqrt(1 + a * a * t * t) - 1);
  const double separable = 1 / ((1 + lambda) * (1 + lambda)), correlated = 1 / (1 + 2 * lambda);
  EXPECT_NEAR(ggx_correlated_g_excess(a, 80), correlated / separable - 1, 1e-12);
  EXPECT_THAT(e->notes[0], HasSubstr(fmt::format("{:.3g} %", 100 * (correlated / separable - 1))));
}

TEST(PbrtExport, DiffusePlusLobeIsAMixWithTheExpectedBrdf) {
  auto e = export_pbrt(model("lambert+ggx_schlick"), std::vector<double>{0.25, 0.5, 0.1, 0.05});
  ASSERT_TRUE(e) << e.error().message;
  EXPECT_THAT(e->text,
              HasSubstr("\"string type\" \"mix\" \"string materials\" [ "
                        "\"gonio_fit_diffuse\" \"gonio_fit_lobe\" ] \"float amount\" [ 0.5 ]"));
  // (1 - 0.5) * 0.5 = 0.25
  EXPECT_THAT(e->text, HasSubstr("\"rgb reflectance\" [ 0.5 0.5 0.5 ]"));
  EXPECT_THAT(e->text, HasSubstr("\"spectrum reflectance\" [ 360 0.05 830 0.05 ]"));
  EXPECT_EQ(e->notes.size(), 2u);  // Schlick, and G
  auto d = export_pbrt(model("lambert"), std::vector<double>{0.8});
  ASSERT_TRUE(d);
  EXPECT_TRUE(d->notes.empty());
  EXPECT_THAT(d->text,
              HasSubstr("\"string type\" \"diffuse\" \"rgb reflectance\" [ 0.8 0.8 0.8 ]"));
}

}  // namespace
}  // namespace gonio::brdf
