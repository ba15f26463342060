// MERL tables: the half/difference angles, the cell indexing of MERL's reader, the file
// layout written and read back byte for byte, clear errors naming the file for truncated,
// wrong-dimension and corrupt files, and a table generated from an analytic isotropic model
// that evaluates back close to the model.
#include "gonio/brdf/merl.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>

#include "brdf_test_util.h"
#include "gonio/brdf/factory.h"
#include "test_env.h"

namespace gonio::brdf::testing {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr std::size_t kHeader = 12;
constexpr std::size_t kData = 3 * MerlTable::kCellsPerChannel * 8;

double norm3(const V3& v) {
  return std::sqrt(dot(v, v));
}

TEST(HalfDifference, RoundTripsAndKnownConfigurations) {
  std::mt19937_64 rng(15);
  for (int k = 0; k < 2000; ++k) {
    const V3 wi = random_direction(rng, 89.9), wo = random_direction(rng, 89.9);
    const HalfDifference a = to_half_difference(wi, wo);
    const auto [wi2, wo2] = from_half_difference(a);
    ASSERT_LT(norm3(wi2 - wi), 1e-12);
    ASSERT_LT(norm3(wo2 - wo), 1e-12);
    // θ_d is the angle between ω_i and ĥ; swapping the directions turns φ_d by π.
    const V3 s = wi + wo;
    EXPECT_NEAR(std::cos(a.theta_d), dot(wi, s) / norm3(s), 1e-12);
    const HalfDifference b = to_half_difference(wo, wi);
    EXPECT_NEAR(b.theta_d, a.theta_d, 1e-12);
    EXPECT_NEAR(b.theta_h, a.theta_h, 1e-12);
    EXPECT_NEAR(std::cos(b.phi_d - a.phi_d), -1.0, 1e-9);
  }
  const V3 w = direction_from_angles_deg(40.0, 70.0);
  const HalfDifference same = to_half_difference(w, w);
  EXPECT_NEAR(same.theta_d, 0.0, 1e-12);
  EXPECT_NEAR(same.theta_h, rad(40.0), 1e-12);
  EXPECT_NEAR(same.phi_h, rad(70.0), 1e-12);
}

// MERL's reader, written in degrees as its code has it.
std::array<int, 3> merl_reader_cell(double theta_h, double theta_d, double phi_d) {
  const auto clamp = [](int i, int n) { return std::max(0, std::min(i, n - 1)); };
  int ih = 0;
  if (theta_h > 0.0) ih = clamp(int(std::sqrt(theta_h / (kPi / 2) * 90.0 * 90.0)), 90);
  const int id = clamp(int(theta_d / (kPi / 2) * 90.0), 90);
  if (phi_d < 0.0) phi_d += kPi;
  const int ip = clamp(int(phi_d / kPi * 180.0), 180);
  return {ih, id, ip};
}

TEST(MerlTable, CellsAreThoseOfMerlsReader) {
  std::mt19937_64 rng(16);
  for (int k = 0; k < 20000; ++k) {
    const HalfDifference a =
        to_half_difference(random_direction(rng, 89.9), random_direction(rng, 89.9));
    EXPECT_EQ(MerlTable::cell_of(a), merl_reader_cell(a.theta_h, a.theta_d, a.phi_d));
  }
  // Every cell's centre, through directions and back, lands in that cell.
  for (int ih = 0; ih < 90; ih += 7) {
    for (int id = 0; id < 90; id += 5) {
      for (int ip = 0; ip < 180; ip += 11) {
        const auto [wi, wo] = from_half_difference(MerlTable::cell_centre(ih, id, ip));
        const std::array<int, 3> cell = MerlTable::cell_of(to_half_difference(wi, wo));
        EXPECT_EQ(cell, (std::array<int, 3>{ih, id, ip}));
      }
    }
  }
}

double pattern(int c, int ih, int id, int ip) {
  return c * 1e6 + ih * 1e4 + id * 100.0 + ip;
}

TEST(MerlTable, WritesMerlsLayoutAndReadsItBack) {
  gonio::testing::TempDir dir;
  MerlTable t = MerlTable::zeros();
  for (int c = 0; c < 3; ++c)
    for (int ih = 0; ih < 90; ++ih)
      for (int id = 0; id < 90; ++id)
        for (int ip = 0; ip < 180; ++ip)
          t.set_stored(c, ih, id, ip, pattern(c, ih, id, ip));
  const std::string path = dir.file("pattern.binary");
  ASSERT_TRUE(t.write(path).has_value());

  // The bytes: three int32 dimensions, then red, green, blue with φ_d fastest.
  const std::string bytes = gonio::testing::read_file(path);
  ASSERT_EQ(bytes.size(), kHeader + kData);
  std::int32_t dims[3];
  std::memcpy(dims, bytes.data(), sizeof dims);
  EXPECT_EQ(dims[0], 90);
  EXPECT_EQ(dims[1], 90);
  EXPECT_EQ(dims[2], 180);
  for (const auto& [c, ih, id, ip] : {std::array<int, 4>{0, 0, 0, 0},
                                      {0, 0, 0, 1},
                                      {0, 0, 1, 0},
                                      {1, 3, 45, 179},
                                      {2, 89, 89, 179},
                                      {2, 50, 7, 90}}) {
    const std::size_t index =
        std::size_t(c) * 90 * 90 * 180 + (std::size_t(ih) * 90 + id) * 180 + ip;
    double v;
    std::memcpy(&v, bytes.data() + kHeader + 8 * index, 8);
    EXPECT_EQ(v, pattern(c, ih, id, ip)) << c << " " << ih << " " << id << " " << ip;
  }

  auto back = MerlTable::read(path);
  ASSERT_TRUE(back.has_value()) << back.error().message;
  for (int c = 0; c < 3; ++c) {
    for (int ih = 0; ih < 90; ih += 3) {
      for (int id = 0; id < 90; id += 3) {
        for (int ip = 0; ip < 180; ip += 3) {
          ASSERT_EQ(back->stored(c, ih, id, ip), pattern(c, ih, id, ip));
        }
      }
    }
  }
  // Evaluation applies the channel scales.
  const auto [wi, wo] = from_half_difference(MerlTable::cell_centre(12, 34, 56));
  const std::array<double, 3> rgb = back->eval_rgb(wi, wo);
  EXPECT_DOUBLE_EQ(rgb[0], pattern(0, 12, 34, 56) / 1500.0);
  EXPECT_DOUBLE_EQ(rgb[1], pattern(1, 12, 34, 56) * 1.15 / 1500.0);
  EXPECT_DOUBLE_EQ(rgb[2], pattern(2, 12, 34, 56) * 1.66 / 1500.0);
  // Negative values (no data) read as zero; below the horizon is zero.
  MerlTable u = MerlTable::zeros();
  u.set_stored(0, 12, 34, 56, -1.0);
  EXPECT_EQ(u.eval(0, wi, wo), 0.0);
  EXPECT_EQ(back->eval(0, wi, V3{wo.x, wo.y, -wo.z}), 0.0);
}

void write_bytes(const std::string& path, const std::vector<std::int32_t>& dims,
                 std::size_t data_bytes, double fill = 1.0) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(dims.data()),
            static_cast<std::streamsize>(dims.size() * sizeof(std::int32_t)));
  const std::vector<double> data(data_bytes / 8, fill);
  out.write(reinterpret_cast<const char*>(data.data()), static_cast<std::streamsize>(data_bytes));
}

