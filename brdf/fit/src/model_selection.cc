#include "gonio/brdf/model_selection.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <string_view>

#include "cross_validation.h"
#include "gonio/brdf/factory.h"
#include "outliers.h"

namespace gonio::brdf {
namespace {

using Clock = std::chrono::steady_clock;

constexpr std::string_view kDiffuse = "lambert";
constexpr std::string_view kFresnelSuffixes[] = {"_schlick", "_dielectric", "_conductor"};
constexpr std::string_view kDistributions[] = {"ggx", "beckmann"};

std::vector<std::string> split_components(const std::string& model) {
  std::vector<std::string> parts;
  std::size_t begin = 0;
  while (true) {
    const std::size_t plus = model.find('+', begin);
    parts.push_back(model.substr(begin, plus - begin));
    if (plus == std::string::npos) return parts;
    begin = plus + 1;
  }
}

// The microfacet distribution a component starts with ("ggx_aniso_schlick": "ggx"), or "".
std::string_view distribution_of(std::string_view c) {
  for (std::string_view d : kDistributions)
    if (c.starts_with(d)) return d;
  return {};
}

// The component without its Fresnel term ("ggx_schlick": "ggx").
std::string without_fresnel(const std::string& c) {
  for (std::string_view s : kFresnelSuffixes)
    if (c.ends_with(s)) return c.substr(0, c.size() - s.size());
  return c;
}

// The anisotropic form of a component, if it has one.
std::optional<std::string> anisotropic(const std::string& c) {
  if (c.find("aniso") != std::string::npos) return std::nullopt;
  if (const std::string_view d = distribution_of(c); !d.empty())
    return std::string(d) + "_aniso" + c.substr(d.size());
  if (c == "ward") return std::string("ward_aniso");
  if (c == "blinn_phong" || c == "ashikhmin_shirley_lobe")
    return std::string("ashikhmin_shirley_aniso_lobe");
  if (c == "ashikhmin_shirley") return std::string("ashikhmin_shirley_aniso");
  return std::nullopt;
}

// What a first-step model grows into: its lobe made anisotropic, and a second lobe (the same
// one, and the same without its Fresnel term).
std::vector<std::string> grown(const std::string& model) {
  const std::vector<std::string> parts = split_components(model);
  std::vector<std::string> out;
  if (parts.size() == 1) {
    if (auto a = anisotropic(parts[0])) out.push_back(*a);
    return out;
  }
  if (parts.size() != 2 || parts[0] != kDiffuse) return out;
  const std::string& lobe = parts[1];
  const std::string base = std::string(kDiffuse) + "+";
  if (auto a = anisotropic(lobe)) out.push_back(base + *a);
  out.push_back(base + lobe + "+" + lobe);
  if (const std::string plain = without_fresnel(lobe); plain != lobe)
    out.push_back(base + lobe + "+" + plain);
  return out;
}

// The same model with each other Fresnel term on its first microfacet lobe: a lobe's Fresnel
// term cannot be judged while its shape is wrong (an isotropic lobe on brushed metal), so the
// terms compete again once the shape has grown.
std::vector<std::string> fresnel_siblings(const std::string& model) {
  std::vector<std::string> parts = split_components(model);
  std::vector<std::string> out;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    if (distribution_of(parts[k]).empty()) continue;
    const std::string lobe = parts[k];
    const std::string plain = without_fresnel(lobe);
    std::vector<std::string> variants = {plain};
    for (std::string_view f : kFresnelSuffixes)
      variants.push_back(plain + std::string(f));
    for (const std::string& v : variants) {
      if (v == lobe) continue;
      parts[k] = v;
      std::string m = parts[0];
      for (std::size_t j = 1; j < parts.size(); ++j)
        m += "+" + parts[j];
      out.push_back(std::move(m));
    }
    break;
  }
  return out;
}

class Search {
 public:
  Search(const FitData& data, const SelectionOptions& o) : data_(data), o_(o), fit_(o.fit) {}

  Result<Selection> run();

 private:
  double bic(std::size_t i) const { return out_.candidates[i].summary.metrics.bic; }
  std::string describe(std::size_t a, std::size_t b) const;
  Result<std::size_t> screen(const std::string& model, int level, const std::string& parent);
  Result<std::size_t> first_step();
  std::size_t bic_best() const;
  Result<bool> detect_outliers(std::size_t ref);
  Result<void> grow(std::size_t best1);
  Result<void> refit_fresnel();
  Result<void> search();
  std::vector<std::size_t> finalists() const;
  Result<void> cross_validate(const std::vector<std::size_t>& finalists);
  std::size_t choose(const std::vector<std::size_t>& finalists);
  Result<void> final_fit(std::size_t chosen);

