#include "mesh/mesh_tiles.h"

#include <algorithm>
#include <cmath>

#include "techniques/shadow_map.h"

namespace vs {
namespace {

// Every triangle's corners and unit normal, in the global numbering.
void flatten(const MeshScene& meshes, MeshTiles& t) {
  for (const TriangleMesh& m : meshes.meshes())
    for (const glm::uvec3& tri : m.triangles) {
      const vec3 v0(m.positionsWorld[tri.x]), v1(m.positionsWorld[tri.y]),
          v2(m.positionsWorld[tri.z]);
      t.corners.insert(t.corners.end(), {v0, v1, v2});
      t.normals.push_back(triangleNormal(v0, v1, v2));
    }
}

bool finite(vec3 v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// The texel range [lo, hi] a triangle's footprint (grown by the margin) touches, clamped to the
// map; false when it has no footprint (a corner at or behind a point light's plane).
bool footprint(const LightSpace& ls, ivec3 res, const vec3* v, glm::ivec2& lo, glm::ivec2& hi) {
  vec2 mn(std::numeric_limits<Real>::max()), mx(-std::numeric_limits<Real>::max());
  for (int k = 0; k < 3; ++k) {
    if (!ls.directional &&
        !(glm::dot(v[k] - ls.centreWorld, ls.forwardWorld) + ls.distanceWorld > Real(0)))
      return false;
    const vec2 xy = ls.mapFromWorld(v[k], res);
    if (!std::isfinite(xy.x) || !std::isfinite(xy.y)) return false;
    mn = glm::min(mn, xy);
    mx = glm::max(mx, xy);
  }
  // Clamped in floating point first, so no out-of-range value is converted to int.
  const vec2 top(Real(res.x - 1), Real(res.y - 1));
  const vec2 a = glm::clamp(mn - kMeshTileMarginTexels, vec2(0), top);
  const vec2 b = glm::clamp(mx + kMeshTileMarginTexels, vec2(0), top);
  lo = glm::ivec2(int(std::floor(a.x)), int(std::floor(a.y)));
  hi = glm::ivec2(int(std::floor(b.x)), int(std::floor(b.y)));
  return true;
}

}  // namespace

MeshTiles binMeshTriangles(const MeshScene& meshes, const LightSpace& ls, ivec3 res) {
  MeshTiles t;
  t.tilesX = meshTilesAcross(res.x);
  t.tilesY = meshTilesAcross(res.y);
  flatten(meshes, t);
  // Step 1: each tile's list, triangles in index order.
  std::vector<std::vector<int32_t>> lists(size_t(t.tilesX) * size_t(t.tilesY));
  for (size_t tri = 0; tri < t.normals.size(); ++tri) {
    if (!finite(t.normals[tri])) continue;  // degenerate: no plane, never hit
    glm::ivec2 lo(0), hi(res.x - 1, res.y - 1);
    if (!footprint(ls, res, &t.corners[3 * tri], lo, hi))
      lo = glm::ivec2(0), hi = glm::ivec2(res.x - 1, res.y - 1);
    for (int ty = lo.y / kMeshTileTexels; ty <= hi.y / kMeshTileTexels; ++ty)
      for (int tx = lo.x / kMeshTileTexels; tx <= hi.x / kMeshTileTexels; ++tx)
        lists[size_t(ty) * size_t(t.tilesX) + size_t(tx)].push_back(int32_t(tri));
  }
  // Step 2: the offsets, then the lists.
  const size_t header = lists.size() + 1;
  t.words.reserve(header);
  size_t at = header;
  for (const auto& l : lists) {
    t.words.push_back(int32_t(at));
    at += l.size();
  }
  t.words.push_back(int32_t(at));
  for (const auto& l : lists) t.words.insert(t.words.end(), l.begin(), l.end());
  return t;
}

float meshDepthTexel(const MeshTiles& tiles, const LightSpace& ls, ivec3 res, int i, int j) {
  vec3 originWorld, dirWorld;
  ls.texelRay(i, j, res, originWorld, dirWorld);
  const int tile = tiles.tileOf(i, j);
  Real nearest = Real(kNoHit);
  for (int32_t k = tiles.words[size_t(tile)]; k < tiles.words[size_t(tile) + 1]; ++k) {
    const size_t tri = size_t(tiles.words[size_t(k)]);
    const vec3* v = &tiles.corners[3 * tri];
    Real t;
    // Strictly nearer: on a tie the first in index order stays (the same t either way).
    if (rayTriangleHit(originWorld, dirWorld, v[0], v[1], v[2], tiles.normals[tri], Real(0),
                       Real(kNoHit), t) &&
        t < nearest)
      nearest = t;
  }
  return float(nearest);
}

}  // namespace vs
