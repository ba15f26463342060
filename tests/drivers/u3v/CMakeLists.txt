# u3v: the protocol codecs (no I/O), and the control channel, stream receiver and socket
# transport against sim::U3vDevice over real SOCK_SEQPACKET sockets in a temporary folder,
# all in one process (label sim: they use sockets).
gonio_add_test(u3v_gencp_test SOURCES gencp_test.cc LABEL unit DEPS gonio::u3v)
gonio_add_test(u3v_stream_packets_test SOURCES stream_packets_test.cc LABEL unit DEPS gonio::u3v)
gonio_add_test(u3v_manifest_test SOURCES manifest_test.cc LABEL unit DEPS gonio::u3v)
gonio_add_test(u3v_bootstrap_test SOURCES bootstrap_test.cc LABEL unit DEPS gonio::u3v)
gonio_add_test(u3v_socket_transport_test SOURCES socket_transport_test.cc LABEL sim
               DEPS gonio::u3v)
gonio_add_test(u3v_control_channel_test SOURCES control_channel_test.cc LABEL sim
               DEPS gonio::u3v gonio::sim PkgConfig::LIBZIP)
gonio_add_test(u3v_stream_receiver_test SOURCES stream_receiver_test.cc LABEL sim
               DEPS gonio::u3v gonio::sim)
# The libusb backend against a fake U3V camera under umockdev. Not gonio_add_test: the test
# must run under umockdev's preload library, which fakes sysfs, /dev/bus/usb and the usbdevfs
# ioctls for this process only (in-process, no device, no privileges, nothing shared with a
# parallel run: each testbed lives in its own mkdtemp folder).
add_executable(u3v_libusb_transport_test libusb_transport_test.cc umockdev_u3v_device.cc)
target_link_libraries(u3v_libusb_transport_test PRIVATE gonio_build_flags gonio::testing
  GTest::gtest_main GTest::gmock gonio::u3v_usb PkgConfig::UMOCKDEV)
set_target_properties(u3v_libusb_transport_test PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_test(NAME u3v_libusb_transport_test
  COMMAND ${GONIO_UMOCKDEV_WRAPPER} $<TARGET_FILE:u3v_libusb_transport_test>)
set_tests_properties(u3v_libusb_transport_test PROPERTIES
  LABELS unit
  TIMEOUT ${GONIO_TEST_TIMEOUT_unit}
  ENVIRONMENT "GONIO_SOURCE_DIR=${PROJECT_SOURCE_DIR};GONIO_BIN_DIR=${CMAKE_BINARY_DIR}/bin")
# Sanitiser builds: umockdev-wrapper puts libumockdev-preload.so.0 first in LD_PRELOAD. With
# clang (CI's sanitiser configuration) the ASan runtime is linked statically into the test
# executable, so its interceptors come first anyway and forward ioctl/open to umockdev's
# through dlsym(RTLD_NEXT): nothing to do. With g++ the runtime is the shared libasan.so,
# which aborts at start-up ("ASan runtime does not come first in initial library list")
# because the preload library precedes it; verify_asan_link_order=0 skips that check, and
# interception still works since the executable's calls resolve to libasan first and libasan
# forwards to the next definition, umockdev's. Appended, so that CI's own ASAN_OPTIONS stay.
if(GONIO_SANITIZE)
  set_tests_properties(u3v_libusb_transport_test PROPERTIES
    ENVIRONMENT_MODIFICATION "ASAN_OPTIONS=string_append::verify_asan_link_order=0")
endif()
