// @brief Meshes on the GPU, the twin of reference/mesh_scene.{h,cpp} (a hit's t and normal from
// the triangle's plane), reference/mesh_shadow.{h,cpp} (the meshes' light-space depth map and
// its test) and shadeMesh in reference/renderer.cpp. The rasterizer finds the triangle (the
// CPU asks Embree); t and the normal then come from the same formulas on both sides.
// Triangles live in an RGBA32F texture, four texels each: v0, v1, v2 (world xyz), albedo.
// Frame.meshParams = (meshes present, triangles, texture width, -); Frame.meshDepth = (camera
// pass depth scale, light pass depth scale, -, -).

layout(binding = 8) uniform sampler2D uMeshTriangles;

vec4 meshTexel(int k) {
  int w = meshParams.z;
  return texelFetch(uMeshTriangles, ivec2(k % w, k / w), 0);
}

#ifdef VS_STAGE_VERTEX
// The mesh passes draw 3 vertices per triangle; each carries its triangle's index.
flat out int vTriangle;
void main() {
  int tri = gl_VertexID / 3;
  vec3 pWorld = meshTexel(4 * tri + gl_VertexID % 3).xyz;
#ifdef VS_PASS_MESH_LIGHT
  gl_Position = lightClipFromWorld * vec4(pWorld, 1.0);
#else
  gl_Position = clipFromWorld * vec4(pWorld, 1.0);
#endif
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
// triangleNormal / planeHit (reference/mesh_scene.h).
vec3 triangleNormal(vec3 v0, vec3 v1, vec3 v2) { return normalize3(cross3(v1 - v0, v2 - v0)); }
float planeHit(vec3 o, vec3 d, vec3 v0, vec3 n) { return dot3(v0 - o, n) / dot3(d, n); }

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
flat in int vTriangle;
layout(location = 0) out vec4 outMeshDepth;
// buildMeshDepthMap: the light distance of the texel ray's hit on the nearest triangle.
void main() {
  vec3 originWorld, dirWorld;
  texelRay(int(gl_FragCoord.x), int(gl_FragCoord.y), mapRes.xy, originWorld, dirWorld);
  vec3 v0 = meshTexel(4 * vTriangle).xyz, v1 = meshTexel(4 * vTriangle + 1).xyz,
       v2 = meshTexel(4 * vTriangle + 2).xyz;
  float t = planeHit(originWorld, dirWorld, v0, triangleNormal(v0, v1, v2));
  outMeshDepth = vec4(t, 0.0, 0.0, 0.0);
  gl_FragDepth = clamp(t * meshDepth.y, 0.0, 1.0);
}
#endif

#endif
