// @brief A procedural fog: a sparse cloud of a few soft puffs in one corner of a large box, 0
// everywhere else. The measured leave-out table (tools/leave-out-table) renders it as a VDB
// (`volshadow fog-vdb`), the case a VDB's content crop is for; tests use the same generator.
#pragma once

#include <cstdint>

#include "volume/volume.h"

namespace vs {

// The puffs fill a sub-box of a quarter of each axis, so the content is 1/64 of the box.
constexpr int kFogPuffs = 6;
constexpr double kFogRegionFraction = 0.25;

// Density in [0, 0.8], float32, spacing 1; every voxel a pure function of its index and `seed`
// (bitwise the same on every run and thread count).
RawGrid makeFogCloud(ivec3 dims, uint32_t seed = 1);

}  // namespace vs
