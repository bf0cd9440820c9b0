// @brief Meshes on the GPU, the twin of reference/mesh/mesh_scene.{h,cpp} (a hit's t and normal from
// the triangle's plane, the ray-triangle test), reference/mesh/mesh_shadow.{h,cpp} (the meshes'
// light-space depth map and its test) and shadeMesh in reference/frame/pixel_driver.h. In the camera
// pass the rasterizer finds the triangle (the CPU asks Embree); t and the normal then come from
// the same formulas on both sides. The light pass runs the reference's own test on the
// reference's tile lists (reference/mesh/mesh_tiles.h), one fragment per texel centre.
// Triangles live in an RGBA32F texture, four texels each: v0, v1, v2 (world xyz), albedo.
// Frame.meshParams = (meshes present, triangles, texture width, tiles a row of the light
// pass's lists).

layout(binding = 8) uniform sampler2D uMeshTriangles;

vec4 meshTexel(int k) {
  int w = meshParams.z;
  return texelFetch(uMeshTriangles, ivec2(k % w, k / w), 0);
}

#ifdef VS_STAGE_VERTEX
// The camera pass draws 3 vertices per triangle; each carries its triangle's index.
flat out int vTriangle;
void main() {
  int tri = gl_VertexID / 3;
  vec3 pWorld = meshTexel(4 * tri + gl_VertexID % 3).xyz;
  gl_Position = clipFromWorld * vec4(pWorld, 1.0);
  vTriangle = tri;
}
#else

layout(binding = 9) uniform sampler2D uMeshHit;     // camera pass: triangle index, -1: none
layout(binding = 10) uniform sampler2D uMeshDepth;  // light pass: mesh light distance, kNoHit

// glm::cross, in glm's operation order.
vec3 cross3(vec3 x, vec3 y) {
  precise vec3 r = vec3(x.y * y.z - y.y * x.z, x.z * y.x - y.z * x.x, x.x * y.y - y.x * x.y);
  return r;
}
// triangleNormal / planeHit (reference/mesh/mesh_scene.h).
vec3 triangleNormal(vec3 v0, vec3 v1, vec3 v2) { return normalize3(cross3(v1 - v0, v2 - v0)); }
float planeHit(vec3 o, vec3 d, vec3 v0, vec3 n) { return dot3(v0 - o, n) / dot3(d, n); }

// edgeSide: which side of the directed edge (a, b) the ray passes; walked the other way the
// edge gives exactly the negation, so a shared edge leaves no crack.
float edgeSide(vec3 o, vec3 d, vec3 a, vec3 b) { return dot3(d, cross3(a - o, b - o)); }

// rayTriangleHit: either face, edges and corners included, t = planeHit in [tNear, tFar]; n is
// the triangle's finite unit normal.
bool rayTriangleHit(vec3 o, vec3 d, vec3 v0, vec3 v1, vec3 v2, vec3 n, float tNear, float tFar,
                    out float t) {
  float e0 = edgeSide(o, d, v0, v1), e1 = edgeSide(o, d, v1, v2), e2 = edgeSide(o, d, v2, v0);
  bool front = e0 >= 0.0 && e1 >= 0.0 && e2 >= 0.0;
  bool back = e0 <= 0.0 && e1 <= 0.0 && e2 <= 0.0;
  t = 0.0;
  if (!(front || back) || dot3(d, n) == 0.0) return false;
  t = planeHit(o, d, v0, n);
  return t >= tNear && t <= tFar;
}

// MeshScene::intersect for a known triangle: t, the normal turned to the ray's origin, albedo.
void meshHitOnRay(int tri, vec3 o, vec3 d, out float t, out vec3 normalWorld, out vec3 albedo) {
  vec3 v0 = meshTexel(4 * tri).xyz, v1 = meshTexel(4 * tri + 1).xyz,
       v2 = meshTexel(4 * tri + 2).xyz;
  vec3 n = triangleNormal(v0, v1, v2);
  t = planeHit(o, d, v0, n);
  normalWorld = dot3(n, d) > 0.0 ? -n : n;
  albedo = meshTexel(4 * tri + 3).rgb;
}

// The mesh depth of map texel (i, j) (kNoHit without meshes).
float meshDepthTexel(int i, int j) {
  return meshParams.x != 0 ? texelFetch(uMeshDepth, ivec2(i, j), 0).r : kNoHit;
}

// meshShadowLookup: the texel containing the point, lit when d <= depth + bias; 1 without meshes.
float meshShadow(vec3 pWorld, float biasWorld) {
  if (meshParams.x == 0) return 1.0;
  vec2 xy = mapFromWorld(pWorld, mapRes.xy);
  float d = lightDistance(pWorld);
  int i = clamp(int(floor(xy.x)), 0, mapRes.x - 1), j = clamp(int(floor(xy.y)), 0, mapRes.y - 1);
  return d <= meshDepthTexel(i, j) + biasWorld ? 1.0 : 0.0;
}

#ifdef VS_PASS_MESH_CAMERA
flat in int vTriangle;
layout(location = 0) out vec4 outTriangle;
// The visible triangle of each pixel (the depth test keeps the nearest).
void main() { outTriangle = vec4(float(vTriangle), 0.0, 0.0, 0.0); }
#endif

#ifdef VS_PASS_MESH_LIGHT
// The reference's tile lists (MeshTiles::words): per tile the range of its list, then the lists.
layout(std430, binding = 2) readonly buffer MeshTiles { int meshTiles[]; };
layout(location = 0) out vec4 outMeshDepth;
// meshDepthTexel: the nearest hit of the texel ray over its tile's triangles, in list order
// (strictly nearer replaces, so a tie keeps the first: the same t either way).
void main() {
  int i = int(gl_FragCoord.x), j = int(gl_FragCoord.y);
  vec3 originWorld, dirWorld;
  texelRay(i, j, mapRes.xy, originWorld, dirWorld);
  int tile = (j / kMeshTileTexels) * meshParams.w + i / kMeshTileTexels;
  float nearest = kNoHit;
  for (int k = meshTiles[tile]; k < meshTiles[tile + 1]; ++k) {
    int tri = meshTiles[k];
    vec3 v0 = meshTexel(4 * tri).xyz, v1 = meshTexel(4 * tri + 1).xyz,
         v2 = meshTexel(4 * tri + 2).xyz;
    float t;
    if (rayTriangleHit(originWorld, dirWorld, v0, v1, v2, triangleNormal(v0, v1, v2), 0.0, kNoHit,
                       t) &&
        t < nearest)
      nearest = t;
  }
  outMeshDepth = vec4(nearest, 0.0, 0.0, 0.0);
}
#endif

#endif
