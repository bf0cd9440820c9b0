// @brief The one per-pixel driver: the mesh a primary ray ends at, the march in front of it and
// the pixel's finishing (a mesh seen through empty space is its first contributing sample).
// Rendering, the parity oracle's re-march (which shadow queries read differing data) and its
// sample trace all run these functions, so what the oracle inspects is what the renderer did.
//
// What a caller wants to see of the march goes through an observer (MarchObserver below); the
// renderer passes NoMarchObserver, whose empty inline members the optimiser removes, so the
// render path pays nothing for the hook. A faster march (a SIMD group of rays) plugs in at
// drivePixels(): same inputs, same PixelResult per ray.
#pragma once

#include "mesh/mesh_scene.h"
#include "march/raycaster.h"
#include "simd/simd_march.h"

namespace vs {

// The mesh a primary ray ends at, Phong-shaded with the technique's shadow factor (a GPU draws
// the same into the colour and depth buffers before the raycasting pass).
// A ray that ended at no mesh triangle (PixelResult::meshTriangle).
constexpr int kNoTriangle = -1;

struct MeshShade {
  RayStop stop;
  Real shadow = 1;
  int layers = 0;
  vec3 pWorld{0};
  int triangle = kNoTriangle;
};

// shadeMesh with meshes: the nearest hit shaded (MeshShade{} without a hit).
template <class ShadowFn>
MeshShade shadeMeshHit(const MeshScene& meshes, const RaycastSetup& s, vec3 originWorld,
                       vec3 dirWorld, ShadowFn& shadowFn) {
  MeshShade m;
  MeshHit hit;
  if (!meshes.intersect(originWorld, dirWorld, Real(0), kNoStop, hit)) return m;
  m.pWorld = originWorld + hit.t * dirWorld;
  m.shadow = shadowFn(m.pWorld, &m.layers);
  // The normal as a gradient: shadePhong turns -gradient into the surface normal.
  vec3 color = shadePhong(s.phong, meshes.meshes()[size_t(hit.mesh)].color, -hit.normalWorld,
                          s.light.toLight(m.pWorld), -dirWorld, s.light.radiance, m.shadow);
  m.stop.tStopWorld = hit.t;
  m.triangle = hit.triangle;
  m.stop.behind = vec4(color, Real(1));
  return m;
}

// Step 1 of a pixel: the nearest mesh on its ray (none without meshes or without a hit). The
// test for no meshes is inline: a call that only returned MeshShade{} was 1% of a frame.
template <class ShadowFn>
VS_INLINE MeshShade shadeMesh(const MeshScene* meshes, const RaycastSetup& s, vec3 originWorld,
                              vec3 dirWorld, ShadowFn& shadowFn) {
  return meshes ? shadeMeshHit(*meshes, s, originWorld, dirWorld, shadowFn) : MeshShade{};
}

// Step 3 of a pixel, after its march: a mesh seen through empty space is the pixel's first
// contributing sample, and the triangle the ray ended at is recorded.
VS_INLINE void finishPixel(const MeshShade& mesh, PixelResult& r, RayCounters& counters) {
  if (r.depth < 0 && mesh.stop.behind) {
    r.depth = mesh.stop.tStopWorld;
    r.shadowFirst = mesh.shadow;
    r.layersFirst = Real(mesh.layers);
    r.firstWorld = mesh.pWorld;
  }
  if (mesh.stop.behind) ++counters.meshHits;
  r.meshTriangle = Real(mesh.triangle);
}

// One pixel: mesh, march (every evaluated sample shown to `observer`), finish.
template <class ShadowFn, class Observer = NoMarchObserver>
PixelResult drivePixel(const RaycastSetup& s, const MeshScene* meshes, vec3 originWorld,
                       vec3 dirWorld, RayCounters& counters, ShadowFn& shadow,
                       Observer&& observer = {}) {
  const MeshShade mesh = shadeMesh(meshes, s, originWorld, dirWorld, shadow);
  PixelResult r = castRay(s, originWorld, dirWorld, counters, shadow, mesh.stop, observer);
  finishPixel(mesh, r, counters);
  return r;
}

// kRays pixels marched side by side (castRays): the same results as drivePixel on each. The
// entry point for a faster group march: it must return the same PixelResult for each ray.
template <int kRays, class ShadowFn>
void drivePixels(const RaycastSetup& s, const MeshScene* meshes, const vec3* originsWorld,
                 const vec3* dirsWorld, PixelResult* results, RayCounters& counters,
                 ShadowFn& shadow) {
  MeshShade mesh[kRays];
  RayStop stops[kRays];
  for (int k = 0; k < kRays; ++k) {
    mesh[k] = shadeMesh(meshes, s, originsWorld[k], dirsWorld[k], shadow);
    stops[k] = mesh[k].stop;
  }
  // The march counts into a local (kept in registers, as before the driver), added once.
  RayCounters local;
  castRays<kRays>(s, originsWorld, dirsWorld, results, local, shadow, stops);
  for (int k = 0; k < kRays; ++k) finishPixel(mesh[k], results[k], local);
  counters.evaluated += local.evaluated;
  counters.skipped += local.skipped;
  counters.shaded += local.shaded;
  counters.meshHits += local.meshHits;
}

// `count` pixels through the SIMD march (simd_march.h): the
// same results as drivePixel on each (for a frame whose plan has simdMarch). `lanes`: where
// `shadow` is exactly shadowRayTransmittance (plainFeelerOf) or 1 (unshadowedOf), the lanes
// compute it.
// Meshes are shaded and rays begun here, as drivePixel does; the lanes march the rays, and each ray
// is finished as drivePixel finishes it. `march` holds `count` RayMarch of scratch.
template <class ShadowFn>
void drivePixelsSimd(const RaycastSetup& s, const MeshScene* meshes, const vec3* originsWorld,
                     const vec3* dirsWorld, int count, PixelResult* results, RayMarch* march,
                     MeshShade* mesh, RayCounters& counters, ShadowFn& shadow,
                     LaneShadow lanes = {}) {
  // Without meshes no MeshShade is written (60 bytes a pixel), and finishing a pixel only
  // records that its ray ended at no triangle.
  for (int k = 0; k < count; ++k) {
    if (!meshes) {
      beginRay(s, originsWorld[k], dirsWorld[k], march[k]);
      continue;
    }
    mesh[k] = shadeMeshHit(*meshes, s, originsWorld[k], dirsWorld[k], shadow);
    beginRay(s, originsWorld[k], dirsWorld[k], march[k], mesh[k].stop.tStopWorld);
    if (mesh[k].stop.behind) march[k].behind = *mesh[k].stop.behind;
  }
  marchRaysSimd(s, march, count, counters, makeShadowCallback(shadow, lanes));
  for (int k = 0; k < count; ++k) {
    endRayInto(march[k], results[k]);
    if (meshes)
      finishPixel(mesh[k], results[k], counters);
    else
      results[k].meshTriangle = Real(kNoTriangle);
  }
}

}  // namespace vs
