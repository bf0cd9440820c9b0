// @brief The light-sweep build of the ray techniques' shadow volume, the twin of
// reference/techniques/shadow_volume_sweep.{h,cpp} (its comment states the scheme and its error): one
// compute dispatch per slice propagates the full-path transmittance from the slice towards the
// light (read back from the same image after a barrier), then a gather applies the feeler's
// offset and the meshes' factor into the shadow volume the raycaster samples.

#if defined(VS_PASS_SHADOW_VOLUME_SWEEP) || defined(VS_PASS_SHADOW_VOLUME_GATHER)
// Set by the host from makeSweepSetup, so both sides use the same frame.
layout(location = 0) uniform ivec4 uSweep;        // axis, slice index, upstream index, -
layout(location = 1) uniform vec4 uSweepCells;    // cells per world unit (xyz), one cell (w)
layout(location = 2) uniform vec4 uSweepGather;   // offset - step (x)
layout(binding = 12) uniform sampler3D uSweptField;

// Products of two normal transmittances can be denormal; flushed as the reference does.
const float kSmallestNormal = 1.17549435e-38;

// The cell at (along, b, c), b and c the lateral axes (axis + 1, axis + 2 mod 3).
ivec3 sweepCellAt(int along, int b, int c) {
  ivec3 cell;
  cell[uSweep.x] = along;
  cell[(uSweep.x + 1) % 3] = b;
  cell[(uSweep.x + 2) % 3] = c;
  return cell;
}
#endif

#ifdef VS_PASS_SHADOW_VOLUME_SWEEP
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;
layout(r32f, binding = 0) uniform coherent image3D uSwept;

// The feeler with offset = step (the swept field's own sampling), for a path under a segment.
float sweepFeeler(vec3 pWorld) {
  vec3 dirWorld;
  float startWorld, lengthWorld;
  lightPath(pWorld, dirWorld, startWorld, lengthWorld);
  float first = max(feeler.y, startWorld);
  int n = feelerSampleCount(first, lengthWorld);
#if VS_TECHNIQUE == VS_T_RAYS_OPAQUE_CACHED
  for (int j = 1; j <= n; ++j)
    if (feelerHits(pWorld, dirWorld, first, j, n)) return 0.0;
  return 1.0;
#else
  float depthLog2 = 0.0;
  for (int j = 1; j <= n && depthLog2 < kOpaqueDepthLog2; ++j)
    feelerAbsorb(pWorld, dirWorld, first, j, n, depthLog2);
  return transmittanceOfDepth(depthLog2);
#endif
}

// The segment's factor from p to p + h L: n = round(h / step) samples at p + j (h / n) L.
float sweepSegment(vec3 pWorld, vec3 dirWorld, float h) {
  int n = max(1, int(floor(h / feeler.y + 0.5)));
  precise float stepWorld = h / float(n);
#if VS_TECHNIQUE == VS_T_RAYS_OPAQUE_CACHED
  for (int j = 1; j <= n; ++j) {
    precise vec3 qWorld = pWorld + (float(j) * stepWorld) * dirWorld;
    if (sampleVolume(uVolume, dims.xyz, dimsReal.xyz, texFromWorld(qWorld)) >= feeler.w) return 0.0;
  }
  return 1.0;
#else
  precise float ratio = feeler.z * (stepWorld / feeler.y);
  float depthLog2 = 0.0;
  for (int j = 1; j <= n && depthLog2 < kOpaqueDepthLog2; ++j) {
    precise vec3 qWorld = pWorld + (float(j) * stepWorld) * dirWorld;
    float a = sampleTransfer(sampleVolume(uVolume, dims.xyz, dimsReal.xyz, texFromWorld(qWorld))).a;
    if (a >= 1.0) return 0.0;
    if (a > 0.0) {
      precise float d = depthLog2 + opticalDepthLog2(a, ratio);
      depthLog2 = d;
    }
  }
  return transmittanceOfDepth(depthLog2);
#endif
}

