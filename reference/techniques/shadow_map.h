// @brief Shadow mapping for opaque occluders (the paper's section 3.2): one ray per map texel
// centre from the light finds the first sample with intensity >= tau and stores its light
// distance; a point is lit when its light distance <= stored depth + bias. Percentage-closer
// filtering averages that test over k x k texels around the point (k = 1: the hard shadow).
#pragma once

#include <limits>
#include <vector>

#include "march/light_space.h"
#include "techniques/shadow_rays.h"

namespace vs {

struct ShadowMap {
  ivec3 res{0};              // texels on x, y (z = 1)
  std::vector<float> depth;  // light distance of the first hit; +max where none
  float at(int i, int j) const { return depth[size_t(j) * size_t(res.x) + size_t(i)]; }
};

constexpr float kNoHit = std::numeric_limits<float>::max();

// The map's rays march with the feeler's step and threshold; built in parallel over rows.
ShadowMap buildShadowMap(const RaycastSetup& s, const LightSpace& ls, const FeelerSetup& f,
                         ivec3 res);

// First sample at or above tau along map texel (i, j): its light distance, or kNoHit.
Real shadowMapTexelDepth(const RaycastSetup& s, const LightSpace& ls, const FeelerSetup& f,
                         ivec3 res, int i, int j);

VS_INLINE Real shadowMapLookup(const ShadowMap& map, const LightSpace& ls, int pcfSize,
                               Real biasWorld, vec3 pWorld) {
  // Step 1: the point in map texels and light distance.
  vec2 xy = ls.mapFromWorld(pWorld, map.res);
  Real d = ls.lightDistance(pWorld);
  // Step 2: the k x k texels nearest the point (k = 1: the texel containing it).
  int i0 = int(std::floor(xy.x - Real(pcfSize - 1) * Real(0.5)));
  int j0 = int(std::floor(xy.y - Real(pcfSize - 1) * Real(0.5)));
  // Step 3: percentage-closer filtering of the depth test.
  int lit = 0;
  for (int dj = 0; dj < pcfSize; ++dj)
    for (int di = 0; di < pcfSize; ++di) {
      int i = std::clamp(i0 + di, 0, map.res.x - 1), j = std::clamp(j0 + dj, 0, map.res.y - 1);
      if (d <= Real(map.at(i, j)) + biasWorld) ++lit;
    }
  return Real(lit) / Real(pcfSize * pcfSize);
}

}  // namespace vs
