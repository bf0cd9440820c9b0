// @brief The paper's "PP" caching, the twin of reference/techniques/shadow_volume.{h,cpp} and of
// uncachedShadow() in reference/frame/shadow_technique.cpp: a compute pass stores the technique's
// shadow factor at every cell centre of a 3D R32F texture; the raycaster fetches it with the
// same explicit trilinear interpolation as the volume.

layout(binding = 6) uniform sampler3D uShadowVolume;

// The shadow factor of the technique at a point, uncached form (what a cell stores), by the
// technique's lookup (VS_LOOKUP, from its row of reference/techniques/technique_table.h).
float uncachedShadow(vec3 pWorld, inout int layers) {
#if VS_LOOKUP == VS_L_ONE
  return 1.0;
#elif VS_LOOKUP == VS_L_FEELER_OPAQUE
  return shadowRayOpaque(pWorld) * meshShadow(pWorld, feeler.x);
#elif VS_LOOKUP == VS_L_FEELER_TRANSMITTANCE
  return shadowRayTransmittance(pWorld) * meshShadow(pWorld, feeler.x);
#elif VS_LOOKUP == VS_L_SHADOW_MAP
  return shadowMapLookup(pWorld);
#elif VS_LOOKUP == VS_L_DEEP_SHADOW_MAP
  return deepShadowLookup(pWorld, layers) * meshShadow(pWorld, technique.x);
#else
#error "uncachedShadow: a lookup of reference/techniques/technique_table.h without a GLSL branch"
#endif
}

// insideBox (reference/frame/shadow_technique.h): shadow volumes cover the volume box.
bool insideBox(vec3 pWorld) {
  return all(greaterThanEqual(pWorld, boxMinWorld.xyz)) && all(lessThanEqual(pWorld, boxMaxWorld.xyz));
}

// World position of cell (x, y, z)'s centre.
vec3 shadowCellWorld(ivec3 res, int x, int y, int z) {
  vec3 texCoord = (vec3(float(x), float(y), float(z)) + 0.5) / vec3(res);
  precise vec3 pWorld = boxMinWorld.xyz + texCoord * (boxMaxWorld.xyz - boxMinWorld.xyz);
  return pWorld;
}

float shadowVolumeLookup(vec3 pWorld) {
  return sampleVolume(uShadowVolume, shadowVolumeRes.xyz, vec3(shadowVolumeRes.xyz), texFromWorld(pWorld));
}

#ifdef VS_PASS_SHADOW_VOLUME
layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;
layout(r32f, binding = 0) uniform writeonly image3D uShadowVolumeOut;
// Fills every cell with uncachedShadow(cell centre).
void main() {
  ivec3 c = ivec3(gl_GlobalInvocationID);
  if (any(greaterThanEqual(c, shadowVolumeRes.xyz))) return;
  int layers = 0;
  imageStore(uShadowVolumeOut, c,
             vec4(uncachedShadow(shadowCellWorld(shadowVolumeRes.xyz, c.x, c.y, c.z), layers), 0.0,
                  0.0, 0.0));
}
#endif
