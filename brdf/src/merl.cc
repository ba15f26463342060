#include "gonio/brdf/merl.h"

#include <algorithm>
#include <bit>
#include <cassert>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <istream>
#include <numbers>

#include "gonio/brdf/model.h"

namespace gonio::brdf {
namespace {

constexpr double kHalfPi = 0.5 * std::numbers::pi;
constexpr std::size_t kHeaderBytes = 3 * sizeof(std::int32_t);
constexpr std::size_t kDataBytes = 3 * MerlTable::kCellsPerChannel * sizeof(double);
constexpr const char* kChannelNames[] = {"red", "green", "blue"};

// The file is little-endian; swap on a big-endian host.
template <typename U>
U from_little_endian(U value) {
  if constexpr (std::endian::native == std::endian::big) {
    U swapped = 0;
    for (std::size_t b = 0; b < sizeof(U); ++b) {
      swapped = static_cast<U>((swapped << 8) | ((value >> (8 * b)) & 0xFF));
    }
    return swapped;
  }
  return value;
}

void swap_doubles_if_big_endian(std::vector<double>* data) {
  if constexpr (std::endian::native == std::endian::big) {
    for (double& v : *data) {
      v = std::bit_cast<double>(from_little_endian(std::bit_cast<std::uint64_t>(v)));
    }
  }
}

int clamp_index(double index, int cells) {
  if (!(index > 0.0)) return 0;  // also NaN
  return std::min(static_cast<int>(index), cells - 1);
}

// Index coordinates u for the trilinear lookup: cell i's centre is at u = i.
double theta_h_coordinate(double theta_h) {
  return std::sqrt(std::max(theta_h, 0.0) / kHalfPi) * MerlTable::kThetaHCells - 0.5;
}
double theta_d_coordinate(double theta_d) {
  return theta_d / kHalfPi * MerlTable::kThetaDCells - 0.5;
}
double folded_phi_d(double phi_d) {
  return phi_d < 0.0 ? phi_d + std::numbers::pi : phi_d;
}

}  // namespace

MerlTable MerlTable::zeros() {
  return MerlTable();
}

Result<MerlTable> MerlTable::read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return make_error(ErrorCode::kIo, "MERL table {}: cannot open: {}", path, std::strerror(errno));
  }
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) {
    return make_error(ErrorCode::kIo, "MERL table {}: cannot get its size: {}", path, ec.message());
  }
  return parse(in, size, path);
}

Result<MerlTable> MerlTable::parse(std::istream& in, std::uintmax_t size, std::string_view name) {
  std::int32_t dims[3] = {0, 0, 0};
  in.read(reinterpret_cast<char*>(dims), kHeaderBytes);
  if (static_cast<std::size_t>(in.gcount()) != kHeaderBytes) {
    return make_error(ErrorCode::kInvalidArgument,
                      "MERL table {}: truncated: {} bytes, shorter than the {}-byte header", name,
                      in.gcount(), kHeaderBytes);
  }
  for (std::int32_t& d : dims) {
    d = static_cast<std::int32_t>(from_little_endian(static_cast<std::uint32_t>(d)));
  }
  std::int32_t sorted[3] = {dims[0], dims[1], dims[2]};
  std::sort(sorted, sorted + 3);
  if (sorted[0] != 90 || sorted[1] != 90 || sorted[2] != 180) {
    return make_error(ErrorCode::kInvalidArgument,
                      "MERL table {}: dimensions {} x {} x {}, expected 90 x 90 x 180 "
                      "(theta_h, theta_d, phi_d)",
                      name, dims[0], dims[1], dims[2]);
  }
  // The header was read whole, so size >= kHeaderBytes unless the stated size is wrong.
  const std::uintmax_t data_bytes = size < kHeaderBytes ? 0 : size - kHeaderBytes;
  if (data_bytes < kDataBytes) {
    return make_error(ErrorCode::kInvalidArgument,
                      "MERL table {}: truncated: {} bytes of table data, expected {} "
                      "(3 x 90 x 90 x 180 doubles)",
                      name, data_bytes, kDataBytes);
  }
  if (data_bytes > kDataBytes) {
    return make_error(ErrorCode::kInvalidArgument,
                      "MERL table {}: {} unexpected bytes after the 3 x 90 x 90 x 180 doubles",
                      name, data_bytes - kDataBytes);
  }
  MerlTable table;
  in.read(reinterpret_cast<char*>(table.data_.data()), kDataBytes);
  if (static_cast<std::size_t>(in.gcount()) != kDataBytes) {
    return make_error(ErrorCode::kIo, "MERL table {}: read {} of {} bytes of table data", name,
                      in.gcount(), kDataBytes);
  }
  swap_doubles_if_big_endian(&table.data_);
  const auto bad = std::find_if(table.data_.begin(), table.data_.end(),
                                [](double v) { return !std::isfinite(v); });
  if (bad != table.data_.end()) {
    const std::size_t i = static_cast<std::size_t>(bad - table.data_.begin());
    const std::size_t cell = i % kCellsPerChannel;
    return make_error(ErrorCode::kInvalidArgument,
                      "MERL table {}: non-finite value {} in the {} channel at theta_h index "
                      "{}, theta_d index {}, phi_d index {}",
                      name, *bad, kChannelNames[i / kCellsPerChannel],
                      cell / (kThetaDCells * kPhiDCells), (cell / kPhiDCells) % kThetaDCells,
                      cell % kPhiDCells);
  }
  return table;
}