TEST(MerlTable, ReadErrorsNameTheFileAndWhatIsWrong) {
  gonio::testing::TempDir dir;
  const auto error_of = [](const std::string& path) {
    auto t = MerlTable::read(path);
    EXPECT_FALSE(t.has_value()) << path;
    return t ? std::string() : t.error().message;
  };
  using ::testing::HasSubstr;

  const std::string missing = dir.file("missing.binary");
  EXPECT_THAT(error_of(missing), HasSubstr(missing));

  const std::string tiny = dir.file("tiny.binary");
  gonio::testing::write_file(tiny, "abcde");
  EXPECT_THAT(error_of(tiny), HasSubstr(tiny));
  EXPECT_THAT(error_of(tiny), HasSubstr("truncated"));

  const std::string truncated = dir.file("truncated.binary");
  write_bytes(truncated, {90, 90, 180}, 8000);
  const std::string e = error_of(truncated);
  EXPECT_THAT(e, HasSubstr(truncated));
  EXPECT_THAT(e, HasSubstr("truncated"));
  EXPECT_THAT(e, HasSubstr("8000 bytes"));
  EXPECT_THAT(e, HasSubstr(std::to_string(kData)));

  const std::string wrong_dims = dir.file("wrong_dims.binary");
  write_bytes(wrong_dims, {90, 90, 360}, 1000);  // refused on its header
  EXPECT_THAT(error_of(wrong_dims), HasSubstr(wrong_dims));
  EXPECT_THAT(error_of(wrong_dims), HasSubstr("dimensions 90 x 90 x 360"));

  const std::string trailing = dir.file("trailing.binary");
  write_bytes(trailing, {90, 90, 180}, kData + 16);
  EXPECT_THAT(error_of(trailing), HasSubstr("16 unexpected bytes"));

  // The reference reader checks only the product of the dimensions.
  const std::string reordered = dir.file("reordered.binary");
  write_bytes(reordered, {90, 180, 90}, kData, 3.0);
  auto ok = MerlTable::read(reordered);
  ASSERT_TRUE(ok.has_value()) << ok.error().message;
  EXPECT_DOUBLE_EQ(ok->stored(1, 5, 6, 7), 3.0);

  MerlTable t = MerlTable::zeros();
  t.set_stored(1, 2, 3, 4, std::numeric_limits<double>::quiet_NaN());
  const std::string corrupt = dir.file("corrupt.binary");
  ASSERT_TRUE(t.write(corrupt).has_value());
  const std::string c = error_of(corrupt);
  EXPECT_THAT(c, HasSubstr(corrupt));
  EXPECT_THAT(c, HasSubstr("green channel at theta_h index 2, theta_d index 3, phi_d index 4"));
}

