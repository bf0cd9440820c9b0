// @brief The scene's triangle meshes in an Embree BVH: closest hits for primary rays and map
// texel rays, occlusion rays for exact shadows. Built only when a scene has meshes; a scene
// without meshes creates no Embree device (see meshDevicesCreated()).
#pragma once

#include <atomic>
#include <memory>
#include <vector>

#include "mesh.h"

namespace vs {

struct MeshHit {
  Real t = 0;           // ray parameter of the hit (world units for a unit direction)
  vec3 normalWorld{0};  // unit geometric normal, turned to face the ray's origin
  int mesh = -1;        // index into the scene's meshes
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
  vec3 boundsMin_{0}, boundsMax_{0};
};

// Embree devices this process has created: lets a test check that a mesh-free scene made none.
int meshDevicesCreated();

}  // namespace vs
