// @brief Shadow rays (the paper's section 3.1), the twin of reference/shadow_rays.h: a feeler
// from the sample towards the light, in the raycaster's fragment shader (and in the shadow-
// volume pass for the cached variants). Frame.feeler = (offset, step, stepRatio, tau).

int feelerSampleCount(float lengthWorld) {
  float offsetWorld = feeler.x, stepWorld = feeler.y;
  if (lengthWorld < offsetWorld) return 0;
  return int(floor((lengthWorld - offsetWorld) / stepWorld + kSampleCountEpsilon)) + 1;
}

float shadowRayOpaque(vec3 pWorld) {
  // Step 1: the light path from the sample.
  vec3 dirWorld;
  float lengthWorld;
  lightPath(pWorld, dirWorld, lengthWorld);
  int n = feelerSampleCount(lengthWorld);
  // Step 2: march to the first sample at or above the threshold.
  for (int j = 1; j <= n; ++j) {
    precise vec3 qWorld = pWorld + (feeler.x + float(j - 1) * feeler.y) * dirWorld;
    if (sampleVolume(uVolume, dims.xyz, dimsReal.xyz, texFromWorld(qWorld)) >= feeler.w) return 0.0;
  }
  return 1.0;
}

float shadowRayTransmittance(vec3 pWorld) {
  // Step 1: the light path from the sample.
  vec3 dirWorld;
  float lengthWorld;
  lightPath(pWorld, dirWorld, lengthWorld);
  int n = feelerSampleCount(lengthWorld);
  // Step 2: accumulate absorption; no early stop until nothing is left.
  float transmittance = 1.0;
  for (int j = 1; j <= n && transmittance > 0.0; ++j) {
    precise vec3 qWorld = pWorld + (feeler.x + float(j - 1) * feeler.y) * dirWorld;
    float a = sampleTransfer(sampleVolume(uVolume, dims.xyz, dimsReal.xyz, texFromWorld(qWorld))).a;
    if (a > 0.0) transmittance *= 1.0 - correctOpacity(a, feeler.z);
  }
  return transmittance;
}
