# Test support: helpers shared by the tests (temporary folders, starting gonio-sim and
# waiting for it to be ready, stopping it by process id).
add_library(gonio_testing STATIC support/test_env.cc)
add_library(gonio::testing ALIAS gonio_testing)
target_include_directories(gonio_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(gonio_testing PUBLIC gonio::common GTest::gtest PRIVATE gonio_build_flags)
# Defaults for running a test binary by hand; CTest sets GONIO_SOURCE_DIR and GONIO_BIN_DIR.
target_compile_definitions(gonio_testing PRIVATE
  GONIO_DEFAULT_SOURCE_DIR="${PROJECT_SOURCE_DIR}" GONIO_DEFAULT_BIN_DIR="${CMAKE_BINARY_DIR}/bin")

add_subdirectory(common)
add_subdirectory(kinematics)
add_subdirectory(brdf)
add_subdirectory(genicam)
add_subdirectory(u3v)
add_subdirectory(drivers)
add_subdirectory(motion)
add_subdirectory(instrument)
add_subdirectory(calibration)
add_subdirectory(store)
add_subdirectory(plan)
add_subdirectory(engine)
add_subdirectory(api)
add_subdirectory(sim)
add_subdirectory(plot)
add_subdirectory(cli)
add_subdirectory(e2e)
