#include "shadow_map.h"

#include <tbb/parallel_for.h>

namespace vs {

Real shadowMapTexelDepth(const RaycastSetup& s, const LightSpace& ls, const FeelerSetup& f,
                         ivec3 res, int i, int j) {
  // Step 1: the texel's ray against the volume box.
  vec3 originWorld, dirWorld;
  ls.texelRay(i, j, res, originWorld, dirWorld);
  Real tNear, tFar;
  if (!intersectBox(originWorld, dirWorld, s.boxMinWorld, s.boxMaxWorld, tNear, tFar))
    return Real(kNoHit);
  Real tEntry = std::max(tNear, Real(0));
  const int n = sampleCount(tEntry, tFar, f.stepWorld);
  // Step 2: the first sample at or above the threshold.
  for (int k = 0; k < n; ++k) {
    Real t = tEntry + Real(k) * f.stepWorld;
    if (sampleVolume(s.volume, s.texFromWorld(originWorld + t * dirWorld)) >= f.tau) return t;
  }
  return Real(kNoHit);
}

ShadowMap buildShadowMap(const RaycastSetup& s, const LightSpace& ls, const FeelerSetup& f,
                         ivec3 res) {
  ShadowMap map;
  map.res = ivec3(res.x, res.y, 1);
  map.depth.resize(size_t(res.x) * size_t(res.y));
  tbb::parallel_for(0, res.y, [&](int j) {
    for (int i = 0; i < res.x; ++i)
      map.depth[size_t(j) * size_t(res.x) + size_t(i)] =
          float(shadowMapTexelDepth(s, ls, f, map.res, i, j));
  });
  return map;
}

}  // namespace vs
