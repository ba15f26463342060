// The patch curvature correction (calibration/src/patch_curvature.h) on patch grids whose
// means are built from a known quadratic f_r: the corrected value is f_r at each patch's mean
// position (interior, edge and corner patches, partial patches, biased neighbours left out),
// its σ is that of the linear combination it is (checked by perturbing each mean), and the
// patches it cannot correct keep their means with the flag.
#include "patch_curvature.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <utility>

namespace gonio::calibration {
namespace {

constexpr int kBin = 16;

// f(u, v) = a + g·d + ½ dᵀH d around (448, 340) (the grids' middle), in sensor pixels.
struct Quadratic {
  double a = 1, gu = 0, gv = 0, huu = 0, huv = 0, hvv = 0;

  double at(double u, double v) const {
    const double du = u - 448, dv = v - 340;
    return a + gu * du + gv * dv + 0.5 * (huu * du * du + 2 * huv * du * dv + hvv * dv * dv);
  }
  // The mean over pixels with mean (u, v) and covariance S: f(u, v) + ½ tr(H S).
  double mean(const PatchMoments& m) const {
    return at(m.u, m.v) + 0.5 * (huu * m.suu + 2 * huv * m.suv + hvv * m.svv);
  }
};

// A full bin's moments: the pixel centres of a bin × bin square.
PatchMoments full_bin(int col, int row, int bin = kBin) {
  PatchMoments m;
  m.u = 400 + col * bin + 0.5 * (bin - 1);
  m.v = 300 + row * bin + 0.5 * (bin - 1);
  m.suu = m.svv = (bin * bin - 1) / 12.0;
  return m;
}

struct Grid {
  std::vector<PatchSample> patches;
  std::vector<PatchMoments> moments;
  PatchGrid grid;
};

// cols × rows full bins of bin × bin pixels with means from `f`, σ = 1 % of the value.
Grid make_grid(int cols, int rows, const Quadratic& f, int bin = kBin) {
  Grid g;
  g.grid = {cols, rows, std::vector<int>(std::size_t(cols * rows), -1)};
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      PatchSample p;
      p.bin_col = c;
      p.bin_row = r;
      p.pixels = bin * bin;
      const PatchMoments m = full_bin(c, r, bin);
      p.brdf = f.mean(m);
      p.sigma = 0.01 * p.brdf;
      g.grid.index[std::size_t(r * cols + c)] = int(g.patches.size());
      g.patches.push_back(p);
      g.moments.push_back(m);
    }
  }
  return g;
}

Quadratic random_quadratic(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  Quadratic f;
  f.a = 2 + u(rng);
  f.gu = 2e-3 * u(rng);
  f.gv = 2e-3 * u(rng);
  f.huu = -4e-5 + 1e-5 * u(rng);  // a lobe's top: curving down in both directions
  f.hvv = -3e-5 + 1e-5 * u(rng);
  f.huv = 1e-5 * u(rng);
  return f;
}

TEST(PatchCurvature, RecoversTheValueAtEachPatchsCentreOnQuadratics) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    const Quadratic f = random_quadratic(rng);
    Grid g = make_grid(6, 5, f);
    const std::vector<PatchSample> before = g.patches;
    correct_curvature(g.patches, g.moments, g.grid, kBin, 64);
    for (std::size_t k = 0; k < g.patches.size(); ++k) {
      SCOPED_TRACE(::testing::Message() << "trial " << trial << ", bin (" << g.patches[k].bin_col
                                        << ", " << g.patches[k].bin_row << ")");
      const double truth = f.at(g.moments[k].u, g.moments[k].v);
      ASSERT_EQ(g.patches[k].flags & kPatchUncorrected, 0);
      EXPECT_NEAR(g.patches[k].brdf, truth, 1e-11 * truth);
      // The bias removed is the one the means had.
      EXPECT_GT(std::abs(before[k].brdf - truth), 1e-4 * truth);
    }
  }
}

TEST(PatchCurvature, SigmaIsThatOfTheLinearCombination) {
  std::mt19937_64 rng(12);
  const Quadratic f = random_quadratic(rng);
  Grid g = make_grid(6, 5, f);
  // Unequal σ, so that the weighting shows.
  std::uniform_real_distribution<double> scale(0.5, 2);
  for (PatchSample& p : g.patches)
    p.sigma *= scale(rng);
  Grid corrected = g;
  correct_curvature(corrected.patches, corrected.moments, corrected.grid, kBin, 64);
  double interior_gain = 0;
  for (std::size_t k = 0; k < g.patches.size(); ++k) {
    // Each mean's weight in patch k's corrected value, by perturbing it.
    double var = 0;
    for (std::size_t j = 0; j < g.patches.size(); ++j) {
      Grid moved = g;
      const double delta = 1e-3;
      moved.patches[j].brdf += delta;
      correct_curvature(moved.patches, moved.moments, moved.grid, kBin, 64);
      const double w = (moved.patches[k].brdf - corrected.patches[k].brdf) / delta;
      var += w * w * g.patches[j].sigma * g.patches[j].sigma;
    }
    EXPECT_NEAR(corrected.patches[k].sigma, std::sqrt(var), 1e-6 * std::sqrt(var)) << "patch " << k;
    EXPECT_LE(corrected.patches[k].sigma, 1.5 * g.patches[k].sigma);
    const PatchSample& p = g.patches[k];
    if (p.bin_col == 2 && p.bin_row == 2) interior_gain = corrected.patches[k].sigma / p.sigma;
  }
  std::printf("an interior patch's σ grows %.3f times\n", interior_gain);
}

