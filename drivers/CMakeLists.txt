# Device drivers: axes (Modbus, Zaber ASCII), the SCPI light source and the byte streams
# under the serial ones (libserialport for real ports, termios for pseudo-terminals).
gonio_add_library(drivers
  SOURCES
    src/register_map.cc
    src/modbus_bus.cc
    src/modbus_axis.cc
    src/axis_profiles.cc
    src/serial_port.cc
    src/serial_port_termios.cc
    src/serial_port_libserialport.cc
    src/zaber_protocol.cc
    src/zaber_axis.cc
    src/scpi_protocol.cc
    src/light_source.cc
    src/camera.cc
    src/gencp_port.cc
    src/u3v_camera.cc
    src/camera_config.cc
  PUBLIC_DEPS gonio::common gonio::u3v
  PRIVATE_DEPS PkgConfig::MODBUS PkgConfig::SERIALPORT spdlog::spdlog gonio::u3v_usb
               gonio::genicam)
target_compile_definitions(gonio_drivers PRIVATE GONIO_MAPS_DIR="${PROJECT_SOURCE_DIR}/drivers/maps")
install(DIRECTORY maps/ DESTINATION share/gonio/maps)
