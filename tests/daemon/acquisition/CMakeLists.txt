# Capture over gonio-sim's camera and light source, the gantry moved over its buses.
gonio_add_test(calibration_capture_sim_test SOURCES capture_sim_test.cc LABEL sim
               DEPS gonio::acquisition gonio::instrument gonio::sim)
add_dependencies(calibration_capture_sim_test gonio-sim)
# The calibration procedures over gonio-sim's devices, then a sample measured with the result.
gonio_add_test(calibration_procedure_sim_test SOURCES procedure_sim_test.cc LABEL sim
               DEPS gonio::acquisition gonio::instrument gonio::sim)
add_dependencies(calibration_procedure_sim_test gonio-sim)
# chain_truth.h: the simulator's chain as the calibration tests know it.
target_include_directories(calibration_procedure_sim_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/calibration)
# The white standard's certificate: gonio-sim's standard at R = 0.95, the sample's albedo
# measured with and without the certificate stated.
gonio_add_test(calibration_white_certificate_sim_test SOURCES white_certificate_sim_test.cc
               LABEL sim DEPS gonio::acquisition gonio::instrument gonio::sim gonio::sim_truth)
add_dependencies(calibration_white_certificate_sim_test gonio-sim)