// parse() reads a stream that holds as many bytes as it is told: it names what it is given,
// and a stream that ends before its stated size (a file that shrank after its size was
// taken) is an I/O error with the bytes read, not a table of zeros.
TEST(MerlTable, ParseReadsAStreamOfAStatedSize) {
  MerlTable t = MerlTable::zeros();
  t.set_stored(2, 80, 10, 170, 42.0);
  gonio::testing::TempDir dir;
  ASSERT_TRUE(t.write(dir.file("t.binary")).has_value());
  std::ifstream file(dir.file("t.binary"), std::ios::binary);
  std::stringstream bytes;
  bytes << file.rdbuf();
  const std::string whole = bytes.str();
  ASSERT_EQ(whole.size(), kHeader + kData);

  std::istringstream in(whole);
  auto back = MerlTable::parse(in, whole.size(), "whole stream");
  ASSERT_TRUE(back.has_value()) << back.error().message;
  EXPECT_EQ(back->stored(2, 80, 10, 170), 42.0);

  std::istringstream shrunk(whole.substr(0, whole.size() - 100));
  auto short_read = MerlTable::parse(shrunk, whole.size(), "shrunk stream");
  ASSERT_FALSE(short_read.has_value());
  EXPECT_EQ(short_read.error().code, ErrorCode::kIo);
  EXPECT_THAT(short_read.error().message, ::testing::HasSubstr("shrunk stream"));
  EXPECT_THAT(short_read.error().message,
              ::testing::HasSubstr(fmt::format("read {} of {} bytes", kData - 100, kData)));
}

class MerlFromModel : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model_ = new Model(*make_model("lambert+ggx_schlick"));
    auto t = merl_from_model(*model_, kParams);
    ASSERT_TRUE(t.has_value()) << t.error().message;
    table_ = new MerlTable(std::move(*t));
  }
  static void TearDownTestSuite() {
    delete table_;
    delete model_;
  }
  static constexpr std::array<double, 4> kParams = {0.3, 0.5, 0.25, 0.04};
  static Model* model_;
  static MerlTable* table_;
};
Model* MerlFromModel::model_ = nullptr;
MerlTable* MerlFromModel::table_ = nullptr;

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

TEST_F(MerlFromModel, ExactAtCellCentres) {
  for (int ih = 0; ih < 90; ih += 9) {
    for (int id = 0; id < 80; id += 8) {
      for (int ip = 0; ip < 180; ip += 18) {
        const auto [wi, wo] = from_half_difference(MerlTable::cell_centre(ih, id, ip));
        if (wi.z < 1e-3 || wo.z < 1e-3) continue;
        const double f = model_->eval(kParams.data(), wi, wo);
        for (int c = 0; c < 3; ++c) {
          EXPECT_NEAR(table_->eval(c, wi, wo), f, 1e-12 * f);
          EXPECT_NEAR(table_->eval(c, wi, wo, MerlLookup::kTrilinear), f, 1e-12 * f);
        }
      }
    }
  }
}

