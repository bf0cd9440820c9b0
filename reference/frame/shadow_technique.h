// @brief The shadow techniques as the renderer sees them: what each one builds before a frame
// (shadow map, deep shadow map, shadow volume), the key that says when that data can be
// reused, and the per-sample shadow callable handed to the raycaster.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "techniques/deep_shadow_map.h"
#include "exact/exact_shadow.h"
#include "march/light_space.h"
#include "mesh/mesh_shadow.h"
#include "scene/scene.h"
#include "techniques/shadow_map.h"
#include "techniques/shadow_rays.h"
#include "techniques/shadow_volume.h"
#include "techniques/technique_table.h"

namespace vs {

Technique parseTechniqueName(const std::string& name);  // a row of kTechniques by name

// Discrete: what a shader runs. ExactShadows: the discrete primary march with each technique's
// exact shadow factor at every sample (isolates the shadow approximation's error). Exact: the
// continuous primary integral with the exact shadow factor.
enum class ShadowMode { Discrete, ExactShadows, Exact };
ShadowMode parseShadowMode(const std::string& name);  // "discrete", "exact-shadows", "exact"
const char* shadowModeName(ShadowMode mode);
// The shadow factor is the technique's exact one (no maps, no caches).
inline bool usesExactShadows(ShadowMode mode) { return mode != ShadowMode::Discrete; }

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
  // Transmittance feelers' empty blocks (a copy of the scene's grid, so a cached state never
  // points into a prepared scene) and their jump counter; null unless the plan's
  // feeler_empty_space runs.
  std::shared_ptr<const EmptySpaceGrid> feelerGrid;
  std::shared_ptr<FeelerSkipCounter> feelerSkips;
  uint64_t feelerSkippedInBuild = 0;  // positions jumped while building the data below
  uint64_t feelerSkippedTotal() const;
  // The tau-testing light rays' blocks below tau (and, for a deep shadow map, of alpha 0) and
  // the count of map texels they answered without a sample; null unless the plan's
  // threshold_empty_space runs.
  std::shared_ptr<const EmptySpaceGrid> thresholdGrid;
  std::shared_ptr<FeelerSkipCounter> texelSkips;
  uint64_t texelsWithoutSamples = 0;  // in the build of the maps above
  // The light sweep's segments answered without a fetch (every sample in a jumped block).
  uint64_t sweepSegmentsWithoutSamples = 0;
  // Shadow volume cells computed, and those a sample with non-zero alpha can read.
  uint64_t shadowCellsBuilt = 0, shadowCellsReadable = 0;
  double buildMs = 0;     // time spent building the data above
  std::string builtWhat;  // "shadow map", "deep shadow map", "shadow volume", ...
};

// The cache key: every input the precomputed data depends on (light, transfer function,
// threshold and technique parameters, volume, mode), and nothing it does not (the camera).
std::string shadowCacheKey(const Scene& scene, ShadowMode mode);

struct PreparedScene;
struct RenderPlan;
// The light's frame of a scene: over the volume box and every mesh, so meshes cast into the maps.
// With `forMaps`, a point light inside that bounding sphere is an InputError.
LightSpace sceneLightSpace(const PreparedScene& prepared, const RaycastSetup& setup, bool forMaps);

// The technique's parameters (light space, feeler, exact and deep-map settings, bias) with no
// data built: what the GPU path uploads, and the first half of buildShadowState. The light
// space checks a point light against the maps' frame when `plan` keeps a map.
std::shared_ptr<ShadowState> shadowParameters(const PreparedScene& prepared,
                                              const RaycastSetup& setup, const RenderPlan& plan);
// The parameters and the data `plan` names (mesh depth map, shadow map, deep shadow map,
// shadow volume), nothing else.
std::shared_ptr<ShadowState> buildShadowState(const PreparedScene& prepared,
                                              const RaycastSetup& setup, const RenderPlan& plan,
                                              const ProgressFn& progress = {});
// The same under the CPU plan of `mode` (makeRenderPlan).
std::shared_ptr<ShadowState> buildShadowState(const PreparedScene& prepared,
                                              const RaycastSetup& setup, ShadowMode mode,
                                              const ProgressFn& progress = {});

// Holds one technique's precomputed shadow data between frames, with the key it was built for:
// a frame reuses it unless the key changed (light, transfer function, threshold, volume,
// technique parameters, mode) or a rebuild is forced (the paper's RC column).
class ShadowCache {
 public:
  std::shared_ptr<const ShadowState> get(const PreparedScene& prepared, const RaycastSetup& setup,
                                         const RenderPlan& plan, bool forceRebuild, bool& built,
                                         const ProgressFn& progress = {});
  // The data of the last get() (null before one): what that frame rendered with.
  std::shared_ptr<const ShadowState> state() const { return state_; }

 private:
  std::string key_;
  std::shared_ptr<const ShadowState> state_;
};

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

