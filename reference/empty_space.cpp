#include "empty_space.h"

#include <tbb/parallel_for.h>

#include <algorithm>

namespace vs {
namespace {

// Marks each block by `skippable(vmin, vmax)` over the value range of its texels widened by one
// (see buildEmptySpaceGrid in the header).
template <class Skippable>
EmptySpaceGrid buildBlockGrid(const Volume& v, int blockSize, Skippable&& skippable) {
  EmptySpaceGrid g;
  g.blockSize = blockSize;
  g.invBlockSize = Real(1) / Real(blockSize);
  g.blocks = (v.dims + blockSize - 1) / blockSize;
  g.empty.assign(size_t(g.blocks.x) * g.blocks.y * g.blocks.z, 0);
  const ivec3 wLo = v.windowLo, wHi = v.windowLo + v.windowDims - 1;
  tbb::parallel_for(0, g.blocks.z, [&](int bz) {
    for (int by = 0; by < g.blocks.y; ++by)
      for (int bx = 0; bx < g.blocks.x; ++bx) {
        ivec3 b(bx, by, bz);
        // Volume::at clamps each index into the stored window, so the widened footprint reads
        // exactly the voxels of its own clamp into the window: only those are visited (a
        // cropped fog's blocks outside its window read one border voxel, not 10^3), the same
        // minimum and maximum.
        ivec3 lo = glm::clamp(glm::max(b * blockSize - 1, ivec3(0)), wLo, wHi);
        ivec3 hi = glm::clamp(glm::min((b + 1) * blockSize + 1, v.dims - 1), wLo, wHi);
        float vmin = 1e30f, vmax = -1e30f;
        for (int z = lo.z; z <= hi.z; ++z)
          for (int y = lo.y; y <= hi.y; ++y)
            for (int x = lo.x; x <= hi.x; ++x) {
              float s = v.at(x, y, z);
              vmin = std::min(vmin, s);
              vmax = std::max(vmax, s);
            }
        g.empty[size_t(bx) + size_t(g.blocks.x) * (size_t(by) + size_t(g.blocks.y) * bz)] =
            skippable(vmin, vmax) ? 1 : 0;
      }
  });
  g.emptyWords.assign(g.empty.begin(), g.empty.end());
  return g;
}

}  // namespace

size_t EmptySpaceGrid::emptyCount() const {
  return size_t(std::count(empty.begin(), empty.end(), uint8_t(1)));
}

EmptySpaceGrid buildEmptySpaceGrid(const Volume& v, const TransferTable& table, int blockSize) {
  return buildBlockGrid(
      v, blockSize, [&](float vmin, float vmax) { return table.maxAlphaOver(vmin, vmax) == 0.0f; });
}

EmptySpaceGrid buildBelowTauGrid(const Volume& v, const TransferTable& table, Real tau,
                                 bool alphaZeroToo, int blockSize) {
  return buildBlockGrid(v, blockSize, [&](float vmin, float vmax) {
    return sampleUpperBound(vmin, vmax) < double(tau) &&
           (!alphaZeroToo || table.maxAlphaOver(vmin, vmax) == 0.0f);
  });
}

}  // namespace vs
