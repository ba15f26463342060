# Every dependency is a Debian 12 package; scripts/install-deps.sh installs them.
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(tl-expected REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Ceres REQUIRED)
pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET libmodbus>=3.1.6)
pkg_check_modules(SERIALPORT REQUIRED IMPORTED_TARGET libserialport>=0.1.1)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0>=1.0.26)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip>=1.7)
# The durable store (store/): STRICT tables need SQLite 3.37.
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3>=3.37)
# The daemon's HTTP server and gonioctl's client (header plus library, Debian's libcpp-httplib-dev).
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib>=0.11)
find_package(pugixml REQUIRED)
# PNG files (common/src/png.cc: libpng; zlib for the test's own PNG reader).
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)
# SHA-256 of frame files and plans (common/src/sha256.cc).
pkg_check_modules(NETTLE REQUIRED IMPORTED_TARGET nettle>=3.7)

# OpenCV from Debian's split packages, which ship neither OpenCVConfig.cmake nor opencv4.pc
# (both come with the libopencv-dev meta package): one imported target per module,
# OpenCV::core, OpenCV::imgproc, OpenCV::imgcodecs, OpenCV::calib3d.
find_path(GONIO_OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
foreach(module core imgproc imgcodecs calib3d)
  find_library(GONIO_OPENCV_${module}_LIBRARY opencv_${module} REQUIRED)
  add_library(OpenCV::${module} UNKNOWN IMPORTED)
  set_target_properties(OpenCV::${module} PROPERTIES
    IMPORTED_LOCATION ${GONIO_OPENCV_${module}_LIBRARY}
    INTERFACE_INCLUDE_DIRECTORIES ${GONIO_OPENCV_INCLUDE_DIR})
endforeach()
set_target_properties(OpenCV::imgproc OpenCV::imgcodecs OpenCV::calib3d PROPERTIES
  INTERFACE_LINK_LIBRARIES OpenCV::core)

if(GONIO_BUILD_TESTS)
  find_package(GTest REQUIRED)
  # The libusb backend's test runs under umockdev (its preload library fakes usbfs).
  pkg_check_modules(UMOCKDEV REQUIRED IMPORTED_TARGET umockdev-1.0>=0.17)
  find_program(GONIO_UMOCKDEV_WRAPPER umockdev-wrapper REQUIRED)
  find_program(GONIO_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
endif()

# ceres/jet.h alone (with Eigen), for the BRDF models' automatic differentiation: the Jet is
# header-only, so a library that evaluates models in Jets need not link the solver.
add_library(gonio_ceres_jet INTERFACE)
get_target_property(_gonio_ceres_includes Ceres::ceres INTERFACE_INCLUDE_DIRECTORIES)
target_include_directories(gonio_ceres_jet SYSTEM INTERFACE ${_gonio_ceres_includes})
target_link_libraries(gonio_ceres_jet INTERFACE Eigen3::Eigen)
