// @brief The GPU raycaster, the twin of reference/march/raycaster.h (beginRay / marchStep / endRay)
// and of Camera::generateRay. The rasterized back faces of the volume's box decide which pixels
// run (coverage); each fragment then recomputes its pixel-centre camera ray exactly as the CPU
// does and intersects it with the box (intersectBox), so entry point, step and every sample
// position are the reference's, not the interpolated face positions'. Back faces are drawn
// (front faces culled) so a camera inside the box still covers every pixel.

#ifdef VS_PASS_RAYCAST
layout(location = 0) out vec4 outColor;     // R, G, B, A
layout(location = 1) out vec4 outData;      // depth, samples, opacity, shadow
layout(location = 2) out vec4 outLight;     // light_distance, layers, mesh_triangle

#ifdef VS_TRACE
// One pixel's samples, for the parity oracle (gpu/shader_interface.h: TraceHeader, TraceRecord).
layout(std430, binding = 1) buffer Trace { vec4 traceHeader[2]; vec4 traceRecords[]; };
bool gTracing = false;
int gTraceCount = 0;
void traceSample(int i, float t, float intensity, vec4 rgba, float alpha, float shadow,
                 float layers, vec4 dst) {
  if (!gTracing || gTraceCount >= VS_MAX_TRACE_RECORDS) return;
  int r = 4 * gTraceCount++;
  traceRecords[r + 0] = vec4(float(i), t, intensity, alpha);
  traceRecords[r + 1] = rgba;
  traceRecords[r + 2] = vec4(shadow, layers, 0.0, 0.0);
  traceRecords[r + 3] = dst;
}
#define VS_TRACE_SAMPLE(i, t, intensity, rgba, alpha, shadow, layers, dst) \
  traceSample(i, t, intensity, rgba, alpha, shadow, layers, dst)
#else
#define VS_TRACE_SAMPLE(i, t, intensity, rgba, alpha, shadow, layers, dst)
#endif

// Camera::generateRay: the ray through the centre of pixel (px, py), py = 0 the top row.
void generateRay(int px, int py, out vec3 originWorld, out vec3 dirWorld) {
  int width = viewport.x, height = viewport.y;
  float tanHalfFovY = cameraParams.x, halfWidth = cameraParams.y, halfHeight = cameraParams.z;
  float sx = (2.0 * (float(px) + 0.5) / float(width)) - 1.0;
  float sy = 1.0 - (2.0 * (float(py) + 0.5) / float(height));
  precise vec3 o, d;
  if (viewport.z != 0) {
    o = eyeWorld.xyz + sx * halfWidth * rightWorld.xyz + sy * halfHeight * upWorld.xyz;
    d = forwardWorld.xyz;
  } else {
    float aspect = float(width) / float(height);
    o = eyeWorld.xyz;
    d = forwardWorld.xyz + sx * tanHalfFovY * aspect * rightWorld.xyz + sy * tanHalfFovY * upWorld.xyz;
    d = normalize3(d);
  }
  originWorld = o;
  dirWorld = d;
}

// LightSetup::toLight.
vec3 toLight(vec3 pWorld) {
  return flags.y != 0 ? toLightWorld.xyz : stableNormalize(lightPositionWorld.xyz - pWorld);
}

// EmptySpaceGrid::blockOf / isEmpty (the grid is an R8UI 3D texture, one texel a block).
ivec3 blockOf(vec3 u) {
  ivec3 b = ivec3(floor(u * skipParams.x));
  return clamp(b, ivec3(0), skipBlocks.xyz - 1);
}
bool isEmpty(ivec3 b) { return texelFetch(uSkip, b, 0).r != 0u; }

// Index of the first sample at or after `tWorld` (the ray leaving an empty block).
int firstSampleAfter(float tWorld, float tEntry, float dt) {
  return int(ceil((tWorld - tEntry) / dt));
}

// Parameter where the ray leaves empty block `b`, in texel coordinates u(t) = uO + t * uD.
float blockExit(ivec3 b, vec3 uO, vec3 uD) {
  float tExit = kFar;
  for (int a = 0; a < 3; ++a) {
    // The first and last block own the clamped border, so their outer faces are far away.
    float lo = b[a] == 0 ? -kFar : float(b[a] * skipBlocks.w);
    float hi = b[a] == skipBlocks[a] - 1 ? kFar : float((b[a] + 1) * skipBlocks.w);
    if (uD[a] > 0.0) tExit = min(tExit, (hi - uO[a]) / uD[a]);
    if (uD[a] < 0.0) tExit = min(tExit, (lo - uO[a]) / uD[a]);
  }
  return tExit;
}

// The technique's shadow factor at a sample (withShadowFunction in shadow_technique.h).
float shadowAt(vec3 pWorld, inout int layers) {
#if VS_CACHED
  // Mesh points outside the volume box have no cells.
  if (meshParams.x != 0 && !insideBox(pWorld)) return uncachedShadow(pWorld, layers);
  return shadowVolumeLookup(pWorld);
#else
  return uncachedShadow(pWorld, layers);
#endif
}

