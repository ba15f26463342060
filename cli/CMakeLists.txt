# The command-line programs. Each is a thin main over the modules' libraries.
gonio_add_program(gonio-sim SOURCES gonio_sim.cc DEPS gonio::sim CLI11::CLI11)
gonio_add_program(gonio-hw SOURCES gonio_hw.cc
                  DEPS gonio::instrument CLI11::CLI11 spdlog::spdlog fmt::fmt OpenCV::core
                       OpenCV::imgcodecs)
gonio_add_program(gonio-fit SOURCES gonio_fit.cc
                  DEPS gonio::brdf gonio::plot gonio::store CLI11::CLI11
                       nlohmann_json::nlohmann_json)

gonio_add_program(gonioctl SOURCES gonioctl.cc
                  DEPS gonio::plan gonio::instrument gonio::api CLI11::CLI11 nlohmann_json::nlohmann_json
                       fmt::fmt)
# `gonioctl check` without --config falls back to the reference configuration of the tree.
target_compile_definitions(gonioctl PRIVATE
  GONIO_DEFAULT_CONFIG="${GONIO_DATA_DIR}/examples/ref4-sim.toml")

gonio_add_program(goniod SOURCES goniod.cc
                  DEPS gonio::api gonio::engine CLI11::CLI11 spdlog::spdlog fmt::fmt)
