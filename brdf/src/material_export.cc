#include "gonio/brdf/material_export.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <string_view>

#include "gonio/brdf/fresnel.h"

namespace gonio::brdf {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
// Over this polar angle the G difference is reported (the instrument measures to 85°, and
// renderers are judged by what is seen at ordinary angles).
constexpr double kReportThetaDeg = 80.0;
// pbrt-v4 has no F = 1 conductor: k = 200 with η = 1 gives F(0) = k²/(4 + k²) = 0.9999,
// which is also where pbrt clamps its "reflectance".
constexpr double kPerfectConductorK = 200.0;

enum class Renderer { kMitsuba, kPbrt };

std::string_view renderer_name(Renderer r) {
  return r == Renderer::kMitsuba ? "Mitsuba 3" : "pbrt-v4";
}

enum class FresnelKind { kNone, kSchlick, kDielectric, kConductor };

// A microfacet lobe read from the component's name and parameters (cook_torrance.h).
struct Lobe {
  std::string label;
  bool ggx = true;
  bool anisotropic = false;
  double ks = 0;
  double alpha_x = 0, alpha_y = 0, angle_deg = 0;
  FresnelKind fresnel = FresnelKind::kNone;
  double f0 = 0, eta = 1, n = 1, k = 0;
};

struct Parts {
  std::optional<double> rho;  // the Lambert term
  std::optional<Lobe> lobe;
  std::vector<std::string> notes;
};

std::string g(double v) {
  return fmt::format("{:.9g}", v);
}

Result<Lobe> read_lobe(const Model& model, int c, std::span<const double> params) {
  const std::string& name = model.component(c).name();
  const double* p = params.data() + model.offset(c);
  Lobe lobe;
  lobe.label = model.label(c);
  std::string_view rest = name;
  if (rest.starts_with("ggx")) {
    rest.remove_prefix(3);
  } else if (rest.starts_with("beckmann")) {
    lobe.ggx = false;
    rest.remove_prefix(8);
  } else {
    return make_error(ErrorCode::kInvalidArgument, "component '{}' is not a microfacet lobe",
                      lobe.label);
  }
  if (rest.starts_with("_aniso")) {
    lobe.anisotropic = true;
    rest.remove_prefix(6);
  }
  lobe.ks = p[0];
  int at = 1;
  if (lobe.anisotropic) {
    lobe.alpha_x = p[1];
    lobe.alpha_y = p[2];
    lobe.angle_deg = p[3];
    at = 4;
  } else {
    lobe.alpha_x = lobe.alpha_y = p[1];
    at = 2;
  }
  if (rest.empty()) {
    lobe.fresnel = FresnelKind::kNone;
  } else if (rest == "_schlick") {
    lobe.fresnel = FresnelKind::kSchlick;
    lobe.f0 = p[at];
  } else if (rest == "_dielectric") {
    lobe.fresnel = FresnelKind::kDielectric;
    lobe.eta = p[at];
  } else if (rest == "_conductor") {
    lobe.fresnel = FresnelKind::kConductor;
    lobe.n = p[at];
    lobe.k = p[at + 1];
  } else {
    return make_error(ErrorCode::kInternal, "component '{}': unknown Fresnel suffix", name);
  }
  return lobe;
}

// The model's terms as a renderer can take them, or the reason it cannot.
Result<Parts> decompose(const Model& model, std::span<const double> params, Renderer r) {
  const auto refuse = [&](std::string why) -> Result<Parts> {
    return make_error(ErrorCode::kInvalidArgument, "{} export of {}: {}", renderer_name(r),
                      model.name(), why);
  };
  if (auto ok = model.check_parameters(params); !ok) {
    return make_error(std::move(ok).error().with_context(
        fmt::format("{} export of {}", renderer_name(r), model.name())));
  }
  Parts parts;
  for (int c = 0; c < model.num_components(); ++c) {
    const std::string& name = model.component(c).name();
    const std::string& label = model.label(c);
    if (name == "lambert") {
      if (parts.rho) return refuse("two Lambert terms (fit one)");
      parts.rho = params[static_cast<std::size_t>(model.offset(c))];
      continue;
    }
    const bool microfacet = name.starts_with("ggx") || name.starts_with("beckmann");
    if (!microfacet) {
      return refuse(fmt::format(
          "component '{}' has no counterpart in {} (it has microfacet GGX{} lobes and a "
          "Lambertian diffuse only); fit lambert+ggx or export a MERL table",
          label, renderer_name(r), r == Renderer::kMitsuba ? " and Beckmann" : ""));
    }
    if (parts.lobe) {
      return refuse(fmt::format(
          "two specular lobes ({} and {}): not exported, as a sum of lobes would need nested "
          "blends whose weights cannot all stay in [0, 1]; export a MERL table",
          parts.lobe->label, label));
    }
    auto lobe = read_lobe(model, c, params);
    if (!lobe) return make_error(lobe.error());
    if (!lobe->ggx && r == Renderer::kPbrt) {
      return refuse(fmt::format(
          "component '{}' is a Beckmann lobe, and pbrt-v4's conductor has only the "
          "Trowbridge-Reitz (GGX) distribution; fit ggx instead, or export for Mitsuba 3",
          label));
    }
    parts.lobe = *lobe;
  }
  if (parts.rho && *parts.rho > 1.0)
    return refuse(fmt::format("lambert.rho = {} exceeds 1, which renderers clamp", g(*parts.rho)));
  if (parts.lobe && parts.lobe->ks > 1.0 && (parts.rho || r == Renderer::kPbrt)) {
    return refuse(fmt::format("{}.ks = {} exceeds 1: it cannot be a mix weight", parts.lobe->label,
                              g(parts.lobe->ks)));
  }
  if (parts.rho && parts.lobe && *parts.rho + parts.lobe->ks > 1.0) {
    return refuse(fmt::format(
        "lambert.rho + {0}.ks = {1} + {2} exceeds 1: as a mix with weight {0}.ks the diffuse "
        "reflectance would be rho / (1 - ks) = {3} > 1",
        parts.lobe->label, g(*parts.rho), g(parts.lobe->ks),
        g(*parts.rho / std::max(1e-300, 1.0 - parts.lobe->ks))));
  }
  return parts;
}

std::string xml_comment(const std::vector<std::string>& lines) {
  std::string out = "<!--\n";
  for (const std::string& l : lines) {
    std::string safe = l;  // "--" may not occur inside an XML comment
    for (std::size_t at; (at = safe.find("--")) != std::string::npos;)
      safe.replace(at, 2, "- -");
    out += "  " + safe + "\n";
  }
  return out + "-->\n";
}

std::string hash_comment(const std::vector<std::string>& lines) {
  std::string out;
  for (const std::string& l : lines)
    out += "# " + l + "\n";
  return out;
}

void add_anisotropy_note(const Lobe& lobe, std::vector<std::string>* notes) {
  if (!lobe.anisotropic || lobe.angle_deg == 0.0) return;
  notes->push_back(fmt::format(
      "{}: the lobe's x axis (alpha_x) is at aniso_angle_deg = {} from the sample's x axis; "
      "the renderer's u roughness is along the shape's dP/du, which must point that way",
      lobe.label, g(lobe.angle_deg)));
}

void add_schlick_note(const Lobe& lobe, Renderer r, std::vector<std::string>* notes) {
  if (lobe.fresnel != FresnelKind::kSchlick) return;
  const FresnelDeviation d = schlick_as_conductor_deviation(lobe.f0);
  notes->push_back(fmt::format(
      "approximate: {} has no Schlick Fresnel; f0 = {} becomes a conductor with eta = 1, "
      "k = 2 sqrt(f0)/sqrt(1 - f0), equal at normal incidence, differing from Schlick's "
      "curve by at most {:.4f} (absolute) at theta_d = {:.1f} deg",
      renderer_name(r), g(lobe.f0), d.max_abs, d.at_theta_d_deg));
}

// Mitsuba 3 ---------------------------------------------------------------------------------

std::string mitsuba_lobe(const Lobe& lobe, const std::string& id, double reflectance,
                         const std::string& indent) {
  std::string s = indent + "<bsdf type=\"roughconductor\"" +
                  (id.empty() ? std::string() : " id=\"" + id + "\"") + ">\n";
  const std::string in = indent + "  ";
  s += in + "<string name=\"distribution\" value=\"" + (lobe.ggx ? "ggx" : "beckmann") + "\"/>\n";
  if (lobe.anisotropic) {
    s += in + "<float name=\"alpha_u\" value=\"" + g(lobe.alpha_x) + "\"/>\n";
    s += in + "<float name=\"alpha_v\" value=\"" + g(lobe.alpha_y) + "\"/>\n";
  } else {
    s += in + "<float name=\"alpha\" value=\"" + g(lobe.alpha_x) + "\"/>\n";
  }
  switch (lobe.fresnel) {
    case FresnelKind::kNone:
      s += in + "<string name=\"material\" value=\"none\"/>\n";
      break;
    case FresnelKind::kSchlick: {
      const double f0 = std::min(lobe.f0, 0.9999);
      s += in + "<float name=\"eta\" value=\"1\"/>\n";
      s += in + "<float name=\"k\" value=\"" + g(2 * std::sqrt(f0) / std::sqrt(1 - f0)) + "\"/>\n";
      break;
    }
    case FresnelKind::kDielectric:
      s += in + "<float name=\"eta\" value=\"" + g(lobe.eta) + "\"/>\n";
      s += in + "<float name=\"k\" value=\"0\"/>\n";
      break;
    case FresnelKind::kConductor:
      s += in + "<float name=\"eta\" value=\"" + g(lobe.n) + "\"/>\n";
      s += in + "<float name=\"k\" value=\"" + g(lobe.k) + "\"/>\n";
      break;
  }
  const std::string r = g(reflectance);
  s += in + "<rgb name=\"specular_reflectance\" value=\"" + r + ", " + r + ", " + r + "\"/>\n";
  return s + indent + "</bsdf>\n";
}

std::string mitsuba_diffuse(double rho, const std::string& id, const std::string& indent) {
  const std::string r = g(rho);
  return indent + "<bsdf type=\"diffuse\"" + (id.empty() ? std::string() : " id=\"" + id + "\"") +
         ">\n" + indent + "  <rgb name=\"reflectance\" value=\"" + r + ", " + r + ", " + r +
         "\"/>\n" + indent + "</bsdf>\n";
}

// pbrt-v4 ------------------------------------------------------------------------------------

std::string pbrt_spectrum(double v) {
  // A constant spectrum as (wavelength nm, value) pairs over pbrt's visible range.
  return fmt::format("[ 360 {0} 830 {0} ]", g(v));
}

std::string pbrt_conductor(const Lobe& lobe) {
  std::string s = "\"string type\" \"conductor\"\n";
  if (lobe.anisotropic) {
    s += "    \"float uroughness\" [ " + g(lobe.alpha_x) + " ] \"float vroughness\" [ " +
         g(lobe.alpha_y) + " ]\n";
  } else {
    s += "    \"float roughness\" [ " + g(lobe.alpha_x) + " ]\n";
  }
  s += "    \"bool remaproughness\" false\n";
  switch (lobe.fresnel) {
    case FresnelKind::kNone:
      s += "    \"spectrum eta\" " + pbrt_spectrum(1) + " \"spectrum k\" " +
           pbrt_spectrum(kPerfectConductorK) + "\n";
      break;
    case FresnelKind::kSchlick:
      s += "    \"spectrum reflectance\" " + pbrt_spectrum(lobe.f0) + "\n";
      break;
    case FresnelKind::kDielectric:
      s += "    \"spectrum eta\" " + pbrt_spectrum(lobe.eta) + " \"spectrum k\" " +
           pbrt_spectrum(0) + "\n";
      break;
    case FresnelKind::kConductor:
      s += "    \"spectrum eta\" " + pbrt_spectrum(lobe.n) + " \"spectrum k\" " +
           pbrt_spectrum(lobe.k) + "\n";
      break;
  }
  return s;
}

std::string pbrt_diffuse(double rho) {
  const std::string r = g(rho);
  return "\"string type\" \"diffuse\" \"rgb reflectance\" [ " + r + " " + r + " " + r + " ]\n";
}

}  // namespace