  const FitData& data_;
  const SelectionOptions& o_;
  FitOptions fit_;  // the options of every fit: SelectionOptions::fit, robust after step 2
  FitData screen_;
  Selection out_;
};

std::string Search::describe(std::size_t a, std::size_t b) const {
  const Candidate& x = out_.candidates[a];
  const Candidate& y = out_.candidates[b];
  return fmt::format("{} (BIC {:.1f}) against {} (BIC {:.1f}): ΔBIC = {:.1f}", x.model, bic(a),
                     y.model, bic(b), bic(b) - bic(a));
}

// A fit on the screening subset, recorded as a candidate.
Result<std::size_t> Search::screen(const std::string& name, int level, const std::string& parent) {
  auto model = make_model(name);
  if (!model) return make_error(model.error());
  FitOptions o = fit_;
  o.compute_covariance = false;
  auto s = fit(*model, screen_, o);
  ++out_.fits;
  if (!s) return make_error(std::move(s.error()).with_context("model " + name));
  out_.candidates.push_back(
      Candidate{name, level, parent, model->num_parameters(), std::move(*s), std::nullopt});
  return out_.candidates.size() - 1;
}

// The diffuse term alone and with each first lobe; the index of the best with a lobe.
Result<std::size_t> Search::first_step() {
  GONIO_TRY(screen(std::string(kDiffuse), 0, ""));
  std::vector<std::string> models;
  for (const std::string& lobe : o_.first_lobes)
    models.push_back(std::string(kDiffuse) + "+" + lobe);
  models.insert(models.end(), o_.first_models.begin(), o_.first_models.end());
  std::optional<std::size_t> best;
  for (const std::string& m : models) {
    auto i = screen(m, 1, "");
    if (!i) return make_error(i.error());
    if (!best || bic(*i) < bic(*best)) best = *i;
  }
  if (!best) return std::size_t{0};
  return *best;
}

std::size_t Search::bic_best() const {
  std::size_t best = 0;
  for (std::size_t i = 1; i < out_.candidates.size(); ++i)
    if (bic(i) < bic(best)) best = i;
  return best;
}

// Step 2 on the residuals of candidate `ref`; true when they are heavy-tailed and the fits
// from now on are robust.
Result<bool> Search::detect_outliers(std::size_t ref) {
  const Candidate& c = out_.candidates[ref];
  auto model = make_model(c.model);
  if (!model) return make_error(model.error());
  const std::vector<double> r = fit_residuals(*model, c.summary.params, screen_, fit_, false);
  const internal::TailCheck t = internal::check_tails(r, o_.tail_scales, o_.tail_fraction);
  Outliers& ol = out_.outliers;
  ol.bulk_scale = t.bulk_scale;
  ol.tail_fraction = t.tail_fraction;
  if (!t.heavy) {
    ol.reason = fmt::format(
        "no outliers: {:.3g} % of the residuals of {} lie beyond {:g} bulk scales ({:.3g}), "
        "not more than {:.3g} %",
        100 * t.tail_fraction, c.model, o_.tail_scales, t.bulk_scale, 100 * o_.tail_fraction);
    return false;
  }
  // The plain fit's residuals are biased by the outliers it follows, and so is their bulk:
  // the scale comes from a robust refit of the same model.
  FitOptions o = fit_;
  o.robust = RobustLoss::kCauchy;
  o.robust_scale = o_.cauchy_scales * t.bulk_scale;
  o.initial = c.summary.params;
  o.compute_covariance = false;
  auto refit = fit(*model, screen_, o);
  ++out_.fits;
  if (!refit)
    return make_error(std::move(refit.error()).with_context("robust refit of " + c.model));
  const internal::TailCheck t2 = internal::check_tails(
      fit_residuals(*model, refit->params, screen_, o, false), o_.tail_scales, o_.tail_fraction);
  const double bulk = t2.bulk_scale > 0 ? t2.bulk_scale : t.bulk_scale;
  fit_.robust = RobustLoss::kCauchy;
  fit_.robust_scale = o_.cauchy_scales * bulk;
  ol.detected = true;
  ol.bulk_scale = bulk;
  ol.tail_fraction = t2.tail_fraction;
  ol.reason = fmt::format(
      "outliers: {:.3g} % of the residuals of {} lie beyond {:g} bulk scales ({:.3g}), more "
      "than {:.3g} %; robustly refitted, {:.3g} % lie beyond {:g} of its bulk scale ({:.3g}): "
      "every fit from here on is robust (Cauchy, δ = {:g} bulk scales = {:.3g})",
      100 * t.tail_fraction, c.model, o_.tail_scales, t.bulk_scale, 100 * o_.tail_fraction,
      100 * t2.tail_fraction, o_.tail_scales, bulk, o_.cauchy_scales, fit_.robust_scale);
  return true;
}

// Step 1's `beam` best, where they beat the diffuse term alone, grow.
Result<void> Search::grow(std::size_t best1) {
  if (!(bic(best1) < bic(0) - o_.bic_margin)) {
    out_.reason += fmt::format("no lobe: the best, {}, is not more than {:g} better\n",
                               describe(best1, 0), o_.bic_margin);
    return {};
  }
  out_.reason += fmt::format("a lobe: {} > {:g}\n", describe(best1, 0), o_.bic_margin);
  std::vector<std::size_t> first;
  for (std::size_t i = 0; i < out_.candidates.size(); ++i)
    if (out_.candidates[i].level == 1 && bic(i) < bic(0) - o_.bic_margin) first.push_back(i);
  std::sort(first.begin(), first.end(),
            [&](std::size_t a, std::size_t b) { return bic(a) < bic(b); });
  // The beam: the best, and those next to it that gain nearly as much over the diffuse term
  // (within `beam_window` of the best one's gain), up to `beam` of them.
  const double gain = bic(0) - bic(best1);
  std::size_t keep = 0;
  while (keep < first.size() && keep < static_cast<std::size_t>(o_.beam) &&
         (keep == 0 || bic(first[keep]) - bic(best1) <= o_.beam_window * gain))
    ++keep;
  first.resize(keep);
  for (std::size_t parent : first) {
    const std::string parent_model = out_.candidates[parent].model;
    for (const std::string& g : grown(parent_model)) {
      if (out_.candidate(g) != nullptr) continue;
      auto i = screen(g, 2, parent_model);
      if (!i) return make_error(i.error());
      const bool better = bic(*i) < bic(parent) - o_.bic_margin;
      out_.reason += fmt::format("{}grown: {}{}\n", better ? "" : "not ", describe(*i, parent),
                                 better ? fmt::format(" > {:g}", o_.bic_margin)
                                        : fmt::format(" is not more than {:g}", o_.bic_margin));
    }
  }
  return {};
}

// The Fresnel terms again on the best grown model (fresnel_siblings).
Result<void> Search::refit_fresnel() {
  const std::size_t best = bic_best();
  if (out_.candidates[best].level < 2) return {};
  const std::string model = out_.candidates[best].model;
  const std::string parent = out_.candidates[best].parent;
  for (const std::string& m : fresnel_siblings(model)) {
    if (out_.candidate(m) != nullptr) continue;
    auto i = screen(m, 2, parent);
    if (!i) return make_error(i.error());
    out_.reason += fmt::format("Fresnel term again: {}\n", describe(*i, best));
  }
  return {};
}

// Steps 1 and 2 and the Fresnel terms of the grown model.
Result<void> Search::search() {
  auto best1 = first_step();
  if (!best1) return make_error(best1.error());
  GONIO_TRY(grow(*best1));
  return refit_fresnel();
}

// The `finalists` best by BIC, and the models the best grew from.
std::vector<std::size_t> Search::finalists() const {
  std::vector<std::size_t> order(out_.candidates.size());
  for (std::size_t i = 0; i < order.size(); ++i)
    order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return bic(a) < bic(b); });
  std::vector<std::size_t> out(
      order.begin(),
      order.begin() + std::min(order.size(), static_cast<std::size_t>(o_.finalists)));
  auto add = [&](std::size_t i) {
    if (std::find(out.begin(), out.end(), i) == out.end()) out.push_back(i);
  };
  for (const Candidate* c = &out_.candidates[order[0]]; !c->parent.empty();) {
    const Candidate* p = out_.candidate(c->parent);
    if (p == nullptr) break;
    add(static_cast<std::size_t>(p - out_.candidates.data()));
    c = p;
  }
  if (out_.candidates[order[0]].level > 0) add(0);  // the diffuse term alone
  return out;
}