Result<void> MerlTable::write(const std::string& path) const {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) {
    return make_error(ErrorCode::kIo, "MERL table {}: cannot create: {}", path,
                      std::strerror(errno));
  }
  std::int32_t dims[3] = {kThetaHCells, kThetaDCells, kPhiDCells};
  for (std::int32_t& d : dims) {
    d = static_cast<std::int32_t>(from_little_endian(static_cast<std::uint32_t>(d)));
  }
  out.write(reinterpret_cast<const char*>(dims), kHeaderBytes);
  if constexpr (std::endian::native == std::endian::big) {
    std::vector<double> copy = data_;
    swap_doubles_if_big_endian(&copy);
    out.write(reinterpret_cast<const char*>(copy.data()), kDataBytes);
  } else {
    out.write(reinterpret_cast<const char*>(data_.data()), kDataBytes);
  }
  out.close();
  if (!out) return make_error(ErrorCode::kIo, "MERL table {}: write failed", path);
  return {};
}

MerlTable MerlTable::from_function(
    const std::function<std::array<double, 3>(const Vec3<double>&, const Vec3<double>&)>& rgb) {
  // A centre with a direction below the horizon (near θ = 90°) is sampled 1e-3 above it, so
  // that nearest lookups close to grazing find the function's value there, not zero.
  const auto lift = [](Vec3<double> v) {
    if (v.z >= 1e-3) return v;
    const double s = std::sqrt((1.0 - 1e-6) / (v.x * v.x + v.y * v.y));
    return Vec3<double>{v.x * s, v.y * s, 1e-3};
  };
  MerlTable table;
  for (int ih = 0; ih < kThetaHCells; ++ih) {
    for (int id = 0; id < kThetaDCells; ++id) {
      for (int ip = 0; ip < kPhiDCells; ++ip) {
        const auto [wi, wo] = from_half_difference(cell_centre(ih, id, ip));
        const std::array<double, 3> value = rgb(lift(wi), lift(wo));
        for (int c = 0; c < 3; ++c)
          table.set_stored(c, ih, id, ip, value[c] / kChannelScale[c]);
      }
    }
  }
  return table;
}

std::array<int, 3> MerlTable::cell_of(const HalfDifference& a) {
  const int ih = a.theta_h <= 0.0
                     ? 0
                     : clamp_index(std::sqrt(a.theta_h / kHalfPi) * kThetaHCells, kThetaHCells);
  const int id = clamp_index(a.theta_d / kHalfPi * kThetaDCells, kThetaDCells);
  const int ip = clamp_index(folded_phi_d(a.phi_d) / std::numbers::pi * kPhiDCells, kPhiDCells);
  return {ih, id, ip};
}

