// The fitter's options and summaries as text: the losses' names, the options' checks and
// the summary's reports (fitter.h).
#include <fmt/format.h>

#include <cmath>

#include "gonio/brdf/fitter.h"

namespace gonio::brdf {

std::string_view to_string(FitLoss loss) {
  switch (loss) {
    case FitLoss::kLog:
      return "log";
    case FitLoss::kRelative:
      return "relative";
    case FitLoss::kCosineL2:
      return "cosine";
  }
  return "?";
}

std::string_view to_string(RobustLoss loss) {
  switch (loss) {
    case RobustLoss::kNone:
      return "none";
    case RobustLoss::kHuber:
      return "huber";
    case RobustLoss::kCauchy:
      return "cauchy";
  }
  return "?";
}

Result<FitLoss> parse_fit_loss(std::string_view name) {
  if (name == "log") return FitLoss::kLog;
  if (name == "relative") return FitLoss::kRelative;
  if (name == "cosine") return FitLoss::kCosineL2;
  return make_error(ErrorCode::kInvalidArgument,
                    "loss '{}': unknown (known: log, relative, cosine)", name);
}

Result<RobustLoss> parse_robust_loss(std::string_view name) {
  if (name == "none") return RobustLoss::kNone;
  if (name == "huber") return RobustLoss::kHuber;
  if (name == "cauchy") return RobustLoss::kCauchy;
  return make_error(ErrorCode::kInvalidArgument,
                    "robust loss '{}': unknown (known: none, huber, cauchy)", name);
}

Result<void> FitOptions::validate() const {
  auto bad = [](std::string_view name, double v, std::string_view bound) {
    return make_error(ErrorCode::kInvalidArgument, "fit option {} = {}: must be {}", name, v,
                      bound);
  };
  if (!(epsilon > 0) || !std::isfinite(epsilon)) return bad("epsilon", epsilon, "> 0");
  if (!(robust_scale > 0) || !std::isfinite(robust_scale))
    return bad("robust_scale", robust_scale, "> 0");
  if (starts < 1 || starts > 1000) return bad("starts", starts, "in [1, 1000]");
  if (refine < 1 || refine > starts) return bad("refine", refine, "in [1, starts]");
  if (max_iterations < 1) return bad("max_iterations", max_iterations, ">= 1");
  if (threads < 0) return bad("threads", threads, ">= 0");
  if (block_size < 1 || block_size > 1 << 20) return bad("block_size", block_size, "in [1, 2^20]");
  if (start_subsample < 0) return bad("start_subsample", start_subsample, ">= 0 (0: off)");
  return {};
}

std::string FitSummary::brief_report() const {
  std::string s = fmt::format("{}: {} after {} iterations, cost {:.6g} → {:.6g}, {:.3f} s\n", model,
                              termination, iterations, initial_cost, final_cost, time_s);
  for (std::size_t j = 0; j < params.size(); ++j) {
    if (covariance_ok && !stderrs_total.empty())
      s += fmt::format("  {:<20} {:>14.8g} ± {:.3g} (statistical {:.3g}, systematic {:.3g})\n",
                       names[j], params[j], stderrs_total[j], stderrs[j], stderrs_systematic[j]);
    else if (covariance_ok)
      s += fmt::format("  {:<20} {:>14.8g} ± {:.3g}\n", names[j], params[j], stderrs[j]);
    else
      s += fmt::format("  {:<20} {:>14.8g}\n", names[j], params[j]);
  }
  if (!covariance_ok) s += "  (" + covariance_message + ")\n";
  if (covariance_ok && !stderrs_total.empty())
    s += fmt::format(
        "  (± total: statistical {}, and the samples' common scale error, {:.3g} of f_r)\n",
        covariance_message, scale_sigma_rel);
  s += fmt::format("  n={} rmse={:.4g} log_rmse={:.4g} max_rel_err={:.4g} bic={:.6g}\n", metrics.n,
                   metrics.rmse, metrics.log_rmse, metrics.max_rel_err, metrics.bic);
  if (multimodal) s += "  warning: " + multimodality + "\n";
  return s;
}

std::string FitSummary::full_report() const {
  std::string s = brief_report();
  s += fmt::format("loss {} (ε = {:g}), robust {} (δ = {:g}), σ {}, {} starts, {} refined\n",
                   to_string(options.loss), options.epsilon, to_string(options.robust),
                   options.robust_scale, options.use_sigma ? "used when given" : "ignored",
                   starts.size(), options.refine);
  s += "solver: " + (solver.empty() ? std::string("Ceres") : solver) + "\n";
  s += "termination: " + message + "\n";
  for (std::size_t k = 0; k < starts.size(); ++k) {
    const FitStart& st = starts[k];
    s += fmt::format("start {:>3}: initial cost {:.6g}", k, st.initial_cost);
    if (st.refined) s += fmt::format(", refined to {:.6g}", st.final_cost);
    s += "\n";
  }
  for (const Degeneracy& d : degeneracies)
    s += "note: " + d.message + "\n";
  return s;
}

}  // namespace gonio::brdf