Result<void> Search::cross_validate(const std::vector<std::size_t>& finalists) {
  const FitData cv =
      internal::take(data_, internal::subset_indices(data_.size(), o_.cv_samples, 0xc0ffee));
  const std::vector<int> folds = internal::direction_folds(cv, o_.folds, o_.fold_cell_deg);
  out_.cross_validated_on = cv.size();
  out_.folds = o_.folds;
  for (std::size_t i : finalists) {
    Candidate& c = out_.candidates[i];
    auto model = make_model(c.model);
    if (!model) return make_error(model.error());
    auto r =
        internal::cross_validate(*model, c.summary.params, cv, folds, o_.folds, fit_, &out_.fits);
    if (!r) {
      out_.reason += fmt::format("{}: not cross-validated: {}\n", c.model, r.error().message);
      continue;
    }
    c.cv = std::move(*r);
    out_.reason += fmt::format(
        "cross-validated {}: held-out mean r² {:.4g} ± {:.2g} (in-sample {:.4g}), held-out "
        "log-RMSE {:.4g}\n",
        c.model, c.cv->heldout, c.cv->heldout_se, c.cv->insample, c.cv->heldout_log_rmse);
  }
  return {};
}

// A grown model whose growth does nothing at its optimum (a second lobe of zero scale, an
// anisotropic lobe with equal widths): the model it grew from says the same with fewer
// parameters. The degeneracy that says so, or null.
const Degeneracy* growth_idle(const Candidate& c) {
  if (c.level < 2) return nullptr;
  for (const Degeneracy& d : c.summary.degeneracies)
    if (d.kind == DegeneracyKind::kAtValue) return &d;
  return nullptr;
}

