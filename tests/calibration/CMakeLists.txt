# gonio::calibration: the models against the simulator's instrument and OpenCV, the
# calibrations' recovery of the simulator's build errors, and the pipeline's accuracy
# against the simulator's ground truth.
gonio_add_test(calibration_gantry_model_test SOURCES gantry_model_test.cc LABEL unit
               DEPS gonio::calibration gonio::sim Ceres::ceres)
gonio_add_test(calibration_camera_model_test SOURCES camera_model_test.cc LABEL unit
               DEPS gonio::calibration OpenCV::calib3d)
gonio_add_test(calibration_sensor_calibration_test SOURCES sensor_calibration_test.cc LABEL unit
               DEPS gonio::calibration gonio::sim)
gonio_add_test(calibration_hdr_test SOURCES hdr_test.cc LABEL unit
               DEPS gonio::calibration gonio::sim)
# The block-wise merge against the pixel-by-pixel one it replaced, bit for bit.
gonio_add_test(calibration_hdr_reference_test SOURCES hdr_reference_test.cc LABEL unit
               DEPS gonio::calibration gonio::sim)
# Its reference is compiled as the merge is, without fused multiply-adds.
set_source_files_properties(hdr_reference_test.cc PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
gonio_add_test(calibration_pixel_geometry_test SOURCES pixel_geometry_test.cc LABEL unit
               DEPS gonio::calibration gonio::sim)
gonio_add_test(calibration_white_reference_test SOURCES white_reference_test.cc LABEL unit
               DEPS gonio::calibration gonio::sim)
gonio_add_test(calibration_pipeline_test SOURCES pipeline_test.cc LABEL unit
               DEPS gonio::calibration gonio::sim)
gonio_add_test(calibration_patch_curvature_test SOURCES patch_curvature_test.cc LABEL unit
               DEPS gonio::calibration)
target_include_directories(calibration_patch_curvature_test PRIVATE
                           ${PROJECT_SOURCE_DIR}/calibration/src)
gonio_add_test(calibration_set_test SOURCES calibration_set_test.cc LABEL unit
               DEPS gonio::calibration)
# The issue's accuracy requirements through the whole chain (sensor calibration, planned
# brackets, merge, white reference, pipeline) against the simulator's truth.
gonio_add_test(calibration_accuracy_test SOURCES accuracy_test.cc LABEL unit
               DEPS gonio::calibration gonio::sim gonio::brdf)
# The geometric calibration (issue 4) against the simulated instrument in process.
gonio_add_test(calibration_chessboard_test SOURCES chessboard_test.cc LABEL unit
               DEPS gonio::calibration gonio::sim)
gonio_add_test(calibration_intrinsics_calibration_test SOURCES intrinsics_calibration_test.cc
               LABEL unit DEPS gonio::calibration gonio::sim)
gonio_add_test(calibration_gantry_calibration_test SOURCES gantry_calibration_test.cc
               LABEL unit DEPS gonio::calibration gonio::sim)
gonio_add_test(calibration_mirror_scan_test SOURCES mirror_scan_test.cc LABEL unit
               DEPS gonio::calibration gonio::sim)
# The accuracy test again with the geometry from the geometric calibration: in process, a
# geometric calibration and three chains on both cores (100 s under ASan), in a label of its
# own so that it does not load the machine under the sim label's timing-sensitive tests.
gonio_add_test(calibration_calibrated_accuracy_test SOURCES calibrated_accuracy_test.cc
               LABEL accuracy DEPS gonio::calibration gonio::sim gonio::brdf)
# The fit's total standard errors against the truth over fifty simulated measurements, each
# with its own instrument, white reference and noise (the sim label's budget).
gonio_add_test(calibration_uncertainty_coverage_test SOURCES uncertainty_coverage_test.cc
               LABEL sim DEPS gonio::calibration gonio::sim gonio::fit)
