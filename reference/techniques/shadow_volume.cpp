#include "techniques/shadow_volume.h"

#include <tbb/parallel_for.h>

#include <atomic>
#include <utility>

namespace vs {

ShadowVolume buildShadowVolume(const RaycastSetup& s, ivec3 res,
                               const std::function<Real(vec3)>& shadowAt,
                               const ProgressFn& progress, std::vector<uint8_t> cells) {
  ShadowVolume v;
  v.res = res;
  v.factor.assign(size_t(res.x) * size_t(res.y) * size_t(res.z), kUnbuiltShadowCell);
  v.built = std::move(cells);
  std::atomic<size_t> slices{0};
  tbb::parallel_for(0, res.z, [&](int z) {
    for (int y = 0; y < res.y; ++y)
      for (int x = 0; x < res.x; ++x) {
        const size_t k = size_t(x) + size_t(res.x) * (size_t(y) + size_t(res.y) * size_t(z));
        if (v.cellBuilt(k)) v.factor[k] = float(shadowAt(shadowCellWorld(s, res, x, y, z)));
      }
    size_t done = ++slices;
    if (progress) progress(done, size_t(res.z));
  });
  return v;
}

}  // namespace vs
