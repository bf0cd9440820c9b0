// @brief Shadow rays (the paper's section 3.1), the twin of reference/techniques/shadow_rays.h: a feeler
// from the sample towards the light, in the raycaster's fragment shader (and in the shadow-
// volume pass for the cached variants). Frame.feeler = (offset, step, stepRatio, tau);
// Frame.technique.z = the transmittance feeler's stop depth (the cutoff's, else the floor).

float feelerFirst(float startWorld) { return max(feeler.x, startWorld); }

int feelerSampleCount(float firstWorld, float lengthWorld) {
  float stepWorld = feeler.y;
  if (lengthWorld < firstWorld) return 0;
  return int(floor((lengthWorld - firstWorld) / stepWorld + kSampleCountEpsilon)) + 1;
}

// Feeler sample j of the light path from pWorld, the first `first` away.
vec3 feelerSampleWorld(vec3 pWorld, vec3 dirWorld, float first, int j) {
  precise vec3 qWorld = pWorld + (first + float(j - 1) * feeler.y) * dirWorld;
  return qWorld;
}

// One feeler sample of the opaque test: true at or above the threshold (j beyond n: false).
bool feelerHits(vec3 pWorld, vec3 dirWorld, float first, int j, int n) {
  if (j > n) return false;
  return sampleVolume(uVolume, dims.xyz, dimsReal.xyz,
                      texFromWorld(feelerSampleWorld(pWorld, dirWorld, first, j))) >= feeler.w;
}

// One feeler sample's optical depth (j beyond n, or stopped: no change); an opaque sample sets
// the depth to kOpaqueDepthLog2, where the reference returns 0.
void feelerAbsorb(vec3 pWorld, vec3 dirWorld, float first, int j, int n, inout float depthLog2) {
  if (j > n || !(depthLog2 < technique.z)) return;
  float a = sampleTransfer(sampleVolume(uVolume, dims.xyz, dimsReal.xyz,
                                        texFromWorld(feelerSampleWorld(pWorld, dirWorld, first, j)))).a;
  if (a >= 1.0) {
    depthLog2 = kOpaqueDepthLog2;
  } else if (a > 0.0) {
    precise float d = depthLog2 + opticalDepthLog2(a, feeler.z);
    depthLog2 = d;
  }
}

// The feeler loops take eight samples an iteration, in order, with the reference's exits after
// each. @warning llvmpipe ends all loops of a shader invocation after 65535 loop iterations in
// all (LP_MAX_TGSI_LOOP_ITERATIONS, one counter shared by every loop): a primary ray's feelers
// one sample an iteration exceed that on builtin:balls and the march is cut short. Eight an
// iteration give the headroom; a ray needing more still ends early, and parity names it.

float shadowRayOpaque(vec3 pWorld) {
  // Step 1: the light path from the sample.
  vec3 dirWorld;
  float startWorld, lengthWorld;
  lightPath(pWorld, dirWorld, startWorld, lengthWorld);
  float first = feelerFirst(startWorld);
  int n = feelerSampleCount(first, lengthWorld);
  // Step 2: march to the first sample at or above the threshold.
  for (int j = 1; j <= n; j += 8) {
    if (feelerHits(pWorld, dirWorld, first, j, n) || feelerHits(pWorld, dirWorld, first, j + 1, n) ||
        feelerHits(pWorld, dirWorld, first, j + 2, n) || feelerHits(pWorld, dirWorld, first, j + 3, n) ||
        feelerHits(pWorld, dirWorld, first, j + 4, n) || feelerHits(pWorld, dirWorld, first, j + 5, n) ||
        feelerHits(pWorld, dirWorld, first, j + 6, n) || feelerHits(pWorld, dirWorld, first, j + 7, n))
      return 0.0;
  }
  return 1.0;
}

float shadowRayTransmittance(vec3 pWorld) {
  // Step 1: the light path from the sample.
  vec3 dirWorld;
  float startWorld, lengthWorld;
  lightPath(pWorld, dirWorld, startWorld, lengthWorld);
  float first = feelerFirst(startWorld);
  int n = feelerSampleCount(first, lengthWorld);
  // Step 2: accumulate optical depth; stop when nothing is left (an opaque sample or the floor)
  // or at the cutoff's depth.
  float depthLog2 = 0.0, stopDepthLog2 = technique.z;
  for (int j = 1; j <= n && depthLog2 < stopDepthLog2; j += 8) {
    feelerAbsorb(pWorld, dirWorld, first, j, n, depthLog2);
    feelerAbsorb(pWorld, dirWorld, first, j + 1, n, depthLog2);
    feelerAbsorb(pWorld, dirWorld, first, j + 2, n, depthLog2);
    feelerAbsorb(pWorld, dirWorld, first, j + 3, n, depthLog2);
    feelerAbsorb(pWorld, dirWorld, first, j + 4, n, depthLog2);
    feelerAbsorb(pWorld, dirWorld, first, j + 5, n, depthLog2);
    feelerAbsorb(pWorld, dirWorld, first, j + 6, n, depthLog2);
    feelerAbsorb(pWorld, dirWorld, first, j + 7, n, depthLog2);
  }
  // Step 3: the transmittance of the whole path.
  return transmittanceOfDepth(depthLog2);
}
