# gonio::fit: the Ceres fitter of the BRDF models (fitter.h), model selection
# (model_selection.h) and the fit result JSON shared by gonio-fit and the API
# (fit_result.h); docs/fitting.md.
gonio_add_library(fit
  SOURCES src/fitter.cc src/fitter_report.cc src/fitter_starts.cc src/fitter_systematic.cc src/fitter_analytic.cc src/fitter_normal_lm.cc
          src/model_selection.cc src/cross_validation.cc src/outliers.cc
          src/fit_result.cc
  PUBLIC_DEPS gonio::brdf Ceres::ceres nlohmann_json::nlohmann_json)
