#include "techniques/shadow_map.h"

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
  // Step 2: the first sample at or above the threshold, jumping the blocks below tau (their
  // samples cannot be it). A ray that meets none that reaches tau fetches no sample at all.
  uint64_t jumped = 0;
  const vec3 uO = s.texFromWorld(originWorld) * s.dimsReal - Real(0.5);
  const vec3 uD = dirWorld * s.invExtentWorld * s.dimsReal;
  for (int k = 0; k < n; ++k) {
    Real t = tEntry + Real(k) * f.stepWorld;
    vec3 texCoord = s.texFromWorld(originWorld + t * dirWorld);
    if (f.thresholdSkip) {
      const int next = std::min(jumpPastBlock(*f.thresholdSkip, texCoord * s.dimsReal - Real(0.5),
                                              uO, uD, tEntry, f.stepWorld, k),
                                n);
      if (next > k) {
        jumped += uint64_t(next - k);
        k = next - 1;
        continue;
      }
    }
    if (sampleVolume(s.volume, texCoord) >= f.tau) return countTexelSkips(f, jumped, n), t;
  }
  countTexelSkips(f, jumped, n);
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
