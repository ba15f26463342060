# gonio::brdf: BRDF models (analytic, evaluated in double and in Ceres Jets from one
# template each, composed at run time by name), MERL tables, sample files, and the Ceres
# fitter with model selection, the fit result JSON (fit_result.h), and exports of a fit (MERL,
# Mitsuba 3, pbrt-v4). Depends on gonio::common, Ceres and nlohmann-json.
gonio_add_library(brdf
  SOURCES src/parameter.cc src/specs.cc src/lambert.cc src/phong.cc src/ward.cc
          src/fresnel.cc src/cook_torrance.cc src/ashikhmin_shirley.cc src/lafortune.cc
          src/half_difference.cc src/merl.cc src/model.cc src/factory.cc
          src/sample_file.cc src/fitter.cc src/fitter_starts.cc src/fitter_analytic.cc
          src/fitter_normal_lm.cc
          src/model_selection.cc src/material_export.cc
          src/fit_result.cc
  PUBLIC_DEPS gonio::common Ceres::ceres nlohmann_json::nlohmann_json)
