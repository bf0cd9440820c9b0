// @brief Shadow rays (the paper's section 3.1): from a sample, a feeler marches towards the light
// with its own step. Opaque occluders ("B", `rays-opaque`): S = 0 at the first feeler sample
// with intensity >= tau, else 1. Semi-transparent occluders ("A", `rays`): S = prod(1 - a_k)
// over the feeler samples, a_k the opacity-corrected transfer-function alpha, evaluated as
// 2^-(sum of the samples' optical depths) (common.h opticalDepthLog2), which keeps absorption a
// product of factors near 1 would round away; S = 0 once the depth reaches kOpaqueDepthLog2.
//
// Feeler samples sit at p + (first + (j - 1) * dt_s) * L for j = 1 .. n, n =
// floor((len - first) / dt_s + 1e-4) + 1, len the far end of the light path inside the volume
// box and first = max(offset, start), start where the path enters the box (0 for a point inside
// it; a mesh point outside the box starts at the box). Inside the box the first sample is
// `offset` away from p, which keeps a surface sample from shadowing itself through its
// own partial-volume shell (acne); with offset = dt_s the samples are p + j * dt_s * L and the
// last one is the box face when len is a whole number of steps. shaders/shadow_rays.glsl
// mirrors this.
#pragma once

#include "common.h"
#include "light_space.h"
#include "raycaster.h"

namespace vs {

struct FeelerSetup {
  Real offsetWorld = 1;  // distance from the sample to the first feeler sample
  Real stepWorld = 1;    // dt_s
  Real stepRatio = 1;    // dt_s / dt_ref
  Real tau = 0.5;        // shadow threshold on intensity
};

VS_INLINE Real feelerFirst(const FeelerSetup& f, Real startWorld) {
  return std::max(f.offsetWorld, startWorld);
}

VS_INLINE int feelerSampleCount(const FeelerSetup& f, Real firstWorld, Real lengthWorld) {
  if (lengthWorld < firstWorld) return 0;
  return int(std::floor((lengthWorld - firstWorld) / f.stepWorld + kSampleCountEpsilon)) + 1;
}

VS_INLINE Real shadowRayOpaque(const RaycastSetup& s, const LightSpace& ls, const FeelerSetup& f,
                               vec3 pWorld) {
  // Step 1: the light path from the sample.
  vec3 dirWorld;
  Real startWorld, lengthWorld;
  ls.lightPath(s, pWorld, dirWorld, startWorld, lengthWorld);
  const Real first = feelerFirst(f, startWorld);
  const int n = feelerSampleCount(f, first, lengthWorld);
  // Step 2: march to the first sample at or above the threshold.
  for (int j = 1; j <= n; ++j) {
    vec3 qWorld = pWorld + (first + Real(j - 1) * f.stepWorld) * dirWorld;
    if (sampleVolume(s.volume, s.texFromWorld(qWorld)) >= f.tau) return Real(0);
  }
  return Real(1);
}

VS_INLINE Real shadowRayTransmittance(const RaycastSetup& s, const LightSpace& ls,
                                      const FeelerSetup& f, vec3 pWorld) {
  // Step 1: the light path from the sample.
  vec3 dirWorld;
  Real startWorld, lengthWorld;
  ls.lightPath(s, pWorld, dirWorld, startWorld, lengthWorld);
  const Real first = feelerFirst(f, startWorld);
  const int n = feelerSampleCount(f, first, lengthWorld);
  // Step 2: accumulate optical depth; stop when nothing is left (an opaque sample or the floor).
  Real depthLog2 = Real(0);
  for (int j = 1; j <= n && depthLog2 < kOpaqueDepthLog2; ++j) {
    vec3 qWorld = pWorld + (first + Real(j - 1) * f.stepWorld) * dirWorld;
    Real a = sampleTransfer(s.transfer, sampleVolume(s.volume, s.texFromWorld(qWorld))).a;
    if (a >= Real(1)) return Real(0);
    if (a > Real(0)) depthLog2 = depthLog2 + opticalDepthLog2(a, f.stepRatio);
  }
  // Step 3: the transmittance of the whole path.
  return transmittanceOfDepth(depthLog2);
}

}  // namespace vs
