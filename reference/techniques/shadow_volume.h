// @brief The paper's "PP" caching: a technique's shadow factor computed once per cell centre of
// a 3D shadow volume over the volume box and fetched with trilinear interpolation (texel
// centres, clamp-to-edge, as the GPU's render-to-3D-texture result is sampled). At cell centres
// the cached factor equals the uncached technique's.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "kernels/common.h"
#include "march/raycaster.h"

namespace vs {

// What a cell left out of a sparse build holds (reference/techniques/shadow_volume_sparse.h): no lookup
// fetches it. Outside S's range [0, 1], so a fetch would show in the pixels.
constexpr float kUnbuiltShadowCell = -1.0f;

struct ShadowVolume {
  ivec3 res{0};
  std::vector<float> factor;   // S per cell, x fastest
  std::vector<uint8_t> built;  // empty: every cell built; else 1 where built
  bool cellBuilt(size_t k) const { return built.empty() || built[k] != 0; }
  VolumeTexture texture() const { return makeVolumeTexture(factor.data(), res); }
};

// World position of cell (x, y, z)'s centre.
inline vec3 shadowCellWorld(const RaycastSetup& s, ivec3 res, int x, int y, int z) {
  vec3 texCoord = (vec3(Real(x), Real(y), Real(z)) + Real(0.5)) / vec3(res);
  return s.boxMinWorld + texCoord * (s.boxMaxWorld - s.boxMinWorld);
}

// Progress of long builds: (units done, units in all), called from worker threads.
using ProgressFn = std::function<void(size_t, size_t)>;

// Fills every cell with shadowAt(cell centre), in parallel over slices; with `cells` (1 per
// cell to build, x fastest; empty: every cell, as ShadowVolume::built) only those, the rest
// kUnbuiltShadowCell. The mask is taken over, not copied.
ShadowVolume buildShadowVolume(const RaycastSetup& s, ivec3 res,
                               const std::function<Real(vec3)>& shadowAt,
                               const ProgressFn& progress = {}, std::vector<uint8_t> cells = {});

VS_INLINE Real shadowVolumeLookup(const VolumeTexture& shadowTexture, const RaycastSetup& s,
                                  vec3 pWorld) {
  return sampleVolume(shadowTexture, s.texFromWorld(pWorld));
}

}  // namespace vs
