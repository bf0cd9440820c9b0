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
// last one is the box face when len is a whole number of steps. A transmittance feeler with a
// `shadow_cutoff` c stops once its transmittance is <= c (vdb_render's shadow-ray cutoff).
// shaders/shadow_rays.glsl mirrors this.
#pragma once

#include <tbb/enumerable_thread_specific.h>

#include "kernels/common.h"
#include "march/light_space.h"
#include "march/raycaster.h"

namespace vs {

// Feeler sample positions jumped in empty blocks, per thread (summed after a frame: an
// integer sum, the same in any order).
using FeelerSkipCounter = tbb::enumerable_thread_specific<uint64_t>;

// For light-ray samples at t0 + k dt (k from 0) with texel coordinates uO + t uD: the index of
// the first sample past the exit of the grid's block holding sample k (at texel coordinate u)
// when that block is marked, else k. The samples jumped lie inside the block, up to their
// rounding, which the grid's one-texel widening covers.
VS_INLINE int jumpPastBlock(const EmptySpaceGrid& g, vec3 u, vec3 uO, vec3 uD, Real t0, Real dt,
                            int k) {
  const ivec3 b = g.blockOf(u);
  if (!g.isEmpty(b)) return k;
  return std::max(k + 1, firstSampleAfter(blockExit(g, b, uO, uD), t0, dt));
}

struct FeelerSetup {
  Real offsetWorld = 1;  // distance from the sample to the first feeler sample
  Real stepWorld = 1;    // dt_s
  Real stepRatio = 1;    // dt_s / dt_ref
  Real tau = 0.5;        // shadow threshold on intensity
  // A transmittance feeler stops once its optical depth reaches this (log2 units): the
  // technique's `shadow_cutoff` (feelerStopDepthLog2), else the opaque floor.
  Real stopDepthLog2 = kOpaqueDepthLog2;
  // Transmittance feelers jump the blocks whose alpha is 0 (as primary rays do) when set: the
  // render plan's `feeler_empty_space`. Null: every sample is fetched.
  const EmptySpaceGrid* skip = nullptr;
  FeelerSkipCounter* skipped = nullptr;  // where the jumped positions are counted (may be null)
  // The light rays that test intensity against tau (opaque feelers, the maps' texel rays) jump
  // the blocks of this grid, where no sample reaches tau (the deep shadow map's: and none has
  // alpha): the render plan's `threshold_empty_space`. Null: every sample is fetched. Their
  // jumped positions go to `skipped`.
  const EmptySpaceGrid* thresholdSkip = nullptr;
  FeelerSkipCounter* texelsWithoutSamples = nullptr;  // map texels whose every sample was jumped
};

// The stop depth of a transmittance cutoff c (0: none): the feeler stops at the first sample
// after which 2^-depth <= c, so 0 <= S - S_whole <= S <= c (up to exp2's 2 ulp).
inline Real feelerStopDepthLog2(double cutoff) {
  if (!(cutoff > 0)) return kOpaqueDepthLog2;
  return Real(std::min(double(kOpaqueDepthLog2), -std::log2(cutoff)));
}

// A shadow factor that is exactly shadowRayTransmittance(s, *lightSpace, *feeler, p) (technique
// `rays`, discrete, without meshes: plainFeelerOf): the SIMD march runs such feelers in lanes.
struct PlainFeeler {
  const LightSpace* lightSpace = nullptr;
  const FeelerSetup* feeler = nullptr;
};

struct PlainDeepMap;  // deep_shadow_map.h

// What the SIMD march computes in lanes instead of calling the technique's callable (each the
// callable's bits): the plain feelers, the plain deep shadow map's lookup, or no shadow at all
// (S = 1 and no deep-map layers on every sample: unshadowedOf). None: the callable, lane by lane.
struct LaneShadow {
  const PlainFeeler* plainFeeler = nullptr;
  const PlainDeepMap* plainDeepMap = nullptr;
  bool unshadowed = false;
};

VS_INLINE Real feelerFirst(const FeelerSetup& f, Real startWorld) {
  return std::max(f.offsetWorld, startWorld);
}

VS_INLINE int feelerSampleCount(const FeelerSetup& f, Real firstWorld, Real lengthWorld) {
  if (lengthWorld < firstWorld) return 0;
  return int(std::floor((lengthWorld - firstWorld) / f.stepWorld + kSampleCountEpsilon)) + 1;
}

VS_INLINE void countFeelerSkips(const FeelerSetup& f, uint64_t jumped) {
  if (f.skipped && jumped) f.skipped->local() += jumped;
}

// A map texel's ray of n samples, `jumped` of them jumped: counted, and the texel counted as
// answered without a sample when it had samples and every one was jumped.
VS_INLINE void countTexelSkips(const FeelerSetup& f, uint64_t jumped, int n) {
  countFeelerSkips(f, jumped);
  if (f.texelsWithoutSamples && n > 0 && jumped == uint64_t(n)) ++f.texelsWithoutSamples->local();
}

VS_INLINE Real shadowRayOpaque(const RaycastSetup& s, const LightSpace& ls, const FeelerSetup& f,
                               vec3 pWorld) {
  // Step 1: the light path from the sample.
  vec3 dirWorld;
  Real startWorld, lengthWorld;
  ls.lightPath(s, pWorld, dirWorld, startWorld, lengthWorld);
  const Real first = feelerFirst(f, startWorld);
  const int n = feelerSampleCount(f, first, lengthWorld);
  // Step 2: march to the first sample at or above the threshold. No sample of a block below
  // tau reaches it: the jump over the rest of the block changes nothing.
  uint64_t jumped = 0;
  const vec3 uO = s.texFromWorld(pWorld) * s.dimsReal - Real(0.5);
  const vec3 uD = dirWorld * s.invExtentWorld * s.dimsReal;
  for (int j = 1; j <= n; ++j) {
    const Real t = first + Real(j - 1) * f.stepWorld;
    vec3 texCoord = s.texFromWorld(pWorld + t * dirWorld);
    if (f.thresholdSkip) {
      // Sample j sits at index j - 1 from `first`.
      const int next =
          std::min(1 + jumpPastBlock(*f.thresholdSkip, texCoord * s.dimsReal - Real(0.5), uO, uD,
                                     first, f.stepWorld, j - 1),
                   n + 1);
      if (next > j) {
        jumped += uint64_t(next - j);
        j = next - 1;
        continue;
      }
    }
    if (sampleVolume(s.volume, texCoord) >= f.tau) return countFeelerSkips(f, jumped), Real(0);
  }
  countFeelerSkips(f, jumped);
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
  // Step 2: accumulate optical depth; stop when nothing is left (an opaque sample or the floor)
  // or at the cutoff's depth. A sample in an empty block has alpha 0 and adds nothing: the jump
  // over the rest of the block changes no bit of S.
  Real depthLog2 = Real(0);
  uint64_t jumped = 0;
  const vec3 uO = s.texFromWorld(pWorld) * s.dimsReal - Real(0.5);
  const vec3 uD = dirWorld * s.invExtentWorld * s.dimsReal;
  for (int j = 1; j <= n && depthLog2 < f.stopDepthLog2; ++j) {
    const Real t = first + Real(j - 1) * f.stepWorld;
    vec3 texCoord = s.texFromWorld(pWorld + t * dirWorld);
    if (f.skip) {
      ivec3 b = f.skip->blockOf(texCoord * s.dimsReal - Real(0.5));
      if (f.skip->isEmpty(b)) {
        // Sample j' sits at first + (j' - 1) dt: the first one past the block's exit.
        int next = std::max(
            j + 1, 1 + firstSampleAfter(blockExit(*f.skip, b, uO, uD), first, f.stepWorld));
        next = std::min(next, n + 1);
        jumped += uint64_t(next - j);
        j = next - 1;
        continue;
      }
    }
    Real a = sampleTransfer(s.transfer, sampleVolume(s.volume, texCoord)).a;
    if (a >= Real(1)) return countFeelerSkips(f, jumped), Real(0);
    if (a > Real(0)) depthLog2 = depthLog2 + opticalDepthLog2(a, f.stepRatio);
  }
  countFeelerSkips(f, jumped);
  // Step 3: the transmittance of the whole path.
  return transmittanceOfDepth(depthLog2);
}

}  // namespace vs
