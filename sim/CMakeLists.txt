# The instrument in software: device models and the servers that speak their wire protocols.
gonio_add_library(sim
  SOURCES
    src/axis_model.cc
    src/pty.cc
    src/modbus_axis_device.cc
    src/modbus_server.cc
    src/line_device.cc
    src/zaber_device.cc
    src/light_source_device.cc
    src/control_socket.cc
    src/simulator.cc
  PUBLIC_DEPS gonio::common gonio::drivers
  PRIVATE_DEPS gonio::instrument spdlog::spdlog)
# The device side of USB3 Vision (issue 3): a generic U3V device over local sockets.
target_sources(gonio_sim PRIVATE src/u3v_device.cc)
target_link_libraries(gonio_sim PUBLIC gonio::u3v)

# The simulated camera's scene renderer and sensor model (issue 3): camera_scene.h and
# sensor_model.h, independent of the USB3 Vision device side.
target_sources(gonio_sim PRIVATE src/camera_material.cc src/camera_scene.cc src/sensor_model.cc)
target_link_libraries(gonio_sim PUBLIC gonio::brdf gonio::kinematics)
