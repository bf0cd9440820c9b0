// @brief Meshes as shadow casters. Discrete mode represents them as a GPU does: a light-space
// depth map of the meshes alone, one ray per texel centre (mesh_tiles.h: rayTriangleHit on its
// tile's triangles, the GPU's light pass runs the same), tested at the texel containing a point:
// lit when its light distance <= depth + bias. The shadow map holds min(volume depth, mesh
// depth); the deep shadow map's texel rays stop at the mesh depth and its lookup multiplies this
// test in; feelers multiply it in with their offset as the bias. Exact mode traces an Embree
// occlusion ray from the point to the light.
#pragma once

#include "march/light_space.h"
#include "mesh/mesh_scene.h"
#include "techniques/shadow_map.h"

namespace vs {

// Mesh depth per texel of a map of `res` (kNoHit where no mesh is hit).
ShadowMap buildMeshDepthMap(const MeshScene& meshes, const LightSpace& ls, ivec3 res);

VS_INLINE Real meshShadowLookup(const ShadowMap& meshMap, const LightSpace& ls, Real biasWorld,
                                vec3 pWorld) {
  return shadowMapLookup(meshMap, ls, 1, biasWorld, pWorld);
}

// 0 when a mesh lies between the point and the light (beyond `nearWorld`, which keeps a mesh
// surface point from hitting its own triangle), else 1.
Real meshShadowExact(const MeshScene& meshes, const LightSpace& ls, Real nearWorld, vec3 pWorld);

}  // namespace vs
