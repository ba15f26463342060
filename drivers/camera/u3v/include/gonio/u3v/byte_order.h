// Little-endian field access for U3V packets and registers.
//
// Every multi-byte field of USB3 Vision (prefixes, CCD, SCD, bootstrap registers, leaders
// and trailers) is little-endian (USB3 Vision 1.0.1, §5.1; ABRM "Protocol Endianness" reads
// 0xFFFFFFFF for little-endian). These helpers read and write them at a byte offset; callers
// check the length first (the parsers do, and say what was short).
#pragma once

#include <cassert>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace gonio::u3v {

template <typename T>
T load_le(std::span<const std::uint8_t> bytes, std::size_t offset) {
  assert(offset + sizeof(T) <= bytes.size());
  std::uint64_t value = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i) {
    value |= static_cast<std::uint64_t>(bytes[offset + i]) << (8 * i);
  }
  return static_cast<T>(value);
}

template <typename T>
void store_le(std::span<std::uint8_t> bytes, std::size_t offset, T value) {
  assert(offset + sizeof(T) <= bytes.size());
  const auto v = static_cast<std::uint64_t>(value);
  for (std::size_t i = 0; i < sizeof(T); ++i) {
    bytes[offset + i] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFF);
  }
}

// Appends a little-endian value to a growing packet.
template <typename T>
void append_le(std::vector<std::uint8_t>& out, T value) {
  const std::size_t at = out.size();
  out.resize(at + sizeof(T));
  store_le<T>(out, at, value);
}

// A fixed-size string register (ABRM names are 64 bytes, NUL-padded): the text up to the
// first NUL, or the whole field when it has none.
inline std::string load_string(std::span<const std::uint8_t> bytes, std::size_t offset,
                               std::size_t size) {
  assert(offset + size <= bytes.size());
  std::string text;
  for (std::size_t i = 0; i < size && bytes[offset + i] != 0; ++i) {
    text.push_back(static_cast<char>(bytes[offset + i]));
  }
  return text;
}

// Writes text NUL-padded into a field of `size` bytes, truncated to the field: a string as
// long as the field fills it without a NUL, as GenCP allows (a shorter one is terminated),
// and reads back whole through load_string.
inline void store_string(std::span<std::uint8_t> bytes, std::size_t offset, std::size_t size,
                         const std::string& text) {
  assert(offset + size <= bytes.size());
  for (std::size_t i = 0; i < size; ++i) {
    bytes[offset + i] = i < text.size() ? static_cast<std::uint8_t>(text[i]) : 0;
  }
}

}  // namespace gonio::u3v
