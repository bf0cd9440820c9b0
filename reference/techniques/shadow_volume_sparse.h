// @brief Sparse shadow volumes: a cached technique computes only the cells a primary
// sample that asks for its shadow factor can fetch. A post-classified sample asks only when its
// transfer-function alpha is non-zero, and a sample between 8 texels can have non-zero alpha only
// where the table's alpha over their value range is; a pre-integrated sample asks when its
// segment to the next sample has non-zero alpha, which needs the texels up to one step on. Every
// other cell holds kUnbuiltShadowCell and is never fetched.
#pragma once

#include <cstdint>
#include <vector>

#include "kernels/common.h"
#include "volume/transfer_function.h"
#include "volume/volume.h"

namespace vs {

// A lookup at continuous cell coordinate u fetches cells floor(u) and floor(u) + 1 per axis:
// cell c is read from u in [c - 1, c + 1).
constexpr int kTrilinearReachCells = 1;

// Texels beyond a sample's own trilinear cell (texels i, i + 1 on an axis) that the
// pre-integrated segment to the next sample can read, per axis: the step is `stepVoxels` times
// the smallest spacing, so the next sample lies at most stepVoxels texels away on any axis
// (stretched by 1e-6 for its float rounding), and its own cell reaches one texel further.
int segmentReachTexels(double stepVoxels);

// 1 for each shadow-volume cell (x fastest, `res` of them) that some sample asking for S can
// fetch: a lookup from a position in a trilinear volume cell whose texels, widened by
// `segmentTexels` per axis (0: post-classified, segmentReachTexels: pre-integrated), hold a
// value range where the table's alpha is non-zero. `lookupReachCells` is the lookup's own reach
// (a test passes 0 to show that a too-small mask changes pixels).
std::vector<uint8_t> cellsAlphaSamplesRead(const Volume& volume, const TransferTable& table,
                                           ivec3 res, int segmentTexels = 0,
                                           int lookupReachCells = kTrilinearReachCells);

size_t countCells(const std::vector<uint8_t>& mask);

}  // namespace vs
