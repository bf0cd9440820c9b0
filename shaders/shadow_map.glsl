// @brief Shadow mapping for opaque occluders (the paper's section 3.2), the twin of
// reference/techniques/shadow_map.{h,cpp}: the light-space pass (one ray per map texel centre, drawn as a
// full-viewport triangle into an R32F target) and the lookup with percentage-closer filtering
// by explicit texelFetch. Frame.mapRes = (texels x, texels y, pcf, layers).

layout(binding = 3) uniform sampler2D uShadowMap;  // R32F light distance of the first hit

// First sample at or above tau along map texel (i, j): its light distance, or kNoHit.
float shadowMapTexelDepth(int i, int j) {
  // Step 1: the texel's ray against the volume box.
  vec3 originWorld, dirWorld;
  texelRay(i, j, mapRes.xy, originWorld, dirWorld);
  float tNear, tFar;
  if (!intersectBox(originWorld, dirWorld, boxMinWorld.xyz, boxMaxWorld.xyz, tNear, tFar))
    return kNoHit;
  float tEntry = max(tNear, 0.0);
  int n = sampleCount(tEntry, tFar, feeler.y);
  // Step 2: the first sample at or above the threshold.
  for (int k = 0; k < n; ++k) {
    precise float t = tEntry + float(k) * feeler.y;
    precise vec3 qWorld = originWorld + t * dirWorld;
    if (sampleVolume(uVolume, dims.xyz, dimsReal.xyz, texFromWorld(qWorld)) >=
        feeler.w)
      return t;
  }
  return kNoHit;
}

float shadowMapLookup(vec3 pWorld) {
  int pcfSize = mapRes.z;
  float biasWorld = technique.x;
  // Step 1: the point in map texels and light distance.
  vec2 xy = mapFromWorld(pWorld, mapRes.xy);
  float d = lightDistance(pWorld);
  // Step 2: the k x k texels nearest the point (k = 1: the texel containing it).
  precise vec2 corner = xy - float(pcfSize - 1) * 0.5;
  int i0 = int(floor(corner.x));
  int j0 = int(floor(corner.y));
#ifdef VS_FAULT_PCF_SHIFTED
  i0 += 1;  // the deliberately wrong variant of the parity tests
#endif
  // Step 3: percentage-closer filtering of the depth test.
  int lit = 0;
  for (int dj = 0; dj < pcfSize; ++dj)
    for (int di = 0; di < pcfSize; ++di) {
      int i = clamp(i0 + di, 0, mapRes.x - 1), j = clamp(j0 + dj, 0, mapRes.y - 1);
      if (d <= texelFetch(uShadowMap, ivec2(i, j), 0).r + biasWorld) ++lit;
    }
  return float(lit) / float(pcfSize * pcfSize);
}

#ifdef VS_PASS_SHADOW_MAP
layout(location = 0) out vec4 outShadowDepth;
// One fragment per map texel: texel (i, j) is window pixel (i, j), row 0 at the bottom as in
// the reference's texelRay (j = 0 at sy = -1).
void main() {
  int i = int(gl_FragCoord.x), j = int(gl_FragCoord.y);
  // Meshes are occluders at their own depth.
  outShadowDepth = vec4(min(shadowMapTexelDepth(i, j), meshDepthTexel(i, j)), 0.0, 0.0, 0.0);
}
#endif
