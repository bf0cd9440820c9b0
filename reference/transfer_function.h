// @brief Transfer function: RGBA keys over intensity, sampled into a table of N entries that is
// read with linear filtering at entry centres, exactly as a GL 1D texture with GL_LINEAR and
// clamp-to-edge is.
#pragma once

#include <vector>

#include "real.h"

namespace vs {

struct TransferKey {
  double intensity = 0;  // in [0,1]
  glm::dvec4 rgba{0.0};  // colour (not premultiplied) and alpha per reference step
};

struct TransferFunction {
  std::vector<TransferKey> keys;  // sorted by intensity
  int tableSize = 256;

  // Piecewise-linear evaluation of the keys, clamped outside the first and last key. Used only
  // to fill the table: the renderer never sees the keys.
  glm::dvec4 evaluateKeys(double intensity) const;
  // Table entry j holds evaluateKeys((j + 0.5) / tableSize).
  std::vector<glm::vec4> buildTable() const;
};

// The table as the renderer (and the GPU 1D texture) holds it.
struct TransferTable {
  std::vector<glm::vec4> entries;
  int size() const { return int(entries.size()); }
  // Largest alpha over the entries a lookup of any intensity in [lo, hi] can touch. Conservative:
  // one entry of slack on each side covers rounding of the lookup coordinate.
  float maxAlphaOver(float lo, float hi) const;
};

}  // namespace vs
