// @brief Which triangles a mesh-map texel's ray can meet: the map cut into square tiles of
// kMeshTileTexels texels, each listing, in index order, the triangles whose light-space
// footprint grown by kMeshTileMarginTexels touches it. The lists only cull: a texel's depth is
// the closest hit of the exact test (rayTriangleHit) over its tile's list, and every triangle
// that test can report is listed, so the map is the one a test of every triangle gives. The
// GPU's mesh light pass reads the same lists (`words`, uploaded as one int buffer), so both
// sides test the same triangles in the same order.
//
// Why the margin suffices: the test's float error (edge sides, the texel ray, mapFromWorld) is
// a few ulp of the scene's size, about 1e-6 of the light-space radius r, while a texel is
// 2 r / res wide: under a tenth of the one-texel margin for any res below 1e5.
#pragma once

#include <cstdint>
#include <vector>

#include "march/light_space.h"
#include "mesh/mesh_scene.h"
#include "mesh/ray_triangle.h"

namespace vs {

constexpr int kMeshTileTexels = 8;               // a tile's side, in map texels
constexpr Real kMeshTileMarginTexels = Real(1);  // footprint growth, in texels (see above)

// Tiles across a map side of `texels` (the last one partly outside the map).
constexpr int meshTilesAcross(int texels) {
  return (texels + kMeshTileTexels - 1) / kMeshTileTexels;
}

struct MeshTiles {
  int tilesX = 0, tilesY = 0;
  // words[k] .. words[k + 1] (k = row-major tile index) is where tile k's list lies in `words`;
  // the lists follow the tilesX * tilesY + 1 offsets.
  std::vector<int32_t> words;
  std::vector<vec3> corners;  // 3 a triangle, in the global numbering (MeshHit::triangle)
  std::vector<vec3> normals;  // triangleNormal of each; degenerate triangles are in no list

  int tileOf(int i, int j) const { return (j / kMeshTileTexels) * tilesX + i / kMeshTileTexels; }
};

// The tiles of a map of `res` texels for the meshes seen from `ls`. A point light's triangle
// with a corner at or behind the light's plane (no footprint) is listed in every tile.
MeshTiles binMeshTriangles(const MeshScene& meshes, const LightSpace& ls, ivec3 res);

// Texel (i, j) of the mesh depth map of `res`: the nearest rayTriangleHit of the texel's ray
// over its tile's list (kNoHit: none), as the GPU's mesh light pass computes it.
float meshDepthTexel(const MeshTiles& tiles, const LightSpace& ls, ivec3 res, int i, int j);

}  // namespace vs
