// @brief Transfer function: RGBA keys over intensity, sampled into a table of N entries at
// intensities j / (N - 1), so entry 0 holds intensity 0 and entry N - 1 intensity 1: a key on
// that grid (in particular at 0 and 1) holds exactly at its intensity. The table is read with
// linear filtering between entries at lookup coordinate u = intensity (N - 1), which is a GL 1D
// texture with GL_LINEAR and clamp-to-edge read at texture coordinate (v (N - 1) + 0.5) / N.
#pragma once

#include <cstddef>
#include <vector>

#include "kernels/real.h"

namespace vs {

struct TransferKey {
  double intensity = 0;  // in [0,1]
  glm::dvec4 rgba{0.0};  // colour (not premultiplied) and alpha per reference step
};

struct TransferFunction {
  std::vector<TransferKey> keys;  // sorted by intensity
  int tableSize = 256;
  // Pre-integrated classification (preintegrated_table.h): each ray segment takes the colour
  // and opacity of the table integrated between its front and back intensities.
  bool preintegrated = false;

  // Piecewise-linear evaluation of the keys, clamped outside the first and last key. Used only
  // to fill the table: the renderer never sees the keys.
  glm::dvec4 evaluateKeys(double intensity) const;
  // Table entry j holds evaluateKeys(j / (tableSize - 1)); a table has at least 2 entries.
  std::vector<glm::vec4> buildTable() const;
};

// The table as the renderer (and the GPU 1D texture) holds it.
// The largest value a trilinear sample interpolated from texels in [lo, hi] can take, its float
// rounding included (kSampleRangeSlack in the .cpp).
double sampleUpperBound(float lo, float hi);

// Entries first .. last (inclusive) of a table.
struct EntryRange {
  int first = 0, last = -1;
};

struct TransferTable {
  std::vector<glm::vec4> entries;
  int size() const { return int(entries.size()); }
  // The entries a lookup can weigh when the sample is interpolated from texels in [lo, hi]
  // (see kSampleRangeSlack in the .cpp); never empty for a table of at least one entry.
  EntryRange entriesWeighed(float lo, float hi) const;
  // Largest alpha over entriesWeighed(lo, hi); 0 means every such lookup has alpha exactly 0.
  float maxAlphaOver(float lo, float hi) const;
};

// maxAlphaOver(lo, hi) > 0 in O(1) for a query per texel (the sparse shadow volume's mask): a
// prefix count of the entries with alpha > 0 over the same entriesWeighed.
class NonZeroAlphaQuery {
 public:
  explicit NonZeroAlphaQuery(const TransferTable& table);
  bool over(float lo, float hi) const {
    const EntryRange e = table_->entriesWeighed(lo, hi);
    return positiveBefore_[size_t(e.last) + 1] > positiveBefore_[size_t(e.first)];
  }

 private:
  const TransferTable* table_;
  std::vector<int> positiveBefore_;  // [j]: entries of index below j with alpha > 0
};

}  // namespace vs
