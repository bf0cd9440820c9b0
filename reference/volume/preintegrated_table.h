// @brief Pre-integrated classification (Engel, Kraus, Ertl 2001): a 2D table over (front,
// back) intensity of a ray segment one step long, holding the segment's premultiplied colour
// and opacity with the intensity varying linearly from front to back along it.
//
// With a(s) the transfer-function alpha per reference step and c(s) its colour (the 1D table,
// piecewise linear between its entries), the extinction per reference step is
// tau(s) = -ln(1 - a(s)). A segment of stepRatio reference steps from s_f to s_b has
//   optical depth  D = stepRatio / (s_b - s_f) * integral_{s_f}^{s_b} tau(s) ds,
//   opacity        alpha = 1 - exp(-D),
//   colour         C = integral_0^1 c(s(x)) tau(s(x)) stepRatio exp(-D(0, x)) dx,
// the paper's derivation; for s_f = s_b it is the post-classified sample exactly:
// alpha = 1 - (1 - a)^stepRatio, C = c alpha.
//
// Entry (j, k) holds the segment from s_f = j / (N - 1) to s_b = k / (N - 1), stored at
// j + k N (x = front, y = back: a GL 2D texture N wide). Discretisation error:
// - alpha of an entry is exact up to rounding: tau is integrated in closed form over each
//   sub-cell where a is linear, integral of -ln(1 - a) da = (1 - a) ln(1 - a) + a.
// - C of an entry takes c constant (its midpoint value) over each of kPreintSubCells sub-cells
//   of a 1D table cell, with exact attenuation: the error is below alpha |dc| / (2 K), |dc| the
//   colour change across one 1D cell, K = kPreintSubCells (first order; second order where c
//   and tau are smooth).
// - A lookup between entries is bilinear, as the 1D table's is linear: the error is below the
//   change of the entry over one table cell in s_f or s_b.
#pragma once

#include <vector>

#include "kernels/real.h"
#include "volume/transfer_function.h"

namespace vs {

// Sub-cells per 1D table cell for the colour integral (see the error bound above).
constexpr int kPreintSubCells = 4;
// The largest table_size with pre-integration: the table is N^2 entries, built in O(N^3 K).
constexpr int kMaxPreintegratedTableSize = 1024;

struct PreintegratedTable {
  std::vector<glm::vec4> entries;  // N x N, premultiplied rgb and alpha
  int size = 0;                    // N
  double stepRatio = 0;            // the segment length it was built for, in reference steps
  bool valid() const { return size > 0; }
};

// The table for segments of `stepRatio` reference steps through the 1D table `table`.
PreintegratedTable buildPreintegratedTable(const std::vector<glm::vec4>& table, double stepRatio);

// One entry computed directly (for tests): the segment from entry-grid position uFront to uBack
// (in 1D table cells, integers), same arithmetic as the table.
glm::dvec4 preintegrateSegment(const std::vector<glm::vec4>& table, int jFront, int jBack,
                               double stepRatio);

}  // namespace vs
