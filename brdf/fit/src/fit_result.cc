#include "gonio/brdf/fit_result.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace gonio::brdf {

using nlohmann::ordered_json;

ordered_json fit_result_json(const FitSummary& s) {
  ordered_json j;
  j["model"] = s.model;
  ordered_json params = ordered_json::object(), stderrs = ordered_json::object();
  for (std::size_t k = 0; k < s.params.size(); ++k) {
    params[s.names[k]] = s.params[k];
    stderrs[s.names[k]] = s.covariance_ok ? ordered_json(s.stderrs[k]) : ordered_json(nullptr);
  }
  j["params"] = params;
  j["stderr"] = stderrs;
  if (!s.covariance_ok) j["stderr_note"] = s.covariance_message;
  if (s.covariance_ok && !s.stderrs_total.empty()) {
    ordered_json sys = ordered_json::object(), total = ordered_json::object();
    for (std::size_t k = 0; k < s.params.size(); ++k) {
      sys[s.names[k]] = s.stderrs_systematic[k];
      total[s.names[k]] = s.stderrs_total[k];
    }
    j["stderr_systematic"] = sys;
    j["stderr_total"] = total;
    j["uncertainty"] = {
        {"statistical", s.covariance_message},
        {"systematic", "the samples' common scale error (sigma_sys), propagated once"},
        {"scale_sigma_rel", s.scale_sigma_rel}};
  }
  j["metrics"] = {{"n", s.metrics.n},
                  {"rmse", s.metrics.rmse},
                  {"log_rmse", s.metrics.log_rmse},
                  {"max_rel_err", s.metrics.max_rel_err},
                  {"bic", s.metrics.bic}};
  j["time_s"] = s.time_s;
  j["solver"] = s.solver;
  j["termination"] = s.termination;
  j["iterations"] = s.iterations;
  j["final_cost"] = s.final_cost;
  j["loss"] = {{"kind", std::string(to_string(s.options.loss))},
               {"epsilon", s.options.epsilon},
               {"robust", std::string(to_string(s.options.robust))},
               {"robust_scale", s.options.robust_scale}};
  if (s.multimodal) j["multimodality"] = s.multimodality;
  if (!s.degeneracies.empty()) {
    ordered_json notes = ordered_json::array();
    for (const auto& d : s.degeneracies)
      notes.push_back(d.message);
    j["notes"] = notes;
  }
  return j;
}

namespace {

ordered_json cross_validation_json(const CrossValidation& cv) {
  return {{"heldout_mean_r2", cv.heldout},
          {"heldout_se", cv.heldout_se},
          {"insample_mean_r2", cv.insample},
          {"heldout_log_rmse", cv.heldout_log_rmse}};
}

ordered_json candidate_json(const Candidate& c) {
  ordered_json j = {{"model", c.model},
                    {"level", c.level},
                    {"parameters", c.num_parameters},
                    {"bic", c.summary.metrics.bic},
                    {"log_rmse", c.summary.metrics.log_rmse}};
  if (!c.parent.empty()) j["grown_from"] = c.parent;
  j["cv"] = c.cv ? cross_validation_json(*c.cv) : ordered_json(nullptr);
  return j;
}

// Which of the down-weighted samples are listed (positions in o.down_weighted): all, or the
// kListedOutliers of the lowest weights, in index order.
std::vector<std::size_t> listed_outliers(const Outliers& o) {
  std::vector<std::size_t> k(o.down_weighted.size());
  for (std::size_t i = 0; i < k.size(); ++i)
    k[i] = i;
  if (k.size() <= kListedOutliers) return k;
  std::nth_element(k.begin(), k.begin() + static_cast<std::ptrdiff_t>(kListedOutliers), k.end(),
                   [&](std::size_t a, std::size_t b) {
                     return o.weights[a] < o.weights[b] || (o.weights[a] == o.weights[b] && a < b);
                   });
  k.resize(kListedOutliers);
  std::sort(k.begin(), k.end());
  return k;
}

// The down-weighted samples by index in the data, with their directions in degrees.
ordered_json outliers_json(const Outliers& o, const FitData* data) {
  ordered_json j = {{"robust", o.robust},
                    {"detected", o.detected},
                    {"reason", o.reason},
                    {"bulk_scale", o.bulk_scale},
                    {"tail_fraction", o.tail_fraction},
                    {"down_weighted", o.down_weighted.size()}};
  if (!o.robust) return j;
  ordered_json list = ordered_json::array();
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  const std::vector<std::size_t> listed = listed_outliers(o);
  j["listed"] = listed.size();
  for (const std::size_t k : listed) {
    const std::size_t i = o.down_weighted[k];
    ordered_json e = {{"index", i}, {"weight", o.weights[k]}};
    if (data != nullptr && i < data->size()) {
      const Vec3<double>& wi = data->wi[i];
      const Vec3<double>& wo = data->wo[i];
      e["theta_i"] = std::acos(std::clamp(wi.z, -1.0, 1.0)) * kDeg;
      e["phi_i"] = std::atan2(wi.y, wi.x) * kDeg;
      e["theta_o"] = std::acos(std::clamp(wo.z, -1.0, 1.0)) * kDeg;
      e["phi_o"] = std::atan2(wo.y, wo.x) * kDeg;
      e["brdf"] = data->f[i];
    }
    list.push_back(std::move(e));
  }
  j["samples"] = std::move(list);
  return j;
}

}  // namespace

ordered_json fit_result_json(const Selection& selection, const FitData* data) {
  ordered_json j = fit_result_json(selection.fit);
  ordered_json cands = ordered_json::array();
  for (const auto& c : selection.candidates)
    cands.push_back(candidate_json(c));
  ordered_json runner = nullptr;
  if (const Candidate* r = selection.candidate(selection.runner_up); r != nullptr)
    runner = candidate_json(*r);
  j["selection"] = {{"chosen", selection.chosen},
                    {"criterion", "held-out error (k-fold by incident direction), BIC beside it"},
                    {"runner_up", runner},
                    {"bic_choice", selection.bic_choice},
                    {"screened_on", selection.screened_on},
                    {"cross_validated_on", selection.cross_validated_on},
                    {"folds", selection.folds},
                    {"fits", selection.fits},
                    {"time_s", selection.time_s},
                    {"reason", selection.reason},
                    {"outliers", outliers_json(selection.outliers, data)},
                    {"candidates", cands}};
  return j;
}

ordered_json store_source_json(const StoreSource& source) {
  const bool relative = source.calibration_id.empty();
  return {{"file", source.file},
          {"run", source.run},
          {"units", relative ? "relative" : "sr^-1"},
          {"uuid", source.uuid},
          {"sample_id", source.sample_id},
          {"calibration_id", source.calibration_id},
          {"targets_committed", source.targets_committed},
          {"targets", source.targets},
          {"samples_left_out_rejected", source.samples_left_out_rejected}};
}

}  // namespace gonio::brdf
