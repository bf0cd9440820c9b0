// @brief The shadow techniques as the renderer sees them: what each one builds before a frame
// (shadow map, deep shadow map, shadow volume), the key that says when that data can be
// reused, and the per-sample shadow callable handed to the raycaster.
#pragma once

#include <memory>
#include <string>

#include "deep_shadow_map.h"
#include "exact_shadow.h"
#include "light_space.h"
#include "mesh_shadow.h"
#include "scene.h"
#include "shadow_map.h"
#include "shadow_rays.h"
#include "shadow_volume.h"

namespace vs {

enum class Technique {
  None,
  RaysOpaque,
  Rays,
  RaysOpaqueCached,
  RaysCached,
  ShadowMap,
  DeepShadowMap,
  DeepShadowMapCached
};
Technique parseTechniqueName(const std::string& name);
bool isCached(Technique t);  // keeps a shadow volume
bool usesMap(Technique t);   // keeps a shadow map or deep shadow map

enum class ShadowMode { Discrete, Exact };

// Everything a technique precomputes for a frame.
struct ShadowState {
  Technique technique = Technique::None;
  ShadowMode mode = ShadowMode::Discrete;
  LightSpace lightSpace;
  FeelerSetup feeler;
  ExactSetup exact;
  DeepShadowParams deep;
  int pcf = 1;
  Real biasWorld = 0;
  ShadowMap map;
  DeepShadowMap deepMap;
  ShadowVolume volume;
  VolumeTexture volumeTexture;
  // Meshes (null: the scene has none). Discrete: their light-space depth map (the shadow map
  // technique folds it into `map`); exact: occlusion rays starting `meshNearWorld` out.
  const MeshScene* meshes = nullptr;
  ShadowMap meshMap;
  Real meshNearWorld = 0;
  double buildMs = 0;     // time spent building the data above
  std::string builtWhat;  // "shadow map", "deep shadow map", "shadow volume", ...
};

// The cache key: every input the precomputed data depends on (light, transfer function,
// threshold and technique parameters, volume, mode), and nothing it does not (the camera).
std::string shadowCacheKey(const Scene& scene, ShadowMode mode);

struct PreparedScene;
// The light's frame of a scene: over the volume box and every mesh, so meshes cast into the maps.
// With `forMaps`, a point light inside that bounding sphere is an InputError.
LightSpace sceneLightSpace(const PreparedScene& prepared, const RaycastSetup& setup, bool forMaps);

std::shared_ptr<ShadowState> buildShadowState(const PreparedScene& prepared,
                                              const RaycastSetup& setup, ShadowMode mode,
                                              const ProgressFn& progress = {});

// The meshes' share of a point's shadow in discrete mode, with the technique's bias (1 without
// meshes).
VS_INLINE Real meshShadow(const ShadowState& st, Real biasWorld, vec3 pWorld) {
  return st.meshes ? meshShadowLookup(st.meshMap, st.lightSpace, biasWorld, pWorld) : Real(1);
}
VS_INLINE Real meshShadowExact(const ShadowState& st, vec3 pWorld) {
  return st.meshes ? meshShadowExact(*st.meshes, st.lightSpace, st.meshNearWorld, pWorld) : Real(1);
}
// Shadow volumes cover the volume box; mesh points outside it take the uncached factor.
VS_INLINE bool insideBox(const RaycastSetup& s, vec3 pWorld) {
  return glm::all(glm::greaterThanEqual(pWorld, s.boxMinWorld)) &&
         glm::all(glm::lessThanEqual(pWorld, s.boxMaxWorld));
}

// The shadow factor of a technique at a point, uncached form (what a cache cell stores).
Real uncachedShadow(const ShadowState& st, const RaycastSetup& s, vec3 pWorld,
                    int* layers = nullptr);

// Calls body(shadowFn) with the technique's callable, shadowFn(pWorld, int* layers) -> S, so
// the march loop is compiled once per technique with the lookup inlined.
template <class Body>
void withShadowFunction(const ShadowState& st, const RaycastSetup& s, Body&& body) {
  if (st.mode == ShadowMode::Exact) {
    // The continuous quantity each technique approximates; caches and maps do not exist here.
    switch (st.technique) {
      case Technique::None:
        return body([](vec3, int*) { return Real(1); });
      case Technique::RaysOpaque:
      case Technique::RaysOpaqueCached:
      case Technique::ShadowMap:
        return body([&](vec3 p, int*) {
          return Real(exactShadowOpaque(s, st.lightSpace, st.exact, p)) * meshShadowExact(st, p);
        });
      default:
        return body([&](vec3 p, int*) {
          return Real(exactShadowTransmittance(s, st.lightSpace, st.exact, p)) *
                 meshShadowExact(st, p);
        });
    }
  }
  const Real offset = st.feeler.offsetWorld;
  switch (st.technique) {
    case Technique::None:
      return body([](vec3, int*) { return Real(1); });
    case Technique::RaysOpaque:
      return body([&](vec3 p, int*) {
        return shadowRayOpaque(s, st.lightSpace, st.feeler, p) * meshShadow(st, offset, p);
      });
    case Technique::Rays:
      return body([&](vec3 p, int*) {
        return shadowRayTransmittance(s, st.lightSpace, st.feeler, p) * meshShadow(st, offset, p);
      });
    case Technique::RaysOpaqueCached:
    case Technique::RaysCached:
    case Technique::DeepShadowMapCached:
      return body([&](vec3 p, int* layers) {
        if (st.meshes && !insideBox(s, p)) return uncachedShadow(st, s, p, layers);
        return shadowVolumeLookup(st.volumeTexture, s, p);
      });
    case Technique::ShadowMap:
      return body([&](vec3 p, int*) {
        return shadowMapLookup(st.map, st.lightSpace, st.pcf, st.biasWorld, p);
      });
    case Technique::DeepShadowMap:
      return body([&](vec3 p, int* layers) {
        return deepShadowLookup(st.deepMap, st.lightSpace, st.biasWorld, p, layers) *
               meshShadow(st, st.biasWorld, p);
      });
  }
}

}  // namespace vs
