# goniod's run engine (docs/daemon.md): its pieces without devices (unit), and the engine
# against gonio-sim over its real transports (sim): runs, pause and resume, abort, the
# emergency stop, suspenders, restart, operator waits; the whole calibration through the
# operator waits.
gonio_add_test(engine_unit_test SOURCES unit_test.cc LABEL unit DEPS gonio::engine)
target_include_directories(engine_unit_test PRIVATE ${PROJECT_SOURCE_DIR}/daemon/engine/src)
target_link_libraries(engine_unit_test PRIVATE spdlog::spdlog fmt::fmt)
foreach(name run pause suspender restart operator bus_faults references roi truth)
  gonio_add_test(engine_${name}_test SOURCES ${name}_test.cc LABEL sim
                 DEPS gonio::engine gonio::instrument gonio::sim_truth OpenCV::core OpenCV::imgcodecs)
  add_dependencies(engine_${name}_test gonio-sim)
endforeach()
gonio_add_test(engine_calibrate_test SOURCES calibrate_test.cc LABEL sim
               DEPS gonio::engine gonio::instrument gonio::sim_truth)
add_dependencies(engine_calibrate_test gonio-sim)
gonio_add_test(engine_adaptive_test SOURCES adaptive_test.cc LABEL sim
               DEPS gonio::engine gonio::instrument gonio::sim_truth)
target_include_directories(engine_adaptive_test PRIVATE ${PROJECT_SOURCE_DIR}/daemon/engine/src)
add_dependencies(engine_adaptive_test gonio-sim)
