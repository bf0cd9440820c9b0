// @brief What every volume fuzz target asserts of a grid that loaded: the invariants the
// renderer relies on, checked after the loader's own checks passed.
#pragma once

#include <cmath>
#include <cstdlib>

#include "volume/volume.h"

namespace vs::fuzz {

// dims fill the values, spacing is positive and finite, the default window is accepted by
// applyWindow and maps every voxel into [0, 1].
inline void checkLoadedGrid(const RawGrid& grid) {
  const uint64_t voxels = uint64_t(grid.dims.x) * uint64_t(grid.dims.y) * uint64_t(grid.dims.z);
  if (grid.values.size() != voxels) std::abort();
  for (int a = 0; a < 3; ++a)
    if (!std::isfinite(grid.spacing[a]) || !(grid.spacing[a] > 0.0)) std::abort();
  // An InputError here escapes the caller's catch on purpose: a grid that loaded must window.
  const Volume vol = applyWindow(grid, defaultWindow(grid));
  for (float v : vol.intensity)
    if (!(v >= 0.0f && v <= 1.0f)) std::abort();
}

}  // namespace vs::fuzz