TEST_F(MerlFromModel, EvaluatesBackCloseToTheModel) {
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  // Uniformly random pairs, and pairs within 2α of the mirror direction, where the lobe is.
  std::vector<double> nearest, trilinear, peak_nearest, peak_trilinear;
  for (int k = 0; k < 20000; ++k) {
    const V3 wi = random_direction(rng, 80.0);
    V3 wo = random_direction(rng, 80.0);
    const bool peak = k % 2 == 1;
    if (peak) {
      const V3 m = mirror(wi);
      const V3 d{m.x + 0.5 * u(rng), m.y + 0.5 * u(rng), m.z + 0.5 * u(rng)};
      wo = 1.0 / norm3(d) * d;
      if (wo.z < std::cos(rad(80.0))) continue;
    }
    const double f = model_->eval(kParams.data(), wi, wo);
    (peak ? peak_nearest : nearest).push_back(std::abs(table_->eval(0, wi, wo) - f) / f);
    (peak ? peak_trilinear : trilinear)
        .push_back(std::abs(table_->eval(0, wi, wo, MerlLookup::kTrilinear) - f) / f);
  }
  // Cells are 1° in θ_d and φ_d and up to 2° in θ_h: nearest lookup is off by up to half a
  // cell's change of the BRDF, linear interpolation by its curvature over a cell.
  EXPECT_LT(quantile(nearest, 0.5), 2e-3);
  EXPECT_LT(quantile(nearest, 0.99), 0.06);
  EXPECT_LT(quantile(trilinear, 0.5), 1e-4);
  EXPECT_LT(quantile(trilinear, 0.99), 5e-3);
  EXPECT_LT(quantile(peak_nearest, 0.5), 0.01);
  EXPECT_LT(quantile(peak_nearest, 0.99), 0.1);
  EXPECT_LT(quantile(peak_trilinear, 0.5), 5e-4);
  EXPECT_LT(quantile(peak_trilinear, 0.99), 0.01);
}

TEST_F(MerlFromModel, LookupsAreReciprocal) {
  // Swapping ω_i and ω_o turns φ_d by π, which the folding into [0, π) undoes; only a pair
  // that rounds onto a cell boundary may pick the neighbouring cell in nearest lookup.
  std::mt19937_64 rng(20);
  int differ = 0;
  const int n = 5000;
  for (int k = 0; k < n; ++k) {
    const V3 wi = random_direction(rng, 85.0), wo = random_direction(rng, 85.0);
    const double a = table_->eval(0, wi, wo, MerlLookup::kTrilinear);
    EXPECT_NEAR(table_->eval(0, wo, wi, MerlLookup::kTrilinear), a, 1e-9 * a);
    differ += table_->eval(0, wi, wo) != table_->eval(0, wo, wi);
  }
  EXPECT_LE(differ, n / 1000);
}

TEST_F(MerlFromModel, WrittenAndReadBackStillMatches) {
  gonio::testing::TempDir dir;
  ASSERT_TRUE(table_->write(dir.file("model.binary")).has_value());
  auto back = MerlTable::read(dir.file("model.binary"));
  ASSERT_TRUE(back.has_value()) << back.error().message;
  std::mt19937_64 rng(18);
  for (int k = 0; k < 200; ++k) {
    const V3 wi = random_direction(rng, 85.0), wo = random_direction(rng, 85.0);
    EXPECT_EQ(back->eval_rgb(wi, wo), table_->eval_rgb(wi, wo));
  }
}

TEST_F(MerlFromModel, AsAComponentWithoutParameters) {
  const auto shared = std::make_shared<const MerlTable>(*table_);
  const Model m({make_shared_component(MerlModel(shared, 1))});
  EXPECT_EQ(m.name(), "merl");
  EXPECT_EQ(m.num_parameters(), 0);
  std::mt19937_64 rng(19);
  for (int k = 0; k < 100; ++k) {
    const V3 wi = random_direction(rng, 85.0), wo = random_direction(rng, 85.0);
    EXPECT_EQ(m.eval(static_cast<const double*>(nullptr), wi, wo),
              shared->eval(1, wi, wo, MerlLookup::kTrilinear));
    const Jet j = m.eval(static_cast<const Jet*>(nullptr), wi, wo);
    EXPECT_EQ(j.a, shared->eval(1, wi, wo, MerlLookup::kTrilinear));
    EXPECT_TRUE((j.v.array() == 0.0).all());
  }
}

TEST(MerlFromModelRefusal, AnisotropicModelsAreRefusedWithTheReason) {
  const Model m = *make_model("lambert+ggx_aniso");
  std::vector<double> p = m.default_parameters();
  p[*m.find_parameter("ggx_aniso.alpha_x")] = 0.3;
  auto t = merl_from_model(m, p);
  ASSERT_FALSE(t.has_value());
  EXPECT_THAT(t.error().message, ::testing::HasSubstr("anisotropic"));
  EXPECT_THAT(t.error().message, ::testing::HasSubstr("phi_h"));
  p[*m.find_parameter("ggx_aniso.alpha_x")] = -1.0;
  auto bad = merl_from_model(m, p);
  ASSERT_FALSE(bad.has_value());
  EXPECT_THAT(bad.error().message, ::testing::HasSubstr("ggx_aniso.alpha_x = -1"));
}

}  // namespace
}  // namespace gonio::brdf::testing