// The lowest held-out loss, or the fewest parameters among those the data cannot tell from it.
std::size_t Search::choose(const std::vector<std::size_t>& all) {
  std::vector<std::size_t> finalists;
  for (std::size_t i : all) {
    const Degeneracy* idle = growth_idle(out_.candidates[i]);
    if (idle == nullptr) {
      finalists.push_back(i);
      continue;
    }
    out_.reason += fmt::format("{} is left out: {}\n", out_.candidates[i].model, idle->message);
  }
  if (finalists.empty()) finalists = all;
  // Held-out losses compared above rounding (internal::kLossFloor).
  const auto heldout = [&](std::size_t i) {
    return std::max(out_.candidates[i].cv->heldout, internal::kLossFloor);
  };
  std::optional<std::size_t> best;
  for (std::size_t i : finalists)
    if (out_.candidates[i].cv && (!best || heldout(i) < heldout(*best))) best = i;
  if (!best) {
    const std::size_t b = finalists.front();
    out_.reason += fmt::format("no cross-validation: {} by BIC\n", out_.candidates[b].model);
    return b;
  }
  const Candidate& top = out_.candidates[*best];
  std::size_t chosen = *best;
  for (std::size_t i : finalists) {
    const Candidate& c = out_.candidates[i];
    if (!c.cv || i == *best) continue;
    const internal::PairedDifference d = internal::paired_difference(c.cv->losses, top.cv->losses);
    const bool same = d.mean <= o_.equivalence_se * d.se;
    const Candidate& k = out_.candidates[chosen];
    if (same && (c.num_parameters < k.num_parameters ||
                 (c.num_parameters == k.num_parameters && heldout(i) < heldout(chosen)))) {
      out_.reason += fmt::format(
          "{} is within the noise of {} (held-out Δ = {:.3g} ± {:.2g}) with {} parameters "
          "against {}\n",
          c.model, top.model, d.mean, d.se, c.num_parameters, top.num_parameters);
      chosen = i;
    }
  }
  std::optional<std::size_t> runner;
  for (std::size_t i : finalists)
    if (i != chosen && out_.candidates[i].cv && (!runner || heldout(i) < heldout(*runner)))
      runner = i;
  if (runner) out_.runner_up = out_.candidates[*runner].model;
  return chosen;
}

Result<void> Search::final_fit(std::size_t chosen) {
  const Candidate& c = out_.candidates[chosen];
  auto model = make_model(c.model);
  if (!model) return make_error(model.error());
  FitOptions o = fit_;
  o.initial = c.summary.params;
  auto s = fit(*model, data_, o);
  ++out_.fits;
  if (!s) return make_error(std::move(s.error()).with_context("the final fit of " + c.model));
  out_.chosen = c.model;
  out_.fit = std::move(*s);
  Outliers& ol = out_.outliers;
  ol.robust = fit_.robust != RobustLoss::kNone;
  if (!ol.robust) return {};
  const std::vector<double> r = fit_residuals(*model, out_.fit.params, data_, fit_, false);
  for (std::size_t i = 0; i < r.size(); ++i) {
    const double w = internal::robust_weight(r[i], fit_.robust, fit_.robust_scale);
    if (w < 0.5) {
      ol.down_weighted.push_back(i);
      ol.weights.push_back(w);
    }
  }
  out_.reason += fmt::format("the robust fit down-weighted {} of {} samples below half weight\n",
                             ol.down_weighted.size(), data_.size());
  return {};
}

