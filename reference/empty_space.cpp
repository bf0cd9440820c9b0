#include "empty_space.h"

#include <tbb/parallel_for.h>

#include <algorithm>

namespace vs {

size_t EmptySpaceGrid::emptyCount() const {
  return size_t(std::count(empty.begin(), empty.end(), uint8_t(1)));
}

EmptySpaceGrid buildEmptySpaceGrid(const Volume& v, const TransferTable& table, int blockSize) {
  EmptySpaceGrid g;
  g.blockSize = blockSize;
  g.invBlockSize = Real(1) / Real(blockSize);
  g.blocks = (v.dims + blockSize - 1) / blockSize;
  g.empty.assign(size_t(g.blocks.x) * g.blocks.y * g.blocks.z, 0);
  tbb::parallel_for(0, g.blocks.z, [&](int bz) {
    for (int by = 0; by < g.blocks.y; ++by)
      for (int bx = 0; bx < g.blocks.x; ++bx) {
        ivec3 b(bx, by, bz);
        ivec3 lo = glm::max(b * blockSize - 1, ivec3(0));
        ivec3 hi = glm::min((b + 1) * blockSize + 1, v.dims - 1);
        float vmin = 1e30f, vmax = -1e30f;
        for (int z = lo.z; z <= hi.z; ++z)
          for (int y = lo.y; y <= hi.y; ++y)
            for (int x = lo.x; x <= hi.x; ++x) {
              float s = v.at(x, y, z);
              vmin = std::min(vmin, s);
              vmax = std::max(vmax, s);
            }
        g.empty[size_t(bx) + size_t(g.blocks.x) * (size_t(by) + size_t(g.blocks.y) * bz)] =
            table.maxAlphaOver(vmin, vmax) == 0.0f ? 1 : 0;
      }
  });
  return g;
}

}  // namespace vs