#ifdef VS_FAULT_PIXEL_LOCAL_ERROR
const float kPlantedPixelError = 1e-4;
bool gFaultPixel = false;  // the pixel at the viewport's centre
#endif

// The state of one ray between samples, and its PixelResult fields.
struct RayMarch {
  vec3 originWorld, dirWorld;
  vec3 uO, uD;  // the ray in continuous texel coordinates (centres at integers)
  float tEntry;
  int n;     // sample count
  int i;     // next sample index
  vec4 dst;     // premultiplied colour and opacity so far
  vec4 behind;  // what the ray sees past its last sample: the background or a mesh
  float front;     // pre-integration: the field value at the next sample (the last back)
  bool haveFront;
  float depth, shadowFirst, layersFirst;
  vec3 firstWorld;
  float meshTriangle;  // the mesh triangle the ray ended at; -1: none
};

// Step 1: entry and exit against the volume box, and the sample count. An opaque mesh at ray
// parameter tStopWorld ends the ray: only samples before it count.
void beginRay(vec3 originWorld, vec3 dirWorld, out RayMarch r, float tStopWorld) {
  r.originWorld = originWorld;
  r.dirWorld = dirWorld;
  r.uO = vec3(0.0);
  r.uD = vec3(0.0);
  r.tEntry = 0.0;
  r.n = 0;
  r.i = 0;
  r.dst = vec4(0.0);
  r.behind = background;
  r.front = 0.0;
  r.haveFront = false;
  r.depth = -1.0;
  r.shadowFirst = 1.0;
  r.layersFirst = 0.0;
  r.firstWorld = vec3(0.0);
  r.meshTriangle = -1.0;
  float tNear, tFar;
  if (!intersectBox(originWorld, dirWorld, boxMinWorld.xyz, boxMaxWorld.xyz, tNear, tFar)) return;
  r.tEntry = max(tNear, 0.0);
  r.n = max(sampleCount(r.tEntry, min(tFar, tStopWorld), march.x), 0);
  precise vec3 uO = texFromWorld(originWorld) * dimsReal.xyz - 0.5;
  r.uO = uO;
  r.uD = dirWorld * invExtentWorld.xyz * dimsReal.xyz;
}

// samplePosition (reference/march/raycaster.h): t0 + i * dt.
vec3 samplePosition(RayMarch r, int i) {
  precise float t = r.tEntry + float(i) * march.x;
  precise vec3 p = r.originWorld + t * r.dirWorld;
  return p;
}

// classifySegment: the segment from sample i to i + 1, pre-integrated; `front` is its front
// field value, and its back is carried to the next sample.
vec4 classifySegment(inout RayMarch r, int i, vec3 texCoord, out float front) {
  front = r.haveFront ? r.front : sampleVolume(uVolume, dims.xyz, dimsReal.xyz, texCoord);
  r.front = sampleVolume(uVolume, dims.xyz, dimsReal.xyz, texFromWorld(samplePosition(r, i + 1)));
  r.haveFront = true;
  return samplePreintegrated(front, r.front);
}

