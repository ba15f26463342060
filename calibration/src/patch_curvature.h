// The curvature correction of patch values (docs/pipeline.md, "Patches"). A patch's plain
// mean of f_r over its pixels is not f_r at the patch's centre where f_r curves: with f_r
// locally f(c) + g·d + ½ dᵀH d around the mean pixel position c, the mean over pixels whose
// positions have covariance S is f(c) + ½ tr(H S). On a glossy lobe that bias is systematic
// (it widens the lobe: α fitted high by 1·10⁻⁴ with 16-pixel patches, 20 standard errors of
// the main job's fit) and it grows as the square of the patch size.
//
// H comes from the patch and its neighbours in the ROI's tiling: their means, positions and
// position covariances S_j fit M_j = a + g·d_j + ½ d_jᵀH d_j + ½ tr(H S_j) (weighted by
// 1/σ_j², over the usable patches within one bin or within two, whichever gives the smaller
// σ), and the patch's value becomes M − ½ tr(Ĥ S). The value is a linear combination
// Σ w_j M_j of the patch means, so its σ is sqrt(Σ w_j² σ_j²) exactly: about as large as the
// plain mean's on a full grid, and never more than 1.5 times (else the patch stays as it is).
#pragma once

#include <cstdint>
#include <vector>

#include "gonio/calibration/pipeline.h"

namespace gonio::calibration {

// The positions of a patch's used pixels: their mean and covariance (sensor pixels).
struct PatchMoments {
  double u = 0, v = 0;
  double suu = 0, suv = 0, svv = 0;
};

// The tiling: the index into the patch list of bin (col, row), or −1.
struct PatchGrid {
  int cols = 0, rows = 0;
  std::vector<int> index;

  int at(int col, int row) const {
    if (col < 0 || row < 0 || col >= cols || row >= rows) return -1;
    return index[std::size_t(row) * std::size_t(cols) + std::size_t(col)];
  }
};

// A patch that may be corrected and serve as a neighbour: enough used pixels and none of the
// flags that bias its mean (saturated, shadowed, grazing, too_few).
bool curvature_usable(const PatchSample& p, int min_pixels);

// Corrects brdf and sigma of every usable patch in place; a usable patch whose correction
// cannot be estimated (fewer than six usable patches within two bins, or a degenerate
// arrangement), would raise its σ more than 1.5 times, or exceeds a tenth of its value (a
// lobe too sharp for the quadratic model at this patch size) keeps its plain mean and gets
// kPatchUncorrected. A patch of one pixel (no spread, S = 0) needs no correction and is left
// alone. `moments[k]` belongs to patches[k]; `bin` is the bin side in pixels.
void correct_curvature(std::vector<PatchSample>& patches, const std::vector<PatchMoments>& moments,
                       const PatchGrid& grid, int bin, int min_pixels);

}  // namespace gonio::calibration
