// MERL's tabulated isotropic BRDFs (W. Matusik, H. Pfister, M. Brand and L. McMillan, "A
// data-driven reflectance model", SIGGRAPH 2003): reading, writing, evaluating, building
// one from an analytic model, and a zero-parameter component over a table.
//
// The binary format, as MERL's files and readers have it: three little-endian int32, the
// table's dimensions (90, 90, 180 for θ_h, θ_d, φ_d; MERL's reader checks only their
// product, so any order of these three numbers is accepted and 90, 90, 180 is written),
// then 3 × 90 × 90 × 180 little-endian float64: all red values, then all green, then all
// blue. Within a channel the cell for (i_h, i_d, i_p) is at (i_h · 90 + i_d) · 180 + i_p, so
// φ_d varies fastest. A stored value times the channel's scale (1/1500, 1.15/1500, 1.66/1500
// for red, green, blue) is f_r in sr⁻¹; negative stored values mark cells without data and
// evaluate to zero.
//
// The cells, in the half/difference angles of half_difference.h:
//   i_h = ⌊90 √(θ_h / (π/2))⌋: square-root spacing, so cells crowd near the specular peak;
//   i_d = ⌊90 θ_d / (π/2)⌋;
//   i_p = ⌊180 φ_d / π⌋ after adding π to a negative φ_d: by reciprocity (φ_d and φ_d + π
//   are the same pair with ω_i and ω_o swapped) half a turn of φ_d is stored;
// each clamped into its range, and φ_h is not stored (the table is isotropic). Nearest
// lookup is what MERL's reader does; trilinear lookup interpolates between cell centres in
// these index coordinates (periodic in φ_d). A table built from a function samples it at
// the cell centres, i + ½ in index coordinates, so both lookups return the sampled value
// there.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "gonio/brdf/component.h"
#include "gonio/brdf/half_difference.h"
#include "gonio/common/error.h"

namespace gonio::brdf {

class Model;

enum class MerlLookup { kNearest, kTrilinear };

class MerlTable {
 public:
  static constexpr int kThetaHCells = 90;
  static constexpr int kThetaDCells = 90;
  static constexpr int kPhiDCells = 180;
  static constexpr std::size_t kCellsPerChannel =
      std::size_t{kThetaHCells} * kThetaDCells * kPhiDCells;
  static constexpr std::array<double, 3> kChannelScale = {1.0 / 1500.0, 1.15 / 1500.0,
                                                          1.66 / 1500.0};

  // A table of zeros.
  static MerlTable zeros();
  // Reads a MERL binary file. Errors name the file and say what is wrong: missing, a
  // truncated header or table (with the sizes found and expected), dimensions other than
  // 90 × 90 × 180 (with those found), bytes after the table, a non-finite value (with its
  // channel and cell).
  static Result<MerlTable> read(const std::string& path);
  // The same from a stream that holds `size` bytes from its current position (a file's
  // size, as read() gives it); messages name `name`. The stream is read once, in order.
  static Result<MerlTable> parse(std::istream& in, std::uintmax_t size, std::string_view name);
  // Samples rgb(ω_i, ω_o) (f_r in sr⁻¹ per channel) at every cell centre with φ_h = 0.
  static MerlTable from_function(
      const std::function<std::array<double, 3>(const Vec3<double>&, const Vec3<double>&)>& rgb);

  Result<void> write(const std::string& path) const;

  // f_r in sr⁻¹ of one channel (0 red, 1 green, 2 blue); zero below the horizon.
  double eval(int channel, const Vec3<double>& wi, const Vec3<double>& wo,
              MerlLookup lookup = MerlLookup::kNearest) const;
  std::array<double, 3> eval_rgb(const Vec3<double>& wi, const Vec3<double>& wo,
                                 MerlLookup lookup = MerlLookup::kNearest) const;

  // The cell that MERL's reader uses for given angles, and the angles of a cell's centre.
  static std::array<int, 3> cell_of(const HalfDifference& angles);
  static HalfDifference cell_centre(int i_theta_h, int i_theta_d, int i_phi_d);

  // Stored (unscaled) values, as in the file.
  double stored(int channel, int i_theta_h, int i_theta_d, int i_phi_d) const {
    return data_[offset(channel, i_theta_h, i_theta_d, i_phi_d)];
  }
  void set_stored(int channel, int i_theta_h, int i_theta_d, int i_phi_d, double value) {
    data_[offset(channel, i_theta_h, i_theta_d, i_phi_d)] = value;
  }

 private:
  MerlTable() : data_(3 * kCellsPerChannel, 0.0) {}
  static std::size_t offset(int channel, int i_theta_h, int i_theta_d, int i_phi_d) {
    return std::size_t(channel) * kCellsPerChannel +
           (std::size_t(i_theta_h) * kThetaDCells + std::size_t(i_theta_d)) * kPhiDCells +
           std::size_t(i_phi_d);
  }
  double cell_value(int channel, int i_theta_h, int i_theta_d, int i_phi_d) const;

  std::vector<double> data_;  // 3 × kCellsPerChannel stored values
};

// A MERL table of an isotropic analytic model, one parameter vector per channel (or the same
// for all three). Refuses a model that is anisotropic at these parameters, with the reason:
// the format has no φ_h axis.
Result<MerlTable> merl_from_model(const Model& model, std::span<const double> params);
Result<MerlTable> merl_from_model(const Model& model, std::span<const double> red,
                                  std::span<const double> green, std::span<const double> blue);

// One channel of a table as a component without parameters, so that a measured material
// can stand wherever a Model is used (the simulator). Its Jet evaluation carries no
// derivatives, not even with respect to the directions.
class MerlModel {
 public:
  MerlModel(std::shared_ptr<const MerlTable> table, int channel,
            MerlLookup lookup = MerlLookup::kTrilinear);

  const std::string& name() const { return name_; }
  const std::vector<ParameterSpec>& parameters() const { return parameters_; }
  ComponentKind kind() const { return ComponentKind::kTabulated; }

  template <typename T, typename D = T>
  T eval(const T* /*params*/, const Vec3<D>& wi, const Vec3<D>& wo) const {
    const Vec3<double> i{value_of(wi.x), value_of(wi.y), value_of(wi.z)};
    const Vec3<double> o{value_of(wo.x), value_of(wo.y), value_of(wo.z)};
    return T(table_->eval(channel_, i, o, lookup_));
  }

  bool is_reciprocal() const { return true; }
  bool is_isotropic(const double* /*params*/) const { return true; }
  double albedo_bound(const double* /*params*/) const { return kInfinity; }
  std::vector<Degeneracy> degeneracies(const double* /*params*/) const { return {}; }
  void canonicalize(double* /*params*/) const {}
  double sort_key(const double* /*params*/) const { return 0.0; }

 private:
  std::shared_ptr<const MerlTable> table_;
  int channel_;
  MerlLookup lookup_;
  std::string name_ = "merl";
  std::vector<ParameterSpec> parameters_;
};

}  // namespace gonio::brdf