TEST(PatchCurvature, PartialPatchesAndBiasedNeighbours) {
  std::mt19937_64 rng(13);
  const Quadratic f = random_quadratic(rng);
  Grid g = make_grid(5, 5, f);
  // Bin (2, 1) holds only its left 6 columns (an edge of the sample crossed it).
  {
    const std::size_t k = std::size_t(g.grid.at(2, 1));
    PatchMoments& m = g.moments[k];
    m.u = 400 + 2 * kBin + 2.5;
    m.suu = (6 * 6 - 1) / 12.0;
    g.patches[k].pixels = 6 * kBin;
    g.patches[k].flags = kPatchOffSample;
    g.patches[k].brdf = f.mean(m);
  }
  // Bin (1, 2) was saturated: its mean is biased low and must not enter its neighbours'.
  const std::size_t saturated = std::size_t(g.grid.at(1, 2));
  g.patches[saturated].flags = kPatchSaturated;
  g.patches[saturated].brdf *= 0.5;
  const double saturated_value = g.patches[saturated].brdf;
  correct_curvature(g.patches, g.moments, g.grid, kBin, 64);
  for (std::size_t k = 0; k < g.patches.size(); ++k) {
    if (k == saturated) continue;
    const double truth = f.at(g.moments[k].u, g.moments[k].v);
    EXPECT_NEAR(g.patches[k].brdf, truth, 1e-11 * truth) << "patch " << k;
  }
  EXPECT_EQ(g.patches[saturated].brdf, saturated_value);
  EXPECT_EQ(g.patches[saturated].flags, kPatchSaturated);
}

TEST(PatchCurvature, WhatCannotBeCorrectedKeepsItsMeanWithTheFlag) {
  std::mt19937_64 rng(14);
  // Too few neighbours: a row of three patches.
  {
    Grid g = make_grid(3, 1, random_quadratic(rng));
    const std::vector<PatchSample> before = g.patches;
    correct_curvature(g.patches, g.moments, g.grid, kBin, 64);
    for (std::size_t k = 0; k < g.patches.size(); ++k) {
      EXPECT_EQ(g.patches[k].brdf, before[k].brdf);
      EXPECT_EQ(g.patches[k].sigma, before[k].sigma);
      EXPECT_EQ(g.patches[k].flags, kPatchUncorrected);
    }
  }
  // A lobe too sharp for the patch size: the correction would exceed a tenth of the value.
  {
    Quadratic sharp;
    sharp.a = 1;
    sharp.huu = sharp.hvv = -0.02;
    Grid g = make_grid(5, 5, sharp);
    for (PatchSample& p : g.patches)
      p.brdf = std::abs(p.brdf);
    const std::size_t centre = std::size_t(g.grid.at(2, 2));
    const double before = g.patches[centre].brdf;
    correct_curvature(g.patches, g.moments, g.grid, kBin, 64);
    EXPECT_EQ(g.patches[centre].brdf, before);
    EXPECT_NE(g.patches[centre].flags & kPatchUncorrected, 0);
  }
  // Too few pixels: neither corrected nor flagged (the fitter drops it anyway).
  {
    Grid g = make_grid(5, 5, random_quadratic(rng));
    const std::size_t k = std::size_t(g.grid.at(2, 2));
    g.patches[k].pixels = 10;
    g.patches[k].flags = kPatchTooFewPixels;
    const double before = g.patches[k].brdf;
    correct_curvature(g.patches, g.moments, g.grid, kBin, 64);
    EXPECT_EQ(g.patches[k].brdf, before);
    EXPECT_EQ(g.patches[k].flags, kPatchTooFewPixels);
  }
}

// One-pixel patches (bin_px 1) have no spread: nothing to correct, so none is changed or
// flagged, not even where too few neighbours would leave a larger patch uncorrected.
TEST(PatchCurvature, OnePixelPatchesAreLeftAlone) {
  std::mt19937_64 rng(15);
  const Quadratic f = random_quadratic(rng);
  for (const auto& [cols, rows] : {std::pair{3, 1}, std::pair{7, 7}}) {
    Grid g = make_grid(cols, rows, f, 1);
    const std::vector<PatchSample> before = g.patches;
    correct_curvature(g.patches, g.moments, g.grid, 1, 1);
    for (std::size_t k = 0; k < g.patches.size(); ++k) {
      EXPECT_EQ(g.patches[k].brdf, before[k].brdf) << cols << ": " << k;
      EXPECT_EQ(g.patches[k].sigma, before[k].sigma) << cols << ": " << k;
      EXPECT_EQ(g.patches[k].flags, 0) << cols << ": " << k;
    }
  }
}

}  // namespace
}  // namespace gonio::calibration
