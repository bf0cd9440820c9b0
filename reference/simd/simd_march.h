// @brief The primary march in SIMD lanes: 4, 8 or 16 rays side by side (SSE4, AVX2 or AVX-512,
// picked at run time by Highway's dynamic dispatch), each lane computing the bits marchStep
// computes for its ray.
//
// The lanes run marchStep's steps (sample position, empty-space test and jump, trilinear fetch,
// transfer table or pre-integrated table (each lane keeps its segment's front value), opacity
// correction with the project's own exp2/log2, the
// gradient and Phong shading of a directional light with its pow, compositing, early
// termination) with the same operations in the same order and no fused multiply-add
// (-ffp-contract=off; Highway's MulAdd, an FMA, is never used). So do the plain transmittance
// feelers (LaneShadow) and technique none. The rarer or technique-specific work runs lane by
// lane through the scalar kernels themselves: the other techniques' shadow factor (the
// technique's callable), single scattering or a point light's shading, and a jump whose sample
// index lies outside the int range. A lane whose ray ends takes the next ray of the batch, so
// the lanes stay busy. The double build and the march's observers (the parity trace) stay on
// the scalar path.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "march/raycaster.h"
#include "techniques/shadow_rays.h"

namespace vs {

// The technique's shadow callable behind a function pointer: the dispatched march is compiled
// once, not per technique (one indirect call per shaded sample). Where `lanes` says what the
// callable computes (laneShadowOf), it is never called: the lanes compute the same bits.
struct ShadowCallback {
  Real (*fn)(void* context, vec3 pWorld, int* layers) = nullptr;
  void* context = nullptr;
  LaneShadow lanes;
  Real operator()(vec3 pWorld, int* layers) const { return fn(context, pWorld, layers); }
};

template <class ShadowFn>
ShadowCallback makeShadowCallback(ShadowFn& shadow, LaneShadow lanes = {}) {
  return {[](void* c, vec3 p, int* layers) { return (*static_cast<ShadowFn*>(c))(p, layers); },
          &shadow, lanes};
}

// Why the SIMD march cannot take a frame (a stored volume window too large for 32-bit gather
// indices, the double build); empty when it can.
std::string simdMarchFallback(int64_t storedTexels);

// Marches every ray of `rays` (each begun by beginRay, its mesh stop and `behind` set) to its
// end, as marchStep would one by one: the same r.i, r.n, r.dst and r.out bits, the same
// counters. Call endRay on each afterwards. Requires simdMarchFallback(s) to be empty.
void marchRaysSimd(const RaycastSetup& s, RayMarch* rays, int count, RayCounters& counters,
                   const ShadowCallback& shadow);

// The instruction set the dispatch picks now ("AVX2", "AVX3" for AVX-512, "SSE4", ...) and its
// float lanes.
std::string simdTargetName();
int simdLanes();

// Tests: the targets compiled in and supported by this processor, and a switch that makes the
// dispatch pick one of them (0 restores the processor's best).
std::vector<int64_t> simdTargets();
std::string simdTargetName(int64_t target);
void forceSimdTarget(int64_t target);

// Tests: the lane kernels of the dispatched target on a list of points, lanes filled in order:
// sampleVolume and gradientWorld at each texCoords[k], sampleTransfer at each intensity[k]
// (the two lists of one length). The block loads' clamp picks are what these pin.
struct LaneKernelResults {
  std::vector<Real> intensity;
  std::vector<vec4> rgba;
  std::vector<vec3> gradient;
};
// Tests: correctOpacity(alpha, stepRatio) and log2Poly(alpha) of each alpha through the lane
// kernels of the dispatched target (lanes filled in order), into `corrected` and `log2`.
void laneOpacityForTest(const std::vector<Real>& alphas, Real stepRatio,
                        std::vector<Real>& corrected, std::vector<Real>& log2);
// Tests: the empty-space jump's lane kernels of the dispatched target on a list of cases (lanes
// filled in order): blockExit(g, blocks[k], uO[k], uD[k]) into `exit`, and firstSampleAfter's
// quotient of that exit from tStart[k] with step dt into `sampleAfter` where `converts` says it
// lies in the int range (elsewhere the march converts it lane by lane, as the scalar kernel).
struct LaneJumpResults {
  std::vector<Real> exit;
  std::vector<int> sampleAfter;
  std::vector<uint8_t> converts;
};
LaneJumpResults laneJumpsForTest(const EmptySpaceGrid& g, const std::vector<ivec3>& blocks,
                                 const std::vector<vec3>& uO, const std::vector<vec3>& uD,
                                 const std::vector<Real>& tStart, Real dt);
LaneKernelResults laneKernelsForTest(const VolumeTexture& tex, const TransferTexture& tf,
                                     vec3 spacingWorld, const std::vector<vec3>& texCoords,
                                     const std::vector<Real>& intensity);

}  // namespace vs