HalfDifference MerlTable::cell_centre(int i_theta_h, int i_theta_d, int i_phi_d) {
  const double u = (i_theta_h + 0.5) / kThetaHCells;
  HalfDifference a;
  a.theta_h = kHalfPi * u * u;
  a.phi_h = 0.0;
  a.theta_d = (i_theta_d + 0.5) / kThetaDCells * kHalfPi;
  a.phi_d = (i_phi_d + 0.5) / kPhiDCells * std::numbers::pi;
  return a;
}

double MerlTable::cell_value(int channel, int i_theta_h, int i_theta_d, int i_phi_d) const {
  return std::max(0.0, stored(channel, i_theta_h, i_theta_d, i_phi_d)) * kChannelScale[channel];
}

double MerlTable::eval(int channel, const Vec3<double>& wi, const Vec3<double>& wo,
                       MerlLookup lookup) const {
  assert(channel >= 0 && channel < 3);
  if (!(wi.z > 0.0 && wo.z > 0.0)) return 0.0;
  const HalfDifference a = to_half_difference(wi, wo);
  if (lookup == MerlLookup::kNearest) {
    const auto [ih, id, ip] = cell_of(a);
    return cell_value(channel, ih, id, ip);
  }
  const double uh = std::clamp(theta_h_coordinate(a.theta_h), 0.0, kThetaHCells - 1.0);
  const double ud = std::clamp(theta_d_coordinate(a.theta_d), 0.0, kThetaDCells - 1.0);
  const double up = folded_phi_d(a.phi_d) / std::numbers::pi * kPhiDCells - 0.5;
  const int ih0 = std::min(static_cast<int>(uh), kThetaHCells - 2);
  const int id0 = std::min(static_cast<int>(ud), kThetaDCells - 2);
  const double fp = std::floor(up);
  const int ip0 = (static_cast<int>(fp) + kPhiDCells) % kPhiDCells;  // φ_d is periodic in π
  const int ip1 = (ip0 + 1) % kPhiDCells;
  const double th = uh - ih0;
  const double td = ud - id0;
  const double tp = up - fp;
  double result = 0.0;
  for (int bh = 0; bh < 2; ++bh) {
    for (int bd = 0; bd < 2; ++bd) {
      for (int bp = 0; bp < 2; ++bp) {
        const double w = (bh ? th : 1.0 - th) * (bd ? td : 1.0 - td) * (bp ? tp : 1.0 - tp);
        if (w == 0.0) continue;
        result += w * cell_value(channel, ih0 + bh, id0 + bd, bp ? ip1 : ip0);
      }
    }
  }
  return result;
}

std::array<double, 3> MerlTable::eval_rgb(const Vec3<double>& wi, const Vec3<double>& wo,
                                          MerlLookup lookup) const {
  return {eval(0, wi, wo, lookup), eval(1, wi, wo, lookup), eval(2, wi, wo, lookup)};
}

Result<MerlTable> merl_from_model(const Model& model, std::span<const double> params) {
  return merl_from_model(model, params, params, params);
}

Result<MerlTable> merl_from_model(const Model& model, std::span<const double> red,
                                  std::span<const double> green, std::span<const double> blue) {
  const std::span<const double> channels[3] = {red, green, blue};
  for (int c = 0; c < 3; ++c) {
    if (auto ok = model.check_parameters(channels[c]); !ok) {
      return make_error(std::move(ok).error().with_context(
          fmt::format("MERL table of {} ({} channel)", model.name(), kChannelNames[c])));
    }
    if (!model.is_isotropic(channels[c].data())) {
      return make_error(ErrorCode::kInvalidArgument,
                        "MERL table of {}: the model is anisotropic at the {} channel's "
                        "parameters, and a MERL table is isotropic (it has no phi_h axis)",
                        model.name(), kChannelNames[c]);
    }
  }
  return MerlTable::from_function([&](const Vec3<double>& wi, const Vec3<double>& wo) {
    return std::array<double, 3>{model.eval(red.data(), wi, wo), model.eval(green.data(), wi, wo),
                                 model.eval(blue.data(), wi, wo)};
  });
}

MerlModel::MerlModel(std::shared_ptr<const MerlTable> table, int channel, MerlLookup lookup)
    : table_(std::move(table)), channel_(channel), lookup_(lookup) {
  assert(table_ != nullptr && channel_ >= 0 && channel_ < 3);
}

}  // namespace gonio::brdf