double ggx_correlated_g_excess(double alpha, double theta_max_deg) {
  const double t = std::tan(theta_max_deg * kDegToRad);
  const double lambda = 0.5 * (std::sqrt(1.0 + alpha * alpha * t * t) - 1.0);
  return lambda * lambda / (1.0 + 2.0 * lambda);
}

FresnelDeviation schlick_as_conductor_deviation(double f0) {
  const double f = std::clamp(f0, 0.0, 0.9999);
  const double k = 2 * std::sqrt(f) / std::sqrt(1 - f);
  FresnelDeviation d;
  constexpr int kSteps = 900;  // every 0.1° of θ_d
  for (int i = 0; i <= kSteps; ++i) {
    const double theta_d = 90.0 * i / kSteps;
    const double c = std::cos(theta_d * kDegToRad);
    const double diff =
        std::abs(fresnel_conductor(1.0, k, std::max(c, 0.0)) - fresnel_schlick(f, c));
    if (diff > d.max_abs) {
      d.max_abs = diff;
      d.at_theta_d_deg = theta_d;
    }
  }
  return d;
}

Result<MerlTable> export_merl_table(const Model& model, std::span<const double> params) {
  return merl_from_model(model, params);
}

Result<void> export_merl(const Model& model, std::span<const double> params,
                         const std::string& path) {
  auto table = export_merl_table(model, params);
  if (!table) return make_error(table.error());
  return table->write(path);
}

