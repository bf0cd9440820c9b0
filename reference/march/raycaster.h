// @brief The GPU-raycasting model on the CPU: ray entry and exit against the volume box,
// samples at t0 + i * dt, trilinear sampling, transfer function, opacity correction, Phong
// shading with a shadow-factor slot, front-to-back compositing and early ray termination.
//
// castRay() is the function the fragment shader of shaders/raycaster.glsl mirrors; the shadow
// techniques plug in through the `shadow` callable, which returns S in [0,1] for a world point.
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>

#include "kernels/common.h"
#include "volume/empty_space.h"
#include "volume/volume.h"

namespace vs {

struct LightSetup {
  bool directional = true;
  vec3 toLightWorld{0, 1, 0};  // directional: unit vector from the scene towards the light
  vec3 positionWorld{0};       // point
  vec3 radiance{1};            // colour * intensity
  // Zero for a point light on the point itself (shadePhong's rule for it).
  vec3 toLight(vec3 pWorld) const {
    return directional ? toLightWorld : stableNormalize(positionWorld - pWorld);
  }
};

// Everything a ray needs, resolved once per frame; the GPU path uploads the same values as its
// uniform block.
struct RaycastSetup {
  VolumeTexture volume;
  TransferTexture transfer;
  PreintTexture preint;  // texels null: post-classified samples
  vec3 boxMinWorld{0}, boxMaxWorld{0};
  vec3 invExtentWorld{1};  // 1 / (boxMax - boxMin): texture coordinates per world unit
  vec3 spacingWorld{1};    // world size of one texel
  vec3 dimsReal{0};        // dims as Real
  Real stepWorld = 1;      // dt
  Real stepRatio = 1;      // dt / dt_ref, for opacity correction
  Real terminationOpacity = 1;
  PhongParams phong{};
  LightSetup light;
  vec4 background{0};
  const EmptySpaceGrid* skip = nullptr;  // null: no empty-space skipping

