// @brief Sparse shadow volumes (issue 14): a cached technique computes only the cells a primary
// sample can fetch. A sample in an empty block of the empty-space grid has alpha 0 and never
// asks for its shadow factor, so only the 8-cell trilinear footprints of positions inside
// non-empty blocks are read; every other cell holds kUnbuiltShadowCell and is never fetched.
#pragma once

#include <cstdint>
#include <vector>

#include "common.h"
#include "empty_space.h"
#include "transfer_function.h"
#include "volume.h"

namespace vs {

// A lookup at continuous cell coordinate u fetches cells floor(u) and floor(u) + 1 per axis:
// the footprint reaches one cell past the last base cell of a block's samples.
constexpr int kTrilinearReachCells = 1;

// 1 for each shadow-volume cell (x fastest) that a lookup from a sample position inside a
// non-empty block can fetch, grown by `reachCells` past the last base cell (a test passes 0 to
// show that a too-small footprint changes pixels).
std::vector<uint8_t> cellsNonEmptyBlocksRead(const EmptySpaceGrid& grid, ivec3 volumeDims,
                                             ivec3 res, int reachCells = kTrilinearReachCells);

// 1 for each cell that some sample with non-zero alpha could read, at cell granularity: a
// sample inside the trilinear cell between volume texels i and i + 1 has an intensity within
// the range of those 8 texels, so its alpha can be non-zero only when the transfer table's
// alpha over that range is. The diagnostic the built fraction is measured against.
std::vector<uint8_t> cellsAlphaSamplesRead(const Volume& volume, const TransferTable& table,
                                           ivec3 res);

size_t countCells(const std::vector<uint8_t>& mask);

}  // namespace vs