Result<MaterialExport> export_mitsuba(const Model& model, std::span<const double> params,
                                      const std::string& id) {
  auto parts = decompose(model, params, Renderer::kMitsuba);
  if (!parts) return make_error(parts.error());
  MaterialExport out;
  std::vector<std::string> header = {
      fmt::format("gonio-fit: {} as a Mitsuba 3 BSDF (paste into a <scene>, reference with "
                  "<ref id=\"{}\"/>)",
                  model.name(), id)};
  std::string body;
  if (parts->lobe) {
    const Lobe& lobe = *parts->lobe;
    add_anisotropy_note(lobe, &out.notes);
    add_schlick_note(lobe, Renderer::kMitsuba, &out.notes);
    if (!lobe.ggx) {
      out.notes.push_back(fmt::format(
          "approximate: Mitsuba 3 evaluates Beckmann's Smith G1 by Walter et al.'s rational "
          "fit (< 0.35 % relative error per direction); {} uses the exact form",
          lobe.label));
    }
    if (parts->rho) {
      const double w = lobe.ks;
      header.push_back(
          fmt::format("blend: (1 - {0}) * diffuse(rho / (1 - {0})) + {0} * lobe, "
                      "which is lambert.rho / pi + {1}.ks * lobe exactly",
                      g(w), lobe.label));
      body = "<bsdf type=\"blendbsdf\" id=\"" + id + "\">\n  <float name=\"weight\" value=\"" +
             g(w) + "\"/>\n" + mitsuba_diffuse(w < 1.0 ? *parts->rho / (1.0 - w) : 0.0, "", "  ") +
             mitsuba_lobe(lobe, "", 1.0, "  ") + "</bsdf>\n";
    } else {
      body = mitsuba_lobe(lobe, id, lobe.ks, "");
    }
  } else {
    body = mitsuba_diffuse(*parts->rho, id, "");
  }
  header.push_back(out.notes.empty() ? "exact: the same BRDF, term by term"
                                     : "not exact; see the notes below");
  for (const std::string& n : out.notes)
    header.push_back("note: " + n);
  out.text = xml_comment(header) + body;
  return out;
}