// One sample (or one jump over an empty block). Returns false when the ray has finished.
bool marchStep(inout RayMarch r) {
  if (r.i >= r.n) return false;
  float stepWorld = march.x, stepRatio = march.y, terminationOpacity = march.z;
  // Step 2: sample position t0 + i * dt (never accumulated, so no drift).
  int i = r.i++;
  precise float t = r.tEntry + float(i) * stepWorld;
  precise vec3 pWorld = r.originWorld + t * r.dirWorld;
  vec3 texCoord = texFromWorld(pWorld);
  if (flags.z != 0) {
    precise vec3 u = texCoord * dimsReal.xyz - 0.5;
    ivec3 b = blockOf(u);
    if (isEmpty(b)) {
      int next = max(i + 1, firstSampleAfter(blockExit(b, r.uO, r.uD), r.tEntry, stepWorld));
      // A segment reaches one step on: the block's last one ends outside it and is evaluated.
      if (classification.x != 0) next -= 1;
      if (next > i) {
        r.i = min(next, r.n);
        r.haveFront = false;
        return r.i < r.n;
      }
    }
  }
  // Step 3: field value and transfer function (or the segment's pre-integrated values).
  float intensity;
  vec4 rgba;
  float alpha;
  if (classification.x != 0) {
    rgba = classifySegment(r, i, texCoord, intensity);
    alpha = rgba.a;
    if (alpha <= 0.0) {
      VS_TRACE_SAMPLE(i, t, intensity, rgba, 0.0, -1.0, -1.0, r.dst);
      return r.i < r.n;
    }
  } else {
    intensity = sampleVolume(uVolume, dims.xyz, dimsReal.xyz, texCoord);
    rgba = sampleTransfer(intensity);
    if (rgba.a <= 0.0) {
      VS_TRACE_SAMPLE(i, t, intensity, rgba, 0.0, -1.0, -1.0, r.dst);
      return r.i < r.n;
    }
    // Step 4: opacity correction for the step length.
#ifdef VS_FAULT_NO_OPACITY_CORRECTION
    alpha = rgba.a;  // the deliberately wrong variant of the parity tests
#else
    alpha = correctOpacity(rgba.a, stepRatio);
#endif
    if (alpha <= 0.0) {
      VS_TRACE_SAMPLE(i, t, intensity, rgba, alpha, -1.0, -1.0, r.dst);
      return r.i < r.n;
    }
  }
  // The pre-integrated table holds premultiplied colour: its mean colour is what shading lights.
  vec3 albedo = classification.x != 0 ? rgba.rgb / alpha : rgba.rgb;
  // Step 5: shadow factor and shading (shading.model).
  bool first = r.depth < 0.0;
  int layers = 0;
  float shadowFactor = shadowAt(pWorld, layers);
  if (first) {
    r.depth = t;
    r.shadowFirst = shadowFactor;
    r.layersFirst = float(layers);
    r.firstWorld = pWorld;
  }
  vec3 gradient = needsGradient()
                      ? gradientWorld(uVolume, dims.xyz, dimsReal.xyz, texCoord, spacingWorld.xyz)
                      : vec3(0.0);
  vec3 color = shadeSample(albedo, gradient, toLight(pWorld), -r.dirWorld, lightRadiance.xyz,
                          shadowFactor);
  // Step 6: front-to-back compositing and early ray termination.
  compositeFrontToBack(r.dst, color, alpha);
#ifdef VS_FAULT_PIXEL_LOCAL_ERROR
  // The planted error of the oracle's tests: one pixel's red, 1e-4 more at its first sample.
  if (first && gFaultPixel) r.dst.r += kPlantedPixelError;
#endif
  VS_TRACE_SAMPLE(i, t, intensity, rgba, alpha, shadowFactor, first ? float(layers) : -1.0, r.dst);
  if (r.dst.a >= terminationOpacity) r.n = r.i;
  return r.i < r.n;
}

// Step 7: the background (or the mesh the ray ended at), composited under the ray; the outputs
// of the pixel.
void endRay(inout RayMarch r) {
  precise vec4 rgba = r.dst + (1.0 - r.dst.a) * r.behind;
  outColor = rgba;
  outData = vec4(r.depth, float(r.i), r.dst.a, r.shadowFirst);
  outLight = vec4(r.depth >= 0.0 ? lightDistance(r.firstWorld) : -1.0, r.layersFirst,
                  r.meshTriangle, 0.0);
}

void main() {
  int px = int(gl_FragCoord.x);
  int py = viewport.y - 1 - int(gl_FragCoord.y);  // GL rows count from the bottom
  vec3 originWorld, dirWorld;
  generateRay(px, py, originWorld, dirWorld);
#ifdef VS_FAULT_PIXEL_LOCAL_ERROR
  gFaultPixel = px == viewport.x / 2 && py == viewport.y / 2;
#endif
  // Step 1 (renderer.cpp, shadeMesh): the mesh this pixel's ray ends at, Phong-shaded with the
  // technique's shadow factor at the hit.
  float tStop = kFar;
  vec4 behind = background;
  float meshShadowFactor = 1.0;
  int meshLayers = 0;
  vec3 meshWorld = vec3(0.0);
  int tri = meshParams.x != 0 ? int(texelFetch(uMeshHit, ivec2(gl_FragCoord.xy), 0).r) : -1;
  if (tri >= 0) {
    vec3 normalWorld, albedo;
    meshHitOnRay(tri, originWorld, dirWorld, tStop, normalWorld, albedo);
    precise vec3 p = originWorld + tStop * dirWorld;
    meshWorld = p;
    meshShadowFactor = shadowAt(meshWorld, meshLayers);
    // The normal as a gradient: shadePhong turns -gradient into the surface normal.
    behind = vec4(shadePhong(albedo, -normalWorld, toLight(meshWorld), -dirWorld,
                             lightRadiance.xyz, meshShadowFactor),
                  1.0);
  }
  // Step 2: the volume in front of it.
  RayMarch r;
  beginRay(originWorld, dirWorld, r, tStop);
  r.behind = behind;
#ifdef VS_TRACE
  gTracing = px == tracePixel.x && py == tracePixel.y;
  if (gTracing) traceHeader[0] = vec4(r.tEntry, float(r.n), r.n > 0 ? 1.0 : 0.0, 0.0);
#endif
  while (marchStep(r)) {
  }
  r.meshTriangle = float(tri);
  // A mesh seen through empty space is the pixel's first contributing sample.
  if (r.depth < 0.0 && tri >= 0) {
    r.depth = tStop;
    r.shadowFirst = meshShadowFactor;
    r.layersFirst = float(meshLayers);
    r.firstWorld = meshWorld;
  }
#ifdef VS_TRACE
  if (gTracing) {
    traceHeader[0].w = float(gTraceCount);
    traceHeader[1] = vec4(float(r.i), r.dst.a, 0.0, 0.0);
  }
#endif
  endRay(r);
}
#endif
