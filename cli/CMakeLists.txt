# The command-line programs. Each is a thin main over the modules' libraries.
gonio_add_program(gonio-sim SOURCES gonio_sim.cc DEPS gonio::sim CLI11::CLI11)
gonio_add_program(gonio-hw SOURCES gonio_hw.cc
                  DEPS gonio::instrument CLI11::CLI11 spdlog::spdlog fmt::fmt OpenCV::core
                       OpenCV::imgcodecs)
gonio_add_program(gonio-fit SOURCES gonio_fit.cc
                  DEPS gonio::brdf gonio::plot gonio::store CLI11::CLI11
                       nlohmann_json::nlohmann_json)

# gonioctl (docs/gonioctl.md): its human output (format.cc) is a library of its own, so that
# tests/cli/gonioctl_format_test.cc checks it without a daemon.
add_library(gonioctl_format STATIC gonioctl/format.cc)
target_include_directories(gonioctl_format PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/gonioctl)
target_link_libraries(gonioctl_format PUBLIC nlohmann_json::nlohmann_json
                                      PRIVATE gonio_build_flags fmt::fmt)
gonio_add_program(gonioctl
                  SOURCES gonioctl/main.cc gonioctl/check.cc gonioctl/context.cc
                          gonioctl/control_commands.cc gonioctl/run_commands.cc gonioctl/watch.cc
                  DEPS gonioctl_format gonio::plan gonio::instrument gonio::api CLI11::CLI11
                       nlohmann_json::nlohmann_json fmt::fmt)
# `gonioctl check` without --config falls back to the reference configuration of the tree.
target_compile_definitions(gonioctl PRIVATE
  GONIO_DEFAULT_CONFIG="${GONIO_DATA_DIR}/examples/ref4-sim.toml")

gonio_add_program(goniod SOURCES goniod.cc
                  DEPS gonio::api gonio::engine CLI11::CLI11 spdlog::spdlog fmt::fmt)
