// Arbitrary bytes as a Modbus register map (drivers/modbus/register_map.h, the TOML files of
// drivers/modbus/maps/ that say where a drive keeps its position, speed, control and status
// words): TOML parsing, then every check of the map. None may crash or hang; a refusal says
// what is wrong. A map that is accepted answers for every quantity it is asked about, finds
// each of its registers by each of the register's addresses, and reads back what it writes
// into a register (a value every register type holds).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>
#include <vector>

#include "gonio/common/toml_reader.h"
#include "gonio/drivers/register_map.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto doc = gonio::TomlTable::parse_string(text, "fuzz.toml");
  if (!doc) {
    if (doc.error().message.empty()) std::abort();
    return 0;
  }
  auto map = gonio::drivers::RegisterMap::parse(*doc);
  if (!map) {
    if (map.error().message.empty()) std::abort();
    return 0;
  }
  (void)map->name();
  (void)map->profile();
  for (int q = 0; q <= static_cast<int>(gonio::drivers::Quantity::kOperatingCurrent); ++q)
    (void)map->find(static_cast<gonio::drivers::Quantity>(q));
  for (const gonio::drivers::Register& r : map->registers()) {
    for (int w = 0; w < r.words(); ++w) {
      const gonio::drivers::Register* found =
          map->at_address(static_cast<std::uint16_t>(r.address + w));
      if (found == nullptr || found->address != r.address) std::abort();
    }
    const std::vector<std::uint16_t> words = map->encode(r, 12345);
    if (static_cast<int>(words.size()) != r.words() || map->decode(r, words.data()) != 12345)
      std::abort();
  }
  (void)map->fault_text(0x66);
  return 0;
}
