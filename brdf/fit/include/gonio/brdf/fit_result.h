// The fit result JSON (docs/reference.md §5.3) as gonio-fit writes it and goniod's API serves it
// (docs/api.md, `export?format=fit`): one writer for both, so the two never drift.
//
//   {"model", "params": {name: value}, "stderr": {name: σ | null}, ["stderr_note"],
//    ["stderr_systematic": {name: σ}, "stderr_total": {name: σ}, "uncertainty":
//    {"statistical", "systematic", "scale_sigma_rel"}] (samples with sigma_sys), "metrics": {"n",
//    "rmse", "log_rmse", "max_rel_err", "bic"}, "time_s", "termination", "iterations",
//    "final_cost", "loss": {"kind", "epsilon", "robust", "robust_scale"},
//    ["multimodality"], ["notes"], ["selection": {"chosen", "criterion", "runner_up",
//    "bic_choice", "screened_on", "cross_validated_on", "folds", "fits", "time_s", "reason",
//    "outliers": {"robust", "detected", "reason", "bulk_scale", "tail_fraction",
//    "down_weighted", ["listed", "samples": [{"index", "weight", "theta_i", "phi_i", "theta_o",
//    "phi_o", "brdf"}]]}, "candidates": [{"model", "level", "parameters", "bic", "log_rmse",
//    ["grown_from"], "cv": null | {"heldout_mean_r2", "heldout_se", "insample_mean_r2",
//    "heldout_log_rmse"}}]}]}
//
// and then where the samples came from, which the caller adds: "samples" (a file name) or
// "store" (store_source_json). Keys keep this order (nlohmann::ordered_json), so the text
// of a result is stable.
#pragma once

#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "gonio/brdf/fitter.h"
#include "gonio/brdf/model_selection.h"

namespace gonio::brdf {

// The result of one fit.
nlohmann::ordered_json fit_result_json(const FitSummary& summary);
// The result of `--model auto`: the chosen fit's result and "selection" (model_selection.h:
// the choice, the runner-up, BIC's choice, the reasons, the outliers, and each candidate's
// screening BIC and, for the finalists, its cross-validation). With the data the selection
// ran on, the down-weighted samples are listed with their directions and values; without,
// by index only. At most kListedOutliers are listed, those of the lowest weights, in index
// order; "listed" says how many ("down_weighted" counts them all; gonio-fit --outliers FILE
// writes them all as a sample file).
inline constexpr std::size_t kListedOutliers = 1000;
nlohmann::ordered_json fit_result_json(const Selection& selection, const FitData* data = nullptr);

// A run of goniod's store as the source of a fit's samples ("store" in the result).
struct StoreSource {
  std::string file;  // the store file
  std::int64_t run = 0;
  std::string uuid;
  std::string sample_id;
  std::string calibration_id;  // empty: uncalibrated, the values are relative
  int targets_committed = 0;
  int targets = 0;
  std::size_t samples_left_out_rejected = 0;
};
// {"file", "run", "units" ("sr^-1" or "relative"), "uuid", "sample_id", "calibration_id",
//  "targets_committed", "targets", "samples_left_out_rejected"}
nlohmann::ordered_json store_source_json(const StoreSource& source);

}  // namespace gonio::brdf