// Bilinear in the upstream slice at lateral cell coordinates (ub, uc), along b then c.
float sweepUpstream(float ub, float uc) {
  ivec3 res = shadowVolumeRes.xyz;
  int ab = (uSweep.x + 1) % 3, ac = (uSweep.x + 2) % 3;
  float baseB = floor(ub), baseC = floor(uc);
  precise float fb = ub - baseB;
  precise float fc = uc - baseC;
  int b0 = clamp(int(baseB), 0, res[ab] - 1), b1 = clamp(int(baseB) + 1, 0, res[ab] - 1);
  int c0 = clamp(int(baseC), 0, res[ac] - 1), c1 = clamp(int(baseC) + 1, 0, res[ac] - 1);
  int up = uSweep.z;
  float lo = lerp(imageLoad(uSwept, sweepCellAt(up, b0, c0)).r,
                  imageLoad(uSwept, sweepCellAt(up, b1, c0)).r, fb);
  float hi = lerp(imageLoad(uSwept, sweepCellAt(up, b0, c1)).r,
                  imageLoad(uSwept, sweepCellAt(up, b1, c1)).r, fb);
  return lerp(lo, hi, fc);
}

float sweptCell(ivec3 cell) {
  ivec3 res = shadowVolumeRes.xyz;
  vec3 pWorld = shadowCellWorld(res, cell.x, cell.y, cell.z);
  vec3 dirWorld;
  float startWorld, lengthWorld;
  lightPath(pWorld, dirWorld, startWorld, lengthWorld);
  precise float h = uSweepCells.w / abs(dirWorld[uSweep.x]);
  bool noUpstream = uSweep.z < 0 || uSweep.z >= res[uSweep.x];
  if (lengthWorld < h || noUpstream) return sweepFeeler(pWorld);
  precise vec3 upWorld = pWorld + h * dirWorld;
  precise vec3 u = (upWorld - boxMinWorld.xyz) * uSweepCells.xyz - 0.5;
  precise float t = sweepUpstream(u[(uSweep.x + 1) % 3], u[(uSweep.x + 2) % 3]) *
                    sweepSegment(pWorld, dirWorld, h);
  return t < kSmallestNormal ? 0.0 : t;
}

// One slice: invocation (b, c) of the lateral axes.
void main() {
  ivec3 res = shadowVolumeRes.xyz;
  int b = int(gl_GlobalInvocationID.x), c = int(gl_GlobalInvocationID.y);
  if (b >= res[(uSweep.x + 1) % 3] || c >= res[(uSweep.x + 2) % 3]) return;
  ivec3 cell = sweepCellAt(uSweep.y, b, c);
  imageStore(uSwept, cell, vec4(sweptCell(cell), 0.0, 0.0, 0.0));
}
#endif

#ifdef VS_PASS_SHADOW_VOLUME_GATHER
layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;
layout(r32f, binding = 0) uniform writeonly image3D uShadowVolumeOut;

// The offset's gather and the meshes' factor, every cell.
void main() {
  ivec3 res = shadowVolumeRes.xyz;
  ivec3 c = ivec3(gl_GlobalInvocationID);
  if (any(greaterThanEqual(c, res))) return;
  vec3 pWorld = shadowCellWorld(res, c.x, c.y, c.z);
  float shift = uSweepGather.x;
  float v;
  if (shift == 0.0) {
    v = texelFetch(uSweptField, c, 0).r;
  } else {
    vec3 dirWorld;
    float startWorld, lengthWorld;
    lightPath(pWorld, dirWorld, startWorld, lengthWorld);
    precise vec3 qWorld = pWorld + shift * dirWorld;
    v = shift > 0.0 && lengthWorld < shift
            ? 1.0
            : sampleVolume(uSweptField, res, vec3(res), texFromWorld(qWorld));
  }
  imageStore(uShadowVolumeOut, c, vec4(v * meshShadow(pWorld, feeler.x), 0.0, 0.0, 0.0));
}
#endif
