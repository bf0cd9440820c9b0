// @brief The mesh fuzz targets: one input is one mesh file, read through loadMeshes (the PLY
// pre-check, then assimp), and a mesh that loads must be what Embree is given: finite vertices
// and triangle indices below the vertex count.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "base/error.h"
#include "fuzz_util.h"
#include "mesh/mesh.h"

namespace vs::fuzz {

inline void fuzzMeshFile(const uint8_t* data, size_t size, const std::string& fileName) {
  clearScratch();
  MeshDesc desc;
  desc.file = writeScratch(fileName, std::string_view(reinterpret_cast<const char*>(data), size));
  std::vector<TriangleMesh> meshes;
  try {
    meshes = loadMeshes({desc}, (scratchDir() / "scene.json").string());
  } catch (const InputError&) {
    return;
  }
  for (const TriangleMesh& m : meshes) {
    for (const auto& p : m.positionsWorld)
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) std::abort();
    for (const auto& t : m.triangles)
      for (int c = 0; c < 3; ++c)
        if (t[c] >= m.positionsWorld.size()) std::abort();
  }
}

}  // namespace vs::fuzz
