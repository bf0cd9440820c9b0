// @brief Deep shadow maps for semi-transparent occluders (the paper's section 3.3), the twin of
// reference/techniques/deep_shadow_map.{h,cpp}: one light-space pass builds every texel's polyline with the
// slope-window chord test and writes it into the 4 layers of an RGBA32F array target, two
// (distance, alpha) vertices a layer, and the vertex count into an R32F target; the lookup
// interpolates the polyline of the texel containing the point.

layout(binding = 4) uniform sampler2DArray uDeepLayers;  // layer l: vertices 2l, 2l+1
layout(binding = 5) uniform sampler2D uDeepCount;        // R32F: vertices used

// Builds the polyline of one texel into `verts`; returns its length.
int buildDeepShadowTexel(int i, int j, out vec2 verts[kMaxDeepLayers]) {
  for (int k = 0; k < kMaxDeepLayers; ++k) verts[k] = vec2(0.0);
  int layers = mapRes.w, maxSegmentSamples = deepParams.x;
  float epsilon = technique.y, stepWorld = feeler.y, tau = feeler.w;
  // Step 1: the texel's ray against the volume box.
  vec3 originWorld, dirWorld;
  texelRay(i, j, mapRes.xy, originWorld, dirWorld);
  float tNear, tFar;
  if (!intersectBox(originWorld, dirWorld, boxMinWorld.xyz, boxMaxWorld.xyz, tNear, tFar)) return 0;
  float tEntry = max(tNear, 0.0);
  // An opaque mesh ends the texel's ray (the mesh itself is the separate mesh depth test).
  float tStopWorld = meshDepthTexel(i, j);
  int n = max(sampleCount(tEntry, min(tFar, tStopWorld), stepWorld), 0);
  int count = 0;
  float alpha = 0.0;  // opacity in front of the current sample
  // The open segment: its start vertex, the admissible slope window, the previous sample.
  float vt = 0.0, va = 0.0, slopeLo = 0.0, slopeHi = 0.0, prevT = 0.0, prevA = 0.0;
  int segmentStart = 0;
  bool hit = false;
  for (int k = 0; k < n; ++k) {
    precise float t = tEntry + float(k) * stepWorld;
    precise vec3 qWorld = originWorld + t * dirWorld;
    float intensity = sampleVolume(uVolume, dims.xyz, dimsReal.xyz, texFromWorld(qWorld));
    if (!hit) {
      // Step 2: the first hit becomes layer 0.
      if (intensity >= tau) {
        hit = true;
        verts[count++] = vec2(t, alpha);
        vt = t, va = alpha, segmentStart = k;
        slopeLo = -kFar, slopeHi = kFar;
        if (count == layers) return count;
      }
    } else {
      // Step 3: extend the segment while its chord stays within +-epsilon.
      float slope = (alpha - va) / (t - vt);
      if (slope < slopeLo || slope > slopeHi || k - segmentStart > maxSegmentSamples) {
        verts[count++] = vec2(prevT, prevA);
        if (count == layers) return count;
        vt = prevT, va = prevA, segmentStart = k - 1;
        slopeLo = -kFar, slopeHi = kFar;
      }
      slopeLo = max(slopeLo, (alpha - epsilon - va) / (t - vt));
      slopeHi = min(slopeHi, (alpha + epsilon - va) / (t - vt));
    }
    prevT = t, prevA = alpha;
    // Step 4: accumulate this sample's absorption for the samples behind it.
    float a = sampleTransfer(intensity).a;
    if (a > 0.0) {
      precise float sum = alpha + (1.0 - alpha) * correctOpacity(a, feeler.z);
      alpha = sum;
    }
  }
  // Step 5: the last sample closes the polyline.
  if (hit && count < layers && verts[count - 1].x < prevT) verts[count++] = vec2(prevT, prevA);
  return count;
}

// Vertex k of texel (i, j).
vec2 deepVertex(int i, int j, int k) {
#ifdef VS_FAULT_DEEP_SHADOW_LAYER_OFF_BY_ONE
  k += 1;  // the deliberately wrong variant of the parity tests
#endif
  vec4 pair = texelFetch(uDeepLayers, ivec3(i, j, k / 2), 0);
  return (k % 2) == 0 ? pair.xy : pair.zw;
}

// Alpha of a polyline at light distance d.
float deepShadowAlpha(int i, int j, int count, float d) {
  if (count == 0) return 0.0;
  vec2 v0 = deepVertex(i, j, 0);
  if (d <= v0.x) return v0.y;
  for (int k = 1; k < count; ++k) {
    vec2 vk = deepVertex(i, j, k);
    if (d < vk.x) {
      vec2 vp = deepVertex(i, j, k - 1);
      float w = (d - vp.x) / (vk.x - vp.x);
      return lerp(vp.y, vk.y, w);
    }
  }
  return deepVertex(i, j, count - 1).y;
}

// `technique.x` (the bias) moves the lookup towards the light, out of the receiver's shell.
float deepShadowLookup(vec3 pWorld, inout int layersUsed) {
  // Step 1: the texel containing the point.
  vec2 xy = mapFromWorld(pWorld, mapRes.xy);
  int i = clamp(int(floor(xy.x)), 0, mapRes.x - 1);
  int j = clamp(int(floor(xy.y)), 0, mapRes.y - 1);
  // Step 2: interpolate the polyline at the point's light distance.
  int count = int(texelFetch(uDeepCount, ivec2(i, j), 0).r);
  layersUsed = count;
  return 1.0 - deepShadowAlpha(i, j, count, lightDistance(pWorld) - technique.x);
}

#ifdef VS_PASS_DEEP_SHADOW_MAP
layout(location = 0) out vec4 outLayer0;
layout(location = 1) out vec4 outLayer1;
layout(location = 2) out vec4 outLayer2;
layout(location = 3) out vec4 outLayer3;
layout(location = 4) out vec4 outCount;
void main() {
  vec2 v[kMaxDeepLayers];
  int count = buildDeepShadowTexel(int(gl_FragCoord.x), int(gl_FragCoord.y), v);
  outLayer0 = vec4(v[0], v[1]);
  outLayer1 = vec4(v[2], v[3]);
  outLayer2 = vec4(v[4], v[5]);
  outLayer3 = vec4(v[6], v[7]);
  outCount = vec4(float(count), 0.0, 0.0, 0.0);
}
#endif
