// Arbitrary bytes as what a USB3 Vision camera tells about itself before any GenICam: the
// ABRM and SBRM register images (u3v/bootstrap.h), the device info descriptor in a
// class-specific descriptor block (u3v/usb_discovery.h), and, as text, a `[camera] usb`
// selector. None may crash, hang or read out of bounds. A decoded ABRM or SBRM encodes back to
// an image that decodes to the same fields (the one field table both directions use).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <string_view>

#include "gonio/u3v/bootstrap.h"
#include "gonio/u3v/usb_discovery.h"

namespace {

namespace u3v = gonio::u3v;

bool same(const u3v::DeviceInfo& a, const u3v::DeviceInfo& b) {
  return a.gencp_version == b.gencp_version && a.manufacturer == b.manufacturer &&
         a.model == b.model && a.family == b.family && a.device_version == b.device_version &&
         a.manufacturer_info == b.manufacturer_info && a.serial_number == b.serial_number &&
         a.user_defined_name == b.user_defined_name && a.device_capability == b.device_capability &&
         a.max_response_time_ms == b.max_response_time_ms &&
         a.manifest_table_address == b.manifest_table_address && a.sbrm_address == b.sbrm_address &&
         a.device_configuration == b.device_configuration &&
         a.heartbeat_timeout_ms == b.heartbeat_timeout_ms && a.timestamp_ns == b.timestamp_ns &&
         a.timestamp_increment == b.timestamp_increment &&
         a.access_privilege == b.access_privilege &&
         a.protocol_endianness == b.protocol_endianness &&
         a.implementation_endianness == b.implementation_endianness;
}

bool same(const u3v::StreamBootstrap& a, const u3v::StreamBootstrap& b) {
  return a.u3v_version == b.u3v_version && a.u3vcp_capability == b.u3vcp_capability &&
         a.u3vcp_configuration == b.u3vcp_configuration &&
         a.max_command_transfer == b.max_command_transfer &&
         a.max_ack_transfer == b.max_ack_transfer &&
         a.num_stream_channels == b.num_stream_channels && a.sirm_address == b.sirm_address &&
         a.sirm_length == b.sirm_length && a.eirm_address == b.eirm_address &&
         a.eirm_length == b.eirm_length && a.current_speed == b.current_speed;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::span<const std::uint8_t> bytes(data, size);
  if (auto abrm = u3v::decode_abrm(bytes)) {
    auto again = u3v::decode_abrm(u3v::encode_abrm(*abrm));
    if (!again || !same(*abrm, *again)) std::abort();
  }
  if (auto sbrm = u3v::decode_sbrm(bytes)) {
    auto again = u3v::decode_sbrm(u3v::encode_sbrm(*sbrm));
    if (!again || !same(*sbrm, *again)) std::abort();
  }
  (void)u3v::parse_u3v_device_info(data, static_cast<int>(size));
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  if (auto selector = u3v::parse_usb_selector(text)) (void)selector->describe();
  return 0;
}
