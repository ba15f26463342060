gonio_add_test(instrument_config_test SOURCES instrument_config_test.cc LABEL unit
               DEPS gonio::instrument)
gonio_add_test(instrument_device_factory_test SOURCES device_factory_test.cc LABEL unit
               DEPS gonio::instrument)
gonio_add_test(instrument_test SOURCES instrument_test.cc LABEL sim
               DEPS gonio::instrument gonio::sim)
gonio_add_test(instrument_camera_config_test SOURCES camera_config_test.cc LABEL sim
               DEPS gonio::instrument gonio::sim)