Result<Selection> Search::run() {
  const auto t0 = Clock::now();
  screen_ =
      internal::take(data_, internal::subset_indices(data_.size(), o_.screen_samples, 0x5eed));
  out_.screened_on = screen_.size();
  GONIO_TRY(search());
  // Outliers are judged on the best model found: a model of the wrong shape leaves residuals
  // with heavy tails of its own (one lobe on a clear coat over a base).
  if (o_.detect_outliers && fit_.robust == RobustLoss::kNone) {
    auto heavy = detect_outliers(bic_best());
    if (!heavy) return make_error(heavy.error());
    out_.reason += out_.outliers.reason + "\n";
    if (*heavy) {
      out_.candidates.clear();
      out_.reason += "the search again, robustly:\n";
      GONIO_TRY(search());
    }
  }
  const std::vector<std::size_t> finals = finalists();
  out_.bic_choice = out_.candidates[finals.front()].model;
  const auto t1 = Clock::now();
  GONIO_TRY(cross_validate(finals));
  const auto t2 = Clock::now();
  const std::size_t chosen = choose(finals);
  out_.reason += fmt::format("chosen: {} by held-out error{}\n", out_.candidates[chosen].model,
                             out_.bic_choice == out_.candidates[chosen].model
                                 ? "; BIC agrees"
                                 : fmt::format("; BIC would choose {}", out_.bic_choice));
  GONIO_TRY(final_fit(chosen));
  const auto t3 = Clock::now();
  const auto seconds = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };
  out_.time_s = seconds(t0, t3);
  out_.reason += fmt::format(
      "{} fits in {:.2f} s: {} candidates screened on {} samples ({:.2f} s), {} "
      "cross-validated in {} folds on {} ({:.2f} s), the final fit on {} ({:.2f} s)\n",
      out_.fits, out_.time_s, out_.candidates.size(), out_.screened_on, seconds(t0, t1),
      finals.size(), out_.folds, out_.cross_validated_on, seconds(t1, t2), data_.size(),
      seconds(t2, t3));
  return std::move(out_);
}

}  // namespace

std::vector<std::string> default_first_lobes() {
  std::vector<std::string> lobes;
  for (std::string_view d : kDistributions) {
    lobes.emplace_back(d);
    for (std::string_view f : kFresnelSuffixes)
      lobes.push_back(std::string(d) + std::string(f));
  }
  for (const char* e : {"blinn_phong", "phong", "ward", "lafortune"})
    lobes.emplace_back(e);
  return lobes;
}

Result<void> SelectionOptions::validate() const {
  GONIO_TRY(fit.validate());
  auto bad = [](std::string_view name, double v, std::string_view bound) {
    return make_error(ErrorCode::kInvalidArgument, "selection option {} = {}: must be {}", name, v,
                      bound);
  };
  if (!(bic_margin >= 0)) return bad("bic_margin", bic_margin, ">= 0");
  if (beam < 1) return bad("beam", beam, ">= 1");
  if (!(beam_window >= 0)) return bad("beam_window", beam_window, ">= 0");
  if (finalists < 1) return bad("finalists", finalists, ">= 1");
  if (folds < 2 || folds > 100) return bad("folds", folds, "in [2, 100]");
  if (!(fold_cell_deg > 0)) return bad("fold_cell_deg", fold_cell_deg, "> 0");
  if (!(equivalence_se >= 0)) return bad("equivalence_se", equivalence_se, ">= 0");
  if (!(tail_scales > 0)) return bad("tail_scales", tail_scales, "> 0");
  if (!(tail_fraction >= 0 && tail_fraction < 1))
    return bad("tail_fraction", tail_fraction, "in [0, 1)");
  if (!(cauchy_scales > 0)) return bad("cauchy_scales", cauchy_scales, "> 0");
  return {};
}

const Candidate* Selection::candidate(const std::string& model) const {
  for (const Candidate& c : candidates)
    if (c.model == model) return &c;
  return nullptr;
}

Result<Selection> select_model(const FitData& data, const SelectionOptions& options) {
  GONIO_TRY(options.validate());
  Search search(data, options);
  return search.run();
}

}  // namespace gonio::brdf
