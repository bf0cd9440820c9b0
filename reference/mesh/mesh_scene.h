// @brief The scene's triangle meshes in an Embree BVH: closest hits for primary rays and map
// texel rays, occlusion rays for exact shadows. Built only when a scene has meshes; a scene
// without meshes creates no Embree device (see meshDevicesCreated()).
#pragma once

#include <atomic>
#include <memory>
#include <vector>

#include "kernels/common.h"
#include "mesh/mesh.h"

namespace vs {

// The unit normal of triangle (v0, v1, v2), counter-clockwise front.
VS_INLINE vec3 triangleNormal(vec3 v0, vec3 v1, vec3 v2) {
  return glm::normalize(glm::cross(v1 - v0, v2 - v0));
}
// The ray parameter where o + t d meets the plane through v0 with normal n.
VS_INLINE Real planeHit(vec3 o, vec3 d, vec3 v0, vec3 n) {
  return glm::dot(v0 - o, n) / glm::dot(d, n);
}

struct MeshHit {
  Real t = 0;           // ray parameter of the hit (world units for a unit direction)
  vec3 normalWorld{0};  // unit geometric normal, turned to face the ray's origin
  int mesh = -1;        // index into the scene's meshes
  int triangle = -1;    // index over all meshes' triangles, in order (the GPU's numbering)
};

class MeshScene {
 public:
  explicit MeshScene(std::vector<TriangleMesh> meshes);
  ~MeshScene();
  MeshScene(const MeshScene&) = delete;
  MeshScene& operator=(const MeshScene&) = delete;

  // The closest hit with t in [tNear, tFar]; false when there is none.
  bool intersect(vec3 originWorld, vec3 dirWorld, Real tNear, Real tFar, MeshHit& hit) const;
  // Whether any triangle lies on the ray with t in [tNear, tFar].
  bool occluded(vec3 originWorld, vec3 dirWorld, Real tNear, Real tFar) const;

  const std::vector<TriangleMesh>& meshes() const { return meshes_; }
  vec3 boundsMinWorld() const { return boundsMin_; }
  vec3 boundsMaxWorld() const { return boundsMax_; }
  size_t triangleCount() const;

 private:
  struct Embree;
  std::unique_ptr<Embree> embree_;
  std::vector<TriangleMesh> meshes_;
  std::vector<int> firstTriangle_;  // per mesh, the global index of its first triangle
  vec3 boundsMin_{0}, boundsMax_{0};
};

// Embree devices this process has created: lets a test check that a mesh-free scene made none.
int meshDevicesCreated();

}  // namespace vs
