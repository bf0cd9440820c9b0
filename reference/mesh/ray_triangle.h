// @brief The mesh depth map's ray-triangle test, defined here rather than left to Embree so the
// GPU (shaders/mesh.glsl, operation for operation) computes the same bits.
#pragma once

#include "mesh/mesh_scene.h"

namespace vs {

// Which side of the directed edge (a, b) the ray o + t d passes: dot(d, (a - o) x (b - o)). The
// same edge walked the other way, (b, a), gives exactly the negation (x - y = -(y - x) and
// x * y = y * x in IEEE arithmetic, glm::cross's operation order), so a ray through an edge that
// two triangles share is inside one of them or on the edge of both: never in a crack.
VS_INLINE Real edgeSide(vec3 o, vec3 d, vec3 a, vec3 b) {
  return glm::dot(d, glm::cross(a - o, b - o));
}

// Whether the ray meets either face of (v0, v1, v2), edges and corners included (all three edge
// sides >= 0, or all <= 0), at t = planeHit in [tNear, tFar]. `n` is the triangle's finite unit
// normal (triangleNormal; a degenerate triangle has none and is never tested). A ray in the
// triangle's plane (dot(d, n) = 0) misses it.
VS_INLINE bool rayTriangleHit(vec3 o, vec3 d, vec3 v0, vec3 v1, vec3 v2, vec3 n, Real tNear,
                              Real tFar, Real& t) {
  const Real e0 = edgeSide(o, d, v0, v1), e1 = edgeSide(o, d, v1, v2), e2 = edgeSide(o, d, v2, v0);
  const bool front = e0 >= Real(0) && e1 >= Real(0) && e2 >= Real(0);
  const bool back = e0 <= Real(0) && e1 <= Real(0) && e2 <= Real(0);
  if (!(front || back) || glm::dot(d, n) == Real(0)) return false;
  t = planeHit(o, d, v0, n);
  return t >= tNear && t <= tFar;
}

}  // namespace vs
