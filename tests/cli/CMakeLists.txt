# The programs end to end: gonio-sim started as a process, gonio-hw driving it.
gonio_add_test(cli_gonio_sim_hw_test SOURCES gonio_sim_hw_test.cc LABEL sim DEPS gonio::common)
add_dependencies(cli_gonio_sim_hw_test gonio-sim gonio-hw)
gonio_add_test(cli_gonio_fit_test SOURCES gonio_fit_test.cc LABEL unit
               DEPS gonio::common gonio::store nlohmann_json::nlohmann_json)
add_dependencies(cli_gonio_fit_test gonio-fit)
# The camera commands of gonio-hw, against an in-process simulated camera and gonio-sim's.
gonio_add_test(cli_gonio_camera_test SOURCES gonio_camera_test.cc LABEL sim
               DEPS gonio::sim OpenCV::core OpenCV::imgcodecs)
add_dependencies(cli_gonio_camera_test gonio-sim gonio-hw)
# gonio-sim renders full frames on both cores (over a second each in the sanitiser build):
# run alone, so that the serial-line timeouts of a test beside it are not starved.
set_tests_properties(cli_gonio_camera_test PROPERTIES RUN_SERIAL TRUE)
# gonioctl check: the plan validation end to end, the program run as a process.
gonio_add_test(cli_gonioctl_check_test SOURCES gonioctl_check_test.cc LABEL unit
               DEPS gonio::common nlohmann_json::nlohmann_json)
add_dependencies(cli_gonioctl_check_test gonioctl)
# gonioctl's human output (cli/gonioctl/format.cc), without a daemon.
gonio_add_test(cli_gonioctl_format_test SOURCES gonioctl_format_test.cc LABEL unit
               DEPS gonioctl_format)
# gonioctl as a process against a fake goniod (tests/api/client_fake_daemon.h) on loopback.
gonio_add_test(cli_gonioctl_daemon_test SOURCES gonioctl_daemon_test.cc LABEL unit
               DEPS client_fake_daemon nlohmann_json::nlohmann_json)
add_dependencies(cli_gonioctl_daemon_test gonioctl)
