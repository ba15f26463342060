// libFuzzer target for MERL tables (brdf/merl.h): MerlTable::parse on files built from the
// input, and the table's lookups when one is accepted. A whole table is 34 992 012 bytes, far
// beyond libFuzzer's input sizes, so the first byte chooses how the input becomes a file:
//   even: the rest of the input is the file, byte for byte (headers, short files);
//   odd:  bytes 1–12 are the header, byte 13 a signed change to the file's exact length
//         (12 + 3 × 90 × 90 × 180 × 8 bytes), and the remaining bytes a pattern repeated to
//         fill the table (zeros when empty); with bit 1 set, the stream ends 8 bytes before
//         the size that parse is told (a file that shrank between its size and its read).
// Beyond never crashing, hanging or leaking, it checks the reader's and the lookups'
// promises, and aborts when one breaks: a table is accepted only from a file of exactly the
// right length with 90, 90, 180 in its header (any order) and finite values; a refusal names
// the file; in an accepted table, cells hold the file's values at their places; a nearest
// lookup is the stored value of the cell that cell_of gives times the channel's scale, or
// zero for a negative (missing) value; a trilinear lookup lies between zero and the largest
// value; and both are zero below the horizon.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <istream>
#include <limits>
#include <numbers>
#include <numeric>
#include <sstream>
#include <streambuf>
#include <string>
#include <vector>

#include "gonio/brdf/half_difference.h"
#include "gonio/brdf/merl.h"

namespace {

using gonio::brdf::MerlLookup;
using gonio::brdf::MerlTable;
using Vec = gonio::Vec3<double>;

constexpr std::size_t kHeader = 12;
constexpr std::uintmax_t kExactSize = kHeader + 3 * MerlTable::kCellsPerChannel * sizeof(double);
constexpr const char* kName = "fuzz.binary";

[[noreturn]] void broken(const char* what) {
  std::fprintf(stderr, "merl_table_fuzz: %s\n", what);
  std::abort();
}

// A stream of a header, then `length` bytes of a pattern repeated. The pattern is laid out
// once, repeated over more than one read buffer, so that each refill points into it at the
// stream position's phase without copying.
class TiledBuffer : public std::streambuf {
 public:
  TiledBuffer(const std::uint8_t* header, std::size_t header_size, const std::uint8_t* pattern,
              std::size_t pattern_size, std::uintmax_t length)
      : header_(header, header + header_size),
        period_(pattern_size == 0 ? 8 : pattern_size),
        remaining_(length) {
    tiled_.resize(kChunk + period_);
    for (std::size_t k = 0; k < tiled_.size(); ++k)
      tiled_[k] = pattern_size == 0 ? char(0) : static_cast<char>(pattern[k % pattern_size]);
    setg(header_.data(), header_.data(), header_.data() + header_.size());
  }

 protected:
  int_type underflow() override {
    if (gptr() < egptr()) return traits_type::to_int_type(*gptr());
    if (remaining_ == 0) return traits_type::eof();
    char* start = tiled_.data() + phase_;
    serve(start, kChunk);
    phase_ = (phase_ + static_cast<std::size_t>(egptr() - eback())) % period_;
    return egptr() > eback() ? traits_type::to_int_type(*gptr()) : traits_type::eof();
  }

 private:
  static constexpr std::size_t kChunk = 1 << 16;

  void serve(char* start, std::size_t n) {
    n = static_cast<std::size_t>(std::min<std::uintmax_t>(n, remaining_));
    remaining_ -= n;
    setg(start, start, start + n);
  }

  std::vector<char> header_;
  std::size_t period_;
  std::vector<char> tiled_;
  std::size_t phase_ = 0;
  std::uintmax_t remaining_;
};

double le_double(const std::uint8_t* p) {
  std::uint64_t bits = 0;
  for (int b = 7; b >= 0; --b)
    bits = (bits << 8) | p[b];
  double v;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}

// The value that starts at byte `offset` of the table data: the pattern's 8 bytes from phase
// offset mod p (zero without a pattern).
double value_at(const std::uint8_t* pattern, std::size_t pattern_size, std::uintmax_t offset) {
  if (pattern_size == 0) return 0.0;
  std::uint8_t bytes[8];
  for (std::size_t b = 0; b < 8; ++b)
    bytes[b] = pattern[static_cast<std::size_t>((offset + b) % pattern_size)];
  return le_double(bytes);
}

// Every value the table holds: value j starts at byte 8j, at phase 8j mod p of a pattern of p
// bytes, so the values are those at the multiples of gcd(8, p) below p. Each channel holds
// 1 458 000 consecutive values, far more than p, so each holds all of them.
std::vector<double> table_values(const std::uint8_t* pattern, std::size_t pattern_size) {
  if (pattern_size == 0) return {0.0};
  std::vector<double> out;
  const std::size_t step = std::gcd(pattern_size, std::size_t{8});
  for (std::size_t phase = 0; phase < pattern_size; phase += step)
    out.push_back(value_at(pattern, pattern_size, phase));
  return out;
}

// What the reader must do with a file: accept it or not.
bool acceptable(const std::uint8_t* header, std::size_t header_size, std::uintmax_t stated,
                std::uintmax_t length, const std::vector<double>& values) {
  if (header_size < kHeader || stated != kExactSize || length != stated) return false;
  std::array<std::int32_t, 3> dims{};
  for (int d = 0; d < 3; ++d) {
    std::uint32_t u = 0;
    for (int b = 3; b >= 0; --b)
      u = (u << 8) | header[4 * d + b];
    dims[d] = static_cast<std::int32_t>(u);
  }
  std::sort(dims.begin(), dims.end());
  if (dims != std::array<std::int32_t, 3>{90, 90, 180}) return false;
  return std::all_of(values.begin(), values.end(), [](double v) { return std::isfinite(v); });
}

Vec direction(std::uint16_t theta, std::uint16_t phi) {
  // θ up to 100°, so that some directions are below the horizon; φ all the way round.
  const double t = theta / 65535.0 * (100.0 / 180.0) * std::numbers::pi;
  const double p = phi / 65536.0 * 2.0 * std::numbers::pi;
  return {std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t)};
}