Result<MaterialExport> export_pbrt(const Model& model, std::span<const double> params,
                                   const std::string& name) {
  auto parts = decompose(model, params, Renderer::kPbrt);
  if (!parts) return make_error(parts.error());
  MaterialExport out;
  std::vector<std::string> header = {
      fmt::format("gonio-fit: {} as a pbrt-v4 material (named \"{}\")", model.name(), name)};
  std::string body;
  if (parts->lobe) {
    const Lobe& lobe = *parts->lobe;
    add_anisotropy_note(lobe, &out.notes);
    add_schlick_note(lobe, Renderer::kPbrt, &out.notes);
    if (lobe.fresnel == FresnelKind::kNone) {
      out.notes.push_back(fmt::format(
          "approximate: {} has F = 1; pbrt-v4's conductor gets eta = 1, k = {}, whose F is "
          "between 0.9999 and 1",
          lobe.label, g(kPerfectConductorK)));
    }
    const double alpha = std::max(lobe.alpha_x, lobe.alpha_y);
    out.notes.push_back(fmt::format(
        "approximate: pbrt-v4 uses the height-correlated Smith G, larger than the fitted "
        "separable G1 * G1 by at most {:.3g} % for theta_i, theta_o <= {:.0f} deg ({:.3g} % at "
        "60 deg) at alpha = {}",
        100 * ggx_correlated_g_excess(alpha, kReportThetaDeg), kReportThetaDeg,
        100 * ggx_correlated_g_excess(alpha, 60.0), g(alpha)));
    const std::string lobe_name = name + "_lobe";
    body = "MakeNamedMaterial \"" + lobe_name + "\"\n    " + pbrt_conductor(lobe);
    const double w = lobe.ks;
    const double rho = parts->rho.value_or(0.0);
    if (w < 1.0 || parts->rho) {
      header.push_back(fmt::format(
          "mix: amount {0} picks the lobe, else a diffuse material of reflectance "
          "rho / (1 - {0}) = {1}; expected BRDF rho / pi + ks * lobe (per-sample choice, so "
          "renders converge to it with sampling noise)",
          g(w), g(rho / std::max(1e-300, 1.0 - w))));
      body += "MakeNamedMaterial \"" + name + "_diffuse\"\n    " +
              pbrt_diffuse(w < 1.0 ? rho / (1.0 - w) : 0.0);
      body += "MakeNamedMaterial \"" + name + "\"\n    \"string type\" \"mix\" " +
              "\"string materials\" [ \"" + name + "_diffuse\" \"" + lobe_name + "\" ] " +
              "\"float amount\" [ " + g(w) + " ]\n";
      body += "NamedMaterial \"" + name + "\"\n";
    } else {
      body += "NamedMaterial \"" + lobe_name + "\"\n";
    }
  } else {
    body = "MakeNamedMaterial \"" + name + "\"\n    " + pbrt_diffuse(*parts->rho) +
           "NamedMaterial \"" + name + "\"\n";
  }
  header.push_back(out.notes.empty() ? "exact: the same BRDF, term by term"
                                     : "not exact; see the notes below");
  for (const std::string& n : out.notes)
    header.push_back("note: " + n);
  out.text = hash_comment(header) + body;
  return out;
}

}  // namespace gonio::brdf