  __attribute__((always_inline)) vec3 texFromWorld(vec3 pWorld) const {
    return (pWorld - boxMinWorld) * invExtentWorld;
  }
};

// Per-pixel outputs beside colour: the EXR channels.
struct PixelResult {
  vec4 rgba{0};
  Real depth = -1;   // world distance of the first sample with non-zero opacity; -1: none
  Real samples = 0;  // sample positions up to termination (index of the last one + 1)
  Real opacity = 0;  // accumulated opacity before the background
  // At the first sample with non-zero opacity (the channels the parity oracle compares):
  Real shadowFirst = 1;    // its shadow factor S
  Real layersFirst = 0;    // deep shadow map layers at its texel
  vec3 firstWorld{0};      // its position (valid when depth >= 0)
  Real meshTriangle = -1;  // the mesh triangle the ray ended at (index over all meshes); -1: none
};

struct RayCounters {
  uint64_t evaluated = 0;  // samples fetched
  uint64_t skipped = 0;    // sample positions jumped over in empty blocks
  uint64_t shaded = 0;     // samples with non-zero alpha (gradient and shading evaluated)
  uint64_t meshHits = 0;   // rays that ended at a mesh
};

// Sample-count rounding: a sample landing within this fraction of a step of the exit face is
// not taken, so the count does not flip with the last bit of (tExit - tEntry) / dt.
constexpr Real kSampleCountEpsilon = Real(1e-4);

// Samples t0 + i * dt in [tEntry, tExit): the count every march (primary ray, map texel ray)
// uses, so the CPU and shader agree on the last sample.
VS_INLINE int sampleCount(Real tEntry, Real tExit, Real dt) {
  return int(std::ceil((tExit - tEntry) / dt - kSampleCountEpsilon));
}

// Index of the first sample at or after `tWorld` (the ray leaving an empty block).
VS_INLINE int firstSampleAfter(Real tWorld, Real tEntry, Real dt) {
  return int(std::ceil((tWorld - tEntry) / dt));
}

// Parameter where the ray leaves empty block `b`, in texel coordinates u(t) = uO + t * uD.
// The first and last block own the clamped border, so their outer faces are this far away (the
// shaders' kFar, shader_interface.h, takes this value).
constexpr Real kFarBlockFace = Real(1e30);
VS_INLINE Real blockExit(const EmptySpaceGrid& g, ivec3 b, vec3 uO, vec3 uD) {
  Real tExit = kFarBlockFace;
  for (int a = 0; a < 3; ++a) {
    Real lo = b[a] == 0 ? -kFarBlockFace : Real(b[a] * g.blockSize);
    Real hi = b[a] == g.blocks[a] - 1 ? kFarBlockFace : Real((b[a] + 1) * g.blockSize);
    if (uD[a] > 0) tExit = std::min(tExit, (hi - uO[a]) / uD[a]);
    if (uD[a] < 0) tExit = std::min(tExit, (lo - uO[a]) / uD[a]);
  }
  return tExit;
}

// The state of one ray between samples. Splitting the march into beginRay / marchStep / endRay
// lets the renderer advance several independent rays in one loop, so the processor overlaps
// their dependency chains (a ray's samples are latency-bound); each ray's arithmetic is the
// same as when it is cast alone.
struct RayMarch {
  vec3 originWorld{0}, dirWorld{0};
  vec3 uO{0}, uD{0};  // the ray in continuous texel coordinates (centres at integers)
  Real tEntry = 0;
  int n = 0;       // sample count
  int i = 0;       // next sample index
  vec4 dst{0};     // premultiplied colour and opacity so far
  vec4 behind{0};  // what the ray sees past its last sample: the background or a mesh
  // Pre-integration: the field value at the next sample, fetched as the last segment's back.
  Real front = 0;
  bool haveFront = false;
  PixelResult out;
};

// No mesh in the way: the ray runs to the volume's exit.
constexpr Real kNoStop = Real(1e30);

// Step 1: entry and exit against the volume box, and the sample count. An opaque mesh at ray
// parameter tStopWorld (the depth buffer on the GPU) ends the ray: only samples before it count.
VS_INLINE void beginRay(const RaycastSetup& s, vec3 originWorld, vec3 dirWorld, RayMarch& r,
                        Real tStopWorld = kNoStop) {
  r = RayMarch{};
  r.originWorld = originWorld;
  r.dirWorld = dirWorld;
  r.behind = s.background;
  Real tNear, tFar;
  if (!intersectBox(originWorld, dirWorld, s.boxMinWorld, s.boxMaxWorld, tNear, tFar)) return;
  r.tEntry = std::max(tNear, Real(0));
  r.n = std::max(sampleCount(r.tEntry, std::min(tFar, tStopWorld), s.stepWorld), 0);
  r.uO = s.texFromWorld(originWorld) * s.dimsReal - Real(0.5);
  r.uD = dirWorld * s.invExtentWorld * s.dimsReal;
}

// The world position of sample i: t0 + i * dt (never accumulated, so no drift).
VS_INLINE vec3 samplePosition(const RaycastSetup& s, const RayMarch& r, int i) {
  Real t = r.tEntry + Real(i) * s.stepWorld;
  return r.originWorld + t * r.dirWorld;
}

// Pre-integrated classification of the segment from sample i to sample i + 1: its
// premultiplied colour and opacity, already corrected for the step. Its back field value is the
// next segment's front, so a march fetches one value a sample, as the post-classified one does.
// `front` gets the segment's front field value (the sample's own).
VS_INLINE vec4 classifySegment(const RaycastSetup& s, RayMarch& r, int i, vec3 texCoord,
                               Real& front) {
  front = r.haveFront ? r.front : sampleVolume(s.volume, texCoord);
  r.front = sampleVolume(s.volume, s.texFromWorld(samplePosition(s, r, i + 1)));
  r.haveFront = true;
  return samplePreintegrated(s.preint, front, r.front);
}

// One evaluated sample as marchStep computed it: what an observer of the march sees.
struct MarchSample {
  int i = 0;           // sample index
  Real t = 0;          // ray parameter t0 + i * dt
  Real intensity = 0;  // field value
  vec4 rgba{0};        // transfer function
  Real alpha = 0;      // opacity-corrected alpha (0 when the transfer alpha is 0)
  Real shadow = -1;    // shadow factor; -1: not shaded
  int layers = -1;     // deep shadow map vertices at the first shaded sample's texel; -1: other
  vec4 dst{0};         // the ray's colour and opacity after the sample
};

// The march's observer hook: begin (after beginRay), each evaluated sample (not the empty-space
// jumps), end (before endRay); done() ends the march early (an observer that has seen what it
// needs). This one does nothing: its empty inline members vanish, so the render path pays
// nothing for the hook.
struct NoMarchObserver {
  VS_INLINE void begin(const RayMarch&) {}
  VS_INLINE void sample(const MarchSample&) {}
  VS_INLINE void end(const RayMarch&) {}
  VS_INLINE bool done() const { return false; }
};

// One sample (or one jump over an empty block). Returns false when the ray has finished.
template <class ShadowFn, class Observer = NoMarchObserver>
VS_INLINE bool marchStep(const RaycastSetup& s, RayMarch& r, RayCounters& counters,
                         ShadowFn& shadow, Observer&& observer = {}) {
  if (r.i >= r.n) return false;
  // Step 2: sample position t0 + i * dt (never accumulated, so no drift).
  const int i = r.i++;
  Real t = r.tEntry + Real(i) * s.stepWorld;
  vec3 pWorld = samplePosition(s, r, i);
  vec3 texCoord = s.texFromWorld(pWorld);
  if (s.skip) {
    ivec3 b = s.skip->blockOf(texCoord * s.dimsReal - Real(0.5));
    if (s.skip->isEmpty(b)) {
      int next = std::max(
          i + 1, firstSampleAfter(blockExit(*s.skip, b, r.uO, r.uD), r.tEntry, s.stepWorld));
      // A segment reaches one step on: the block's last one ends outside it and is evaluated.
      if (s.preint.texels) next -= 1;
      if (next > i) {
        r.i = std::min(next, r.n);
        r.haveFront = false;
        counters.skipped += uint64_t(r.i - i);
        return r.i < r.n;
      }
    }
  }
  // Step 3: field value and transfer function (or the segment's pre-integrated values).
  ++counters.evaluated;
  Real intensity;
  vec4 rgba;
  Real alpha;
  if (s.preint.texels) {
    rgba = classifySegment(s, r, i, texCoord, intensity);
    alpha = rgba.a;
    if (alpha <= Real(0)) {
      observer.sample(MarchSample{i, t, intensity, rgba, Real(0), Real(-1), -1, r.dst});
      return r.i < r.n;
    }
  } else {
    intensity = sampleVolume(s.volume, texCoord);
    rgba = sampleTransfer(s.transfer, intensity);
    if (rgba.a <= Real(0)) {
      observer.sample(MarchSample{i, t, intensity, rgba, Real(0), Real(-1), -1, r.dst});
      return r.i < r.n;
    }
    // Step 4: opacity correction for the step length.
    alpha = correctOpacity(rgba.a, s.stepRatio);
    if (alpha <= Real(0)) {
      observer.sample(MarchSample{i, t, intensity, rgba, alpha, Real(-1), -1, r.dst});
      return r.i < r.n;
    }
  }
  ++counters.shaded;
  // Step 5: shadow factor and shading (shading.model).
  const bool first = r.out.depth < 0;
  int layers = 0;
  Real shadowFactor = shadow(pWorld, first ? &layers : nullptr);
  if (first) {
    r.out.depth = t;
    r.out.shadowFirst = shadowFactor;
    r.out.layersFirst = Real(layers);
    r.out.firstWorld = pWorld;
  }
  vec3 gradient =
      needsGradient(s.phong) ? gradientWorld(s.volume, texCoord, s.spacingWorld) : vec3(0);
  // The pre-integrated table holds premultiplied colour: its mean colour is what shading lights.
  const vec3 albedo = s.preint.texels ? vec3(rgba) / alpha : vec3(rgba);
  vec3 color = shadeSample(s.phong, albedo, gradient, s.light.toLight(pWorld), -r.dirWorld,
                           s.light.radiance, shadowFactor);
  // Step 6: front-to-back compositing and early ray termination.
  compositeFrontToBack(r.dst, color, alpha);
  observer.sample(
      MarchSample{i, t, intensity, rgba, alpha, shadowFactor, first ? layers : -1, r.dst});
  if (r.dst.a >= s.terminationOpacity) r.n = r.i;
  return r.i < r.n;
}

// Step 7: the background (or the mesh the ray ended at), composited under the ray.
// endRayInto writes the result where it is kept: built in r.out or in a temporary and then
// copied, fields just stored are read back before the stores have left the store queue (a
// store-forwarding stall a pixel, 2% of a frame without shadows).
VS_INLINE void endRayInto(const RayMarch& r, PixelResult& out) {
  out = r.out;
  out.samples = Real(r.i);
  out.opacity = r.dst.a;
  out.rgba = r.dst + (Real(1) - r.dst.a) * r.behind;
}
VS_INLINE PixelResult endRay(const RaycastSetup&, const RayMarch& r) {
  PixelResult out;
  endRayInto(r, out);
  return out;
}

// What ends a ray before the volume's exit: an opaque mesh at tStopWorld with the shaded
// colour `behind` (alpha 1). The default is no mesh and the background.
struct RayStop {
  Real tStopWorld = kNoStop;
  std::optional<vec4> behind;
};

template <class ShadowFn, class Observer = NoMarchObserver>
PixelResult castRay(const RaycastSetup& s, vec3 originWorld, vec3 dirWorld, RayCounters& counters,
                    ShadowFn&& shadow, const RayStop& stop = {}, Observer&& observer = {}) {
  RayMarch r;
  beginRay(s, originWorld, dirWorld, r, stop.tStopWorld);
  if (stop.behind) r.behind = *stop.behind;
  observer.begin(r);
  while (!observer.done() && marchStep(s, r, counters, shadow, observer)) {
  }
  observer.end(r);
  return endRay(s, r);
}

// Casts kRays rays side by side: the same results as castRay on each, in less time.
template <int kRays, class ShadowFn>
void castRays(const RaycastSetup& s, const vec3* originsWorld, const vec3* dirsWorld,
              PixelResult* results, RayCounters& counters, ShadowFn&& shadow,
              const RayStop* stops = nullptr) {
  RayMarch r[kRays];
  bool active[kRays];
  for (int k = 0; k < kRays; ++k) {
    beginRay(s, originsWorld[k], dirsWorld[k], r[k], stops ? stops[k].tStopWorld : kNoStop);
    if (stops && stops[k].behind) r[k].behind = *stops[k].behind;
    active[k] = true;
  }
  bool any = true;
  while (any) {
    any = false;
    for (int k = 0; k < kRays; ++k)
      if (active[k]) any |= (active[k] = marchStep(s, r[k], counters, shadow));
  }
  for (int k = 0; k < kRays; ++k) results[k] = endRay(s, r[k]);
}

}  // namespace vs