// Cells of every channel, chosen from the input, hold the pattern's value at their place in
// the file (channel-major, then θ_h, θ_d, φ_d).
void check_cells(const MerlTable& table, const std::uint8_t* bytes, std::size_t size) {
  for (std::size_t k = 0; k < 16; ++k) {
    const std::size_t pick = size == 0 ? k : bytes[k % size] * 131 + k * 7919;
    const int c = static_cast<int>(k % 3);
    const int ih = static_cast<int>(pick % MerlTable::kThetaHCells);
    const int id = static_cast<int>((pick / 7) % MerlTable::kThetaDCells);
    const int ip = static_cast<int>((pick / 3) % MerlTable::kPhiDCells);
    const std::uintmax_t index =
        c * MerlTable::kCellsPerChannel +
        (std::uintmax_t(ih) * MerlTable::kThetaDCells + std::uintmax_t(id)) *
            MerlTable::kPhiDCells +
        std::uintmax_t(ip);
    const double expected = value_at(bytes, size, 8 * index);
    const double got = table.stored(c, ih, id, ip);
    if (std::memcmp(&expected, &got, sizeof got) != 0)
      broken("a cell does not hold the file's value at its place");
  }
}

void check_lookups(const MerlTable& table, const std::uint8_t* bytes, std::size_t size,
                   const std::vector<double>& values) {
  const double largest = *std::max_element(values.begin(), values.end());  // in every channel
  std::vector<std::pair<Vec, Vec>> pairs = {{{0, 0, 1}, {0, 0, 1}},
                                            {{0.6, 0, 0.8}, {-0.6, 0, 0.8}},
                                            {{0.6, 0, 0.8}, {0.6, 0, 0.8}},
                                            {{1, 0, 0}, {0, 1, 0}}};
  const auto u16 = [&](std::size_t k) {
    return static_cast<std::uint16_t>(bytes[k % size] | (bytes[(k + 1) % size] << 8));
  };
  for (std::size_t k = 0; size > 0 && k < std::min<std::size_t>(size, 64); k += 8)
    pairs.emplace_back(direction(u16(k), u16(k + 2)), direction(u16(k + 4), u16(k + 6)));
  for (const auto& [wi, wo] : pairs) {
    const bool above = wi.z > 0.0 && wo.z > 0.0;
    const auto cell = MerlTable::cell_of(gonio::brdf::to_half_difference(wi, wo));
    if (cell[0] < 0 || cell[0] >= MerlTable::kThetaHCells || cell[1] < 0 ||
        cell[1] >= MerlTable::kThetaDCells || cell[2] < 0 || cell[2] >= MerlTable::kPhiDCells)
      broken("cell_of gives a cell outside the table");
    for (int c = 0; c < 3; ++c) {
      const double scale = MerlTable::kChannelScale[c];
      const double nearest = table.eval(c, wi, wo, MerlLookup::kNearest);
      const double trilinear = table.eval(c, wi, wo, MerlLookup::kTrilinear);
      if (!above) {
        if (nearest != 0.0 || trilinear != 0.0) broken("a lookup below the horizon is not zero");
        continue;
      }
      const double expected = std::max(0.0, table.stored(c, cell[0], cell[1], cell[2])) * scale;
      if (nearest != expected) broken("a nearest lookup is not its cell's scaled value");
      // Eight weighted terms, each rounded: a few units in the last place over the largest
      // value, relative or (for subnormal values) absolute.
      const double top = std::max(0.0, largest) * scale;
      const double slack = top * 1e-12 + 8 * std::numeric_limits<double>::denorm_min();
      if (!(trilinear >= 0.0 && trilinear <= top + slack))
        broken("a trilinear lookup lies outside zero and the channel's largest value");
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const bool expanded = (data[0] & 1) != 0 && size >= 1 + kHeader + 1;
  const std::uint8_t* header = data + 1;
  std::size_t header_size = expanded ? kHeader : size - 1;
  const std::uint8_t* pattern = expanded ? data + 1 + kHeader + 1 : nullptr;
  const std::size_t pattern_size = expanded ? size - (1 + kHeader + 1) : 0;
  std::uintmax_t stated = header_size;
  std::uintmax_t length = header_size;
  if (expanded) {
    stated = static_cast<std::uintmax_t>(static_cast<std::intmax_t>(kExactSize) +
                                         static_cast<std::int8_t>(data[1 + kHeader]));
    length = (data[0] & 2) != 0 ? stated - 8 : stated;
  }
  TiledBuffer buffer(header, header_size, pattern, pattern_size, length - header_size);
  std::istream in(&buffer);
  auto table = MerlTable::parse(in, stated, kName);
  // A raw input shorter than a whole table (always, at libFuzzer's sizes) must be refused.
  const std::vector<double> values = table_values(pattern, pattern_size);
  const bool should = expanded && acceptable(header, header_size, stated, length, values);
  if ((expanded || length < kExactSize) && bool(table) != should)
    broken(should ? "a good table is refused" : "a bad file is accepted");
  if (!table) {
    if (table.error().message.find(kName) == std::string::npos)
      broken("a refusal does not name the file");
    return 0;
  }
  check_cells(*table, pattern, pattern_size);
  check_lookups(*table, pattern, pattern_size, values);
  return 0;
}
