# u3v_usb: the libusb backend of the U3V Transport (discovery of class 0xEF/0x05 interfaces,
# LibusbTransport on their bulk endpoints). It needs only transport.h of the protocol side.
gonio_add_library(u3v_usb
  SOURCES
    src/usb_discovery.cc
    src/libusb_transport.cc
  PUBLIC_DEPS gonio::common
  PRIVATE_DEPS PkgConfig::LIBUSB)
