#include "mesh/mesh_shadow.h"

#include <tbb/parallel_for.h>

#include "mesh/mesh_tiles.h"

namespace vs {

ShadowMap buildMeshDepthMap(const MeshScene& meshes, const LightSpace& ls, ivec3 res) {
  ShadowMap map;
  map.res = ivec3(res.x, res.y, 1);
  map.depth.assign(size_t(res.x) * size_t(res.y), kNoHit);
  const MeshTiles tiles = binMeshTriangles(meshes, ls, map.res);
  tbb::parallel_for(0, res.y, [&](int j) {
    for (int i = 0; i < res.x; ++i)
      map.depth[size_t(j) * size_t(res.x) + size_t(i)] = meshDepthTexel(tiles, ls, map.res, i, j);
  });
  return map;
}

Real meshShadowExact(const MeshScene& meshes, const LightSpace& ls, Real nearWorld, vec3 pWorld) {
  vec3 toLight = ls.directional ? ls.toLightWorld : stableNormalize(ls.positionWorld - pWorld);
  return meshes.occluded(pWorld, toLight, nearWorld, ls.distanceToLight(pWorld)) ? Real(0)
                                                                                 : Real(1);
}

}  // namespace vs
