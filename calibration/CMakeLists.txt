add_subdirectory(options)

# gonio::calibration: from pixels to BRDF samples — the camera and gantry models, the
# geometric and radiometric calibrations, HDR capture and the pixel pipeline (issue 4).
gonio_add_library(calibration
  SOURCES
    src/bracket_planner.cc
    src/calibration_set.cc
    src/calibration_set_json.cc
    src/camera_model.cc
    src/chessboard.cc
    src/gantry_calibration.cc
    src/gantry_model.cc
    src/hdr.cc
    src/intrinsics_calibration.cc
    src/masked_least_squares.cc
    src/mirror_scan.cc
    src/patch_curvature.cc
    src/pipeline.cc
    src/pixel_geometry.cc
    src/sensor_calibration.cc
    src/white_reference.cc
  PUBLIC_DEPS gonio::common gonio::bracket_options gonio::kinematics gonio::brdf
              nlohmann_json::nlohmann_json
  PRIVATE_DEPS Ceres::ceres OpenCV::core OpenCV::calib3d OpenCV::imgproc)

# The HDR merge's loops over blocks of pixels are written to be vectorised (hdr.cc). GCC 12 at
# -O2 vectorises only loops of a known trip count, and with -ftrapping-math (its default) it
# does not turn a select of comparisons into vector code; the merge never reads the
# floating-point exception flags, and neither option changes a result. -ffp-contract=off (for
# both compilers) keeps every multiply and add separate, so that the result is the same bit
# for bit with or without FMA, vectorised or not (tests/calibration/hdr_reference_test.cc).
set_source_files_properties(src/hdr.cc PROPERTIES COMPILE_OPTIONS
  "-ffp-contract=off;$<$<CXX_COMPILER_ID:GNU>:-fvect-cost-model=dynamic;-fno-trapping-math>")
