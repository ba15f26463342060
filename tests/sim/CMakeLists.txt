gonio_add_test(sim_axis_model_test SOURCES axis_model_test.cc LABEL unit DEPS gonio::sim)
gonio_add_test(sim_modbus_server_test SOURCES modbus_server_test.cc LABEL sim
               DEPS gonio::sim gonio::drivers)
gonio_add_test(sim_camera_scene_test SOURCES camera_scene_test.cc LABEL unit
               DEPS gonio::sim gonio::kinematics gonio::brdf)
gonio_add_test(sim_sensor_model_test SOURCES sensor_model_test.cc LABEL unit DEPS gonio::sim)