// Exact modes: the technique's exact shadow factor at a point with its error estimate, to
// absolute error `error` (its exact form: no maps, no caches; meshes by an occlusion ray).
inline Estimate exactShadow(const ShadowState& st, const RaycastSetup& s, glm::dvec3 pWorld,
                            double error) {
  switch (exactFormOf(st.technique)) {
    case ExactForm::None:
      return {1.0, 0.0};
    case ExactForm::Opaque:
      // A 0/1 outcome found exactly: no error beyond the crossing's rounding.
      return {exactShadowOpaque(s, st.lightSpace, st.exact, vec3(pWorld)) *
                  double(meshShadowExact(st, vec3(pWorld))),
              0.0};
    case ExactForm::Transmittance:
      break;
  }
  const double mesh = double(meshShadowExact(st, vec3(pWorld)));
  if (mesh == 0) return {0.0, 0.0};
  return exactShadowTransmittance(s, st.lightSpace, st.exact, pWorld, error);
}

// Calls body(shadowFn) with the technique's callable, shadowFn(pWorld, int* layers) -> S, so
// the march loop is compiled once per technique with the lookup inlined. In the exact modes
// the callable is the exact shadow to absolute error `exactError`.
// The technique's factor as a PlainFeeler where it is exactly one (the `rays` lambda of
// withShadowFunction without meshes: meshShadow is then 1), else none.
inline std::optional<PlainFeeler> plainFeelerOf(const ShadowState& st) {
  const TechniqueInfo& info = techniqueInfo(st.technique);
  if (usesExactShadows(st.mode) || info.cached || st.meshes ||
      info.lookup != ShadowLookup::FeelerTransmittance)
    return std::nullopt;
  return PlainFeeler{&st.lightSpace, &st.feeler};
}

// Where the technique's factor is exactly deepShadowLookup of a directional light (discrete
// deep-shadow-map without meshes, whose meshShadow is then 1, and a map with vertices whose
// indices fit the lanes' 32-bit gathers; the lanes read vertex 0 of every texel, so an empty map
// takes the callable): what the SIMD march looks up in lanes; else none.
inline std::optional<PlainDeepMap> plainDeepMapOf(const ShadowState& st) {
  constexpr size_t kMaxGatherFloats = size_t(1) << 31;
  const TechniqueInfo& info = techniqueInfo(st.technique);
  if (usesExactShadows(st.mode) || info.cached || st.meshes ||
      info.lookup != ShadowLookup::DeepShadowMap || !st.lightSpace.directional ||
      !st.deepMap.hasCountWords() || st.deepMap.vertices.empty() ||
      st.deepMap.vertices.size() * 2 >= kMaxGatherFloats)
    return std::nullopt;
  return PlainDeepMap{&st.deepMap, &st.lightSpace, st.biasWorld};
}

// Whether the technique's factor is 1 with no layers on every sample (withShadowFunction's
// `Real(1)` callables: `none`, in the discrete and the exact modes).
inline bool unshadowedOf(const ShadowState& st) {
  if (usesExactShadows(st.mode)) return exactFormOf(st.technique) == ExactForm::None;
  const TechniqueInfo& info = techniqueInfo(st.technique);
  return !info.cached && info.lookup == ShadowLookup::One;
}

template <class Body>
void withShadowFunction(const ShadowState& st, const RaycastSetup& s, Body&& body,
                        double exactError = kDefaultExactError) {
  if (usesExactShadows(st.mode)) {
    if (exactFormOf(st.technique) == ExactForm::None)
      return body([](vec3, int*) { return Real(1); });
    return body([&st, &s, exactError](vec3 p, int*) {
      return Real(exactShadow(st, s, glm::dvec3(p), exactError).value);
    });
  }
  const TechniqueInfo& info = techniqueInfo(st.technique);
  if (info.cached)
    return body([&](vec3 p, int* layers) {
      if (st.meshes && !insideBox(s, p)) return uncachedShadow(st, s, p, layers);
      return shadowVolumeLookup(st.volumeTexture, s, p);
    });
  const Real offset = st.feeler.offsetWorld;
  switch (info.lookup) {
    case ShadowLookup::One:
      return body([](vec3, int*) { return Real(1); });
    case ShadowLookup::FeelerOpaque:
      return body([&](vec3 p, int*) {
        return shadowRayOpaque(s, st.lightSpace, st.feeler, p) * meshShadow(st, offset, p);
      });
    case ShadowLookup::FeelerTransmittance:
      return body([&](vec3 p, int*) {
        return shadowRayTransmittance(s, st.lightSpace, st.feeler, p) * meshShadow(st, offset, p);
      });
    case ShadowLookup::ShadowMap:
      return body([&](vec3 p, int*) {
        return shadowMapLookup(st.map, st.lightSpace, st.pcf, st.biasWorld, p);
      });
    case ShadowLookup::DeepShadowMap:
      return body([&](vec3 p, int* layers) {
        return deepShadowLookup(st.deepMap, st.lightSpace, st.biasWorld, p, layers) *
               meshShadow(st, st.biasWorld, p);
      });
  }
}

}  // namespace vs
