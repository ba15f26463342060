# The fitter, model selection and the fit result JSON.
gonio_add_test(brdf_fitter_test SOURCES fitter_test.cc LABEL unit DEPS gonio::fit)
# Fourteen cases of seconds each (a minute and more under the sanitizers), 7 shards, with a
# label and budget of their own (scripts/test.sh): about 25 s in the gcc build, 300 s of the
# two cores under ASan, which the unit label's 300 s could not hold beside the rest.
gonio_add_test(brdf_model_selection_test SOURCES model_selection_test.cc LABEL selection
               DEPS gonio::fit gonio_brdf_testing SHARDS 7)
gonio_add_test(api_fit_result_test SOURCES fit_result_test.cc LABEL unit DEPS gonio::fit)
add_dependencies(api_fit_result_test gonio-fit)

# The fitter's hand-written Jacobian (checked by ceres::GradientChecker and against the Jets)
# and its normal-equations Levenberg-Marquardt (against Ceres); internal headers of fit/src.
gonio_add_test(brdf_fitter_analytic_test SOURCES fitter_analytic_test.cc LABEL unit
               DEPS gonio::fit)
target_include_directories(brdf_fitter_analytic_test PRIVATE ${PROJECT_SOURCE_DIR}/brdf/fit/src)
