# The programs end to end on the simulator: gonio-sim, goniod and gonioctl as processes
# (e2e_rig.h), and goniod killed with SIGKILL mid-sweep and restarted until its run is done.
function(gonio_e2e_test name source)
  gonio_add_test(${name} SOURCES ${source} LABEL sim
                 DEPS gonio::common gonio::store PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
                      fmt::fmt OpenCV::core OpenCV::imgcodecs)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/daemon/goniod)  # goniod_process.h
  add_dependencies(${name} goniod gonio-sim gonioctl)
endfunction()

gonio_e2e_test(e2e_goniod_sim_test goniod_sim_test.cc)
gonio_e2e_test(e2e_goniod_kill_sim_test goniod_kill_sim_test.cc)

# The main job (scripts/main-job.sh, what scripts/demo.sh runs after building): gonio-sim with a
# glossy sample, the calibration through goniod's operator waits, the adaptive sweep and the
# fit, which must land within the script's margin of the simulator's truth. The frame
# timeout of the other sim tests (tests/support/sim_config.h): the sanitiser build's simulator
# renders a full frame in more than the example's second. A script test cannot depend on
# targets: it runs the programs of the default build (scripts/test.sh builds everything).
add_test(NAME e2e_main_job_sim_test
         COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/main-job.sh --bin ${CMAKE_BINARY_DIR}/bin
                 --out ${CMAKE_CURRENT_BINARY_DIR}/main-job --camera-timeout-ms 60000)
set_tests_properties(e2e_main_job_sim_test PROPERTIES LABELS sim TIMEOUT ${GONIO_TEST_TIMEOUT_sim})
