#include "volume/empty_space.h"

#include <tbb/parallel_for.h>

#include <algorithm>

namespace vs {
namespace {

// Marks each block by `skippable(lo, hi)` over its widened value range.
template <class Skippable>
EmptySpaceGrid markBlocks(const BlockRanges& r, Skippable&& skippable) {
  EmptySpaceGrid g;
  g.blockSize = r.blockSize;
  g.invBlockSize = Real(1) / Real(r.blockSize);
  g.blocks = r.blocks;
  g.empty.resize(r.lo.size());
  for (size_t k = 0; k < r.lo.size(); ++k) g.empty[k] = skippable(r.lo[k], r.hi[k]) ? 1 : 0;
  g.emptyWords.assign(g.empty.begin(), g.empty.end());
  g.ranges = r;
  return g;
}

}  // namespace

size_t EmptySpaceGrid::emptyCount() const {
  return size_t(std::count(empty.begin(), empty.end(), uint8_t(1)));
}

BlockRanges blockRangesOf(const Volume& v, int blockSize) {
  BlockRanges r;
  r.blockSize = blockSize;
  r.blocks = (v.dims + blockSize - 1) / blockSize;
  const size_t count = size_t(r.blocks.x) * r.blocks.y * r.blocks.z;
  r.lo.assign(count, 0.0f);
  r.hi.assign(count, 0.0f);
  const ivec3 wLo = v.windowLo, wHi = v.windowLo + v.windowDims - 1;
  tbb::parallel_for(0, r.blocks.z, [&](int bz) {
    for (int by = 0; by < r.blocks.y; ++by)
      for (int bx = 0; bx < r.blocks.x; ++bx) {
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
        const size_t k = size_t(bx) + size_t(r.blocks.x) * (size_t(by) + size_t(r.blocks.y) * bz);
        r.lo[k] = vmin;
        r.hi[k] = vmax;
      }
  });
  return r;
}

EmptySpaceGrid buildEmptySpaceGrid(const BlockRanges& r, const TransferTable& table) {
  return markBlocks(r,
                    [&](float vmin, float vmax) { return table.maxAlphaOver(vmin, vmax) == 0.0f; });
}

EmptySpaceGrid buildEmptySpaceGrid(const Volume& v, const TransferTable& table, int blockSize) {
  return buildEmptySpaceGrid(blockRangesOf(v, blockSize), table);
}

EmptySpaceGrid buildBelowTauGrid(const BlockRanges& r, const TransferTable& table, Real tau,
                                 bool alphaZeroToo) {
  return markBlocks(r, [&](float vmin, float vmax) {
    return sampleUpperBound(vmin, vmax) < double(tau) &&
           (!alphaZeroToo || table.maxAlphaOver(vmin, vmax) == 0.0f);
  });
}

EmptySpaceGrid buildBelowTauGrid(const Volume& v, const TransferTable& table, Real tau,
                                 bool alphaZeroToo, int blockSize) {
  return buildBelowTauGrid(blockRangesOf(v, blockSize), table, tau, alphaZeroToo);
}

}  // namespace vs
