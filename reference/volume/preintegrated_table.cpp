#include "volume/preintegrated_table.h"

#include <tbb/parallel_for.h>

#include <cmath>
#include <cstdlib>

namespace vs {
namespace {

// Below this change of alpha across a sub-cell, relative to 1 - alpha, the closed form
// (G(a1) - G(a0)) / (a1 - a0) loses digits to cancellation; the midpoint rule with its
// second-order term is used instead, with a truncation below (1e-3)^4 relative.
constexpr double kSeriesRelativeChange = 1e-3;
// The midpoint rule's second-order term: integral of f over a cell of width w is
// w (f(m) + w^2 f''(m) / 24 + ...); for f = -ln(1 - a), f'' = (da/du)^2 / (1 - a)^2.
constexpr double kMidpointCurvature = 1.0 / 24.0;

// G(a) = (1 - a) ln(1 - a) + a, an antiderivative of -ln(1 - a) in a; G(1) = 1 (the limit).
double antiderivative(double a) { return a >= 1.0 ? 1.0 : (1.0 - a) * std::log1p(-a) + a; }

// Mean of -ln(1 - a) over a sub-cell where a goes linearly from a0 to a1: its optical depth per
// reference step and per unit of width. Infinite when the sub-cell is opaque throughout.
double meanExtinction(double a0, double a1) {
  const double hi = std::max(a0, a1), da = a1 - a0;
  if (hi >= 1.0 && std::abs(da) == 0.0) return INFINITY;
  if (std::abs(da) > kSeriesRelativeChange * (1.0 - hi))
    return (antiderivative(a1) - antiderivative(a0)) / da;
  const double m = 0.5 * (a0 + a1), q = da / (1.0 - m);
  return -std::log1p(-m) + kMidpointCurvature * q * q;
}

// Below this transmittance the rest of a segment adds under 1e-9 to its colour (colours are
// at most 1) and nothing its float opacity can hold: the integration stops there.
constexpr double kNegligibleTransmittance = 1e-9;

// The 1D table cut into kPreintSubCells sub-cells a cell: each sub-cell's mean extinction and
// midpoint colour.
struct SubCells {
  std::vector<double> extinction;
  std::vector<glm::dvec3> color;
};

SubCells makeSubCells(const std::vector<glm::vec4>& table) {
  SubCells sc;
  const int cells = int(table.size()) - 1;
  sc.extinction.resize(size_t(cells) * kPreintSubCells);
  sc.color.resize(sc.extinction.size());
  for (int j = 0; j < cells; ++j) {
    const glm::dvec4 e0(table[size_t(j)]), e1(table[size_t(j) + 1]);
    for (int m = 0; m < kPreintSubCells; ++m) {
      const double f0 = double(m) / kPreintSubCells, f1 = double(m + 1) / kPreintSubCells;
      const size_t at = size_t(j) * kPreintSubCells + size_t(m);
      sc.extinction[at] = meanExtinction(e0.a + f0 * (e1.a - e0.a), e0.a + f1 * (e1.a - e0.a));
      const double fm = 0.5 * (f0 + f1);
      sc.color[at] = glm::dvec3(e0) + fm * (glm::dvec3(e1) - glm::dvec3(e0));
    }
  }
  return sc;
}

// Every segment |k - j| cells long crosses each sub-cell in the same length: the sub-cells'
// depth, transmittance and opacity for that length, shared by all such segments (one exp a
// sub-cell and length instead of one a sub-cell and segment).
struct Attenuation {
  std::vector<double> depth, transmittance, opacity;
};

Attenuation attenuationFor(const SubCells& sc, int cells, double stepRatio) {
  // Each sub-cell covers 1 / (cells K) of the segment: its depth is stepRatio / (cells K)
  // times its mean extinction.
  const double scale = stepRatio / (double(cells) * kPreintSubCells);
  Attenuation a;
  const size_t n = sc.extinction.size();
  a.depth.resize(n);
  a.transmittance.resize(n);
  a.opacity.resize(n);
  for (size_t m = 0; m < n; ++m) {
    a.depth[m] = scale * sc.extinction[m];
    a.transmittance[m] = std::exp(-a.depth[m]);
    a.opacity[m] = -std::expm1(-a.depth[m]);
  }
  return a;
}

// The segment from entry j to entry k: front to back through the sub-cells between them, each
// with constant colour and exact attenuation: C += c T (1 - t_m), T *= t_m (the product of
// up to N K factors drifts by under N K ulp, 1e-13 relative at N = 1024).
glm::dvec4 integrate(const SubCells& sc, const Attenuation& att,
                     const std::vector<glm::vec4>& table, int j, int k, double stepRatio) {
  if (j == k) {
    // Constant intensity: the post-classified sample, alpha = 1 - (1 - a)^stepRatio.
    const glm::dvec4 e(table[size_t(j)]);
    const double alpha = -std::expm1(stepRatio * std::log1p(-std::min(e.a, 1.0)));
    return glm::dvec4(glm::dvec3(e) * alpha, alpha);
  }
  const int cells = std::abs(k - j), dir = k > j ? 1 : -1;
  const int first = k > j ? j * kPreintSubCells : j * kPreintSubCells - 1;
  double depth = 0.0, transmittance = 1.0;
  glm::dvec3 color(0.0);
  for (int m = 0, at = first; m < cells * kPreintSubCells; ++m, at += dir) {
    if (sc.extinction[size_t(at)] == 0.0) continue;  // transparent: no colour, no attenuation
    depth += att.depth[size_t(at)];
    color += sc.color[size_t(at)] * (transmittance * att.opacity[size_t(at)]);
    transmittance *= att.transmittance[size_t(at)];
    if (transmittance < kNegligibleTransmittance) {
      depth = INFINITY;  // what remains is opaque to float: alpha 1
      break;
    }
  }
  return glm::dvec4(color, -std::expm1(-depth));
}

}  // namespace

glm::dvec4 preintegrateSegment(const std::vector<glm::vec4>& table, int jFront, int jBack,
                               double stepRatio) {
  const SubCells sc = makeSubCells(table);
  const int cells = std::max(std::abs(jBack - jFront), 1);
  return integrate(sc, attenuationFor(sc, cells, stepRatio), table, jFront, jBack, stepRatio);
}

PreintegratedTable buildPreintegratedTable(const std::vector<glm::vec4>& table, double stepRatio) {
  PreintegratedTable p;
  p.size = int(table.size());
  p.stepRatio = stepRatio;
  p.entries.resize(size_t(p.size) * size_t(p.size));
  const SubCells sc = makeSubCells(table);
  const size_t n = size_t(p.size);
  // Each entry is computed alone (from per-length data), so the table is the same for any
  // thread count. Length 0 is the diagonal, which needs no attenuation data.
  tbb::parallel_for(0, p.size, [&](int cells) {
    const Attenuation att = cells > 0 ? attenuationFor(sc, cells, stepRatio) : Attenuation{};
    for (int j = 0; j + cells < p.size; ++j) {
      const int k = j + cells;
      p.entries[size_t(j) + size_t(k) * n] = glm::vec4(integrate(sc, att, table, j, k, stepRatio));
      if (cells > 0)
        p.entries[size_t(k) + size_t(j) * n] =
            glm::vec4(integrate(sc, att, table, k, j, stepRatio));
    }
  });
  return p;
}

}  // namespace vs
