// @brief Triangle meshes in world space: read from OBJ or PLY through assimp, or generated
// (the built-in plane, box and torus), then placed by the scene's transform. Meshes are opaque
// occluders and receivers; mesh_scene.h traces them with Embree.
#pragma once

#include <string>
#include <vector>

#include "kernels/real.h"
#include "scene/scene.h"

namespace vs {

struct TriangleMesh {
  std::string name;                       // file path or builtin:<name>, for messages
  std::vector<glm::vec3> positionsWorld;  // vertices after the transform
  std::vector<glm::uvec3> triangles;      // indices into positionsWorld
  glm::vec3 color{0.8f};                  // Phong albedo
};

// The built-in shapes in object space: `plane` is the square [-1,1]^2 in y = 0, `box` the cube
// [-1,1]^3, `torus` the ring of major radius 1 and minor radius 0.25 around the y axis
// (64 x 32 quads: its silhouette is within 1 - cos(pi/64) = 1.2e-3 of the true torus).
TriangleMesh builtinMesh(const std::string& name);

// worldFromObject = translate * Rz * Ry * Rx * scale (the Euler angles apply x, then y, then z).
glm::dmat4 worldFromObject(const MeshDesc& desc);

// Reads and places every mesh of the scene. Throws InputError naming the file and the field
// `meshes[i].file` for unreadable, empty or non-finite meshes.
std::vector<TriangleMesh> loadMeshes(const std::vector<MeshDesc>& descs,
                                     const std::string& sceneSource);

}  // namespace vs
