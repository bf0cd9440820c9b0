#include "frame/shadow_technique.h"

#include <chrono>
#include <utility>

#include "base/error.h"
#include "frame/render_plan.h"
#include "frame/prepared_scene.h"
#include "techniques/shadow_volume_sparse.h"
#include "techniques/shadow_volume_sweep.h"
#include "simd/simd_sweep.h"

namespace vs {

Technique parseTechniqueName(const std::string& n) {
  if (const TechniqueInfo* row = findTechnique(n)) return row->technique;
  throw InputError("", "technique.name", "unknown technique '" + n + "'");
}

ShadowMode parseShadowMode(const std::string& n) {
  if (n == "discrete") return ShadowMode::Discrete;
  if (n == "exact-shadows") return ShadowMode::ExactShadows;
  if (n == "exact") return ShadowMode::Exact;
  throw InputError("<command line>", "--mode", "unknown mode '" + n + "'");
}

const char* shadowModeName(ShadowMode mode) {
  switch (mode) {
    case ShadowMode::Discrete:
      return "discrete";
    case ShadowMode::ExactShadows:
      return "exact-shadows";
    case ShadowMode::Exact:
      break;
  }
  return "exact";
}

std::string shadowCacheKey(const Scene& scene, ShadowMode mode) {
  nlohmann::json all = sceneToJson(scene);
  nlohmann::json key = {{"mode", shadowModeName(mode)},
                        {"volume", all["volume"]},
                        {"transfer_function", all["transfer_function"]},
                        {"light", all["light"]},
                        {"meshes", all["meshes"]},
                        {"technique", all["technique"]},
                        {"reference_step", scene.render.referenceStepVoxels}};
  return key.dump();
}

Real uncachedShadow(const ShadowState& st, const RaycastSetup& s, vec3 pWorld, int* layers) {
  switch (techniqueInfo(st.technique).lookup) {
    case ShadowLookup::One:
      return Real(1);
    case ShadowLookup::FeelerOpaque:
      return shadowRayOpaque(s, st.lightSpace, st.feeler, pWorld) *
             meshShadow(st, st.feeler.offsetWorld, pWorld);
    case ShadowLookup::FeelerTransmittance:
      return shadowRayTransmittance(s, st.lightSpace, st.feeler, pWorld) *
             meshShadow(st, st.feeler.offsetWorld, pWorld);
    case ShadowLookup::ShadowMap:
      return shadowMapLookup(st.map, st.lightSpace, st.pcf, st.biasWorld, pWorld);
    case ShadowLookup::DeepShadowMap:
      return deepShadowLookup(st.deepMap, st.lightSpace, st.biasWorld, pWorld, layers) *
             meshShadow(st, st.biasWorld, pWorld);
  }
  return Real(1);  // unreachable: the switch names every lookup
}

uint64_t ShadowState::feelerSkippedTotal() const {
  return feelerSkips ? feelerSkips->combine([](uint64_t a, uint64_t b) { return a + b; }) : 0;
}

LightSpace sceneLightSpace(const PreparedScene& p, const RaycastSetup& s, bool forMaps) {
  vec3 boundsMin = s.boxMinWorld, boundsMax = s.boxMaxWorld;
  if (p.meshes) {
    boundsMin = glm::min(boundsMin, p.meshes->boundsMinWorld());
    boundsMax = glm::max(boundsMax, p.meshes->boundsMaxWorld());
  }
  return makeLightSpace(s.light, boundsMin, boundsMax, forMaps);
}

std::shared_ptr<ShadowState> shadowParameters(const PreparedScene& p, const RaycastSetup& s,
                                              const RenderPlan& plan) {
  auto st = std::make_shared<ShadowState>();
  const TechniqueDesc& td = p.scene.technique;
  const double voxel = p.volume.minSpacing();
  st->technique = plan.technique;
  st->mode = plan.mode;
  st->meshes = p.meshes.get();
  st->lightSpace = namingFile(p.scene.sourceName, [&] {
    return sceneLightSpace(p, s, usesMap(st->technique) && plan.mode == ShadowMode::Discrete);
  });
  // A twentieth of a voxel clears the float error of a mesh hit point (about 1e-7 of the
  // scene's size) without missing a real occluder.
  st->meshNearWorld = Real(0.05 * voxel);
  st->feeler.offsetWorld = Real(td.offsetVoxels * voxel);
  st->feeler.stepWorld = Real(td.feelerStepVoxels * voxel);
  st->feeler.stepRatio = Real(td.feelerStepVoxels / p.scene.render.referenceStepVoxels);
  st->feeler.tau = Real(td.tau);
  // The cutoff stops feelers; the sweep has none (scene.cpp refuses the pair in a file).
  if (plan.shadowVolumeBuild != ShadowVolumeBuild::Sweep)
    st->feeler.stopDepthLog2 = feelerStopDepthLog2(td.shadowCutoff);
  st->exact.tau = td.tau;
  st->exact.referenceStepWorld = p.scene.render.referenceStepVoxels * voxel;
  st->exact.kinks = findTransferKinks(s.transfer);
  st->deep.epsilon = Real(td.epsilon);
  st->deep.layers = td.layers;
  st->deep.maxSegmentSamples = td.maxSegmentSamples;
  st->deep.compression = parseDeepCompression(td.compression);
  st->pcf = td.pcf;
  st->biasWorld = Real(td.biasVoxels * voxel);
  if (plan.feelerSkip || plan.thresholdSkip) {
    st->feelerSkips = std::make_shared<FeelerSkipCounter>(uint64_t(0));
    st->feeler.skipped = st->feelerSkips.get();
  }
  if (plan.feelerSkip) {
    st->feelerGrid = std::make_shared<const EmptySpaceGrid>(p.skip);
    st->feeler.skip = st->feelerGrid.get();
  }
  if (plan.thresholdSkip) {
    // A deep shadow map's samples before the first hit add their alpha: only alpha 0 is jumped.
    const bool alphaZeroToo = techniqueInfo(plan.technique).map == MapData::DeepShadowMap;
    // From the empty-space grid's block ranges where it has them: O(blocks), not a pass over
    // the volume.
    st->thresholdGrid = std::make_shared<const EmptySpaceGrid>(
        p.skip.ranges.valid()
            ? buildBelowTauGrid(p.skip.ranges, p.table, st->feeler.tau, alphaZeroToo)
            : buildBelowTauGrid(p.volume, p.table, st->feeler.tau, alphaZeroToo, p.skip.blockSize));
    st->texelSkips = std::make_shared<FeelerSkipCounter>(uint64_t(0));
    st->feeler.thresholdSkip = st->thresholdGrid.get();
    st->feeler.texelsWithoutSamples = st->texelSkips.get();
  }
  return st;
}

std::shared_ptr<ShadowState> buildShadowState(const PreparedScene& p, const RaycastSetup& s,
                                              ShadowMode mode, const ProgressFn& progress) {
  return buildShadowState(p, s, makeRenderPlan(p, Backend::Cpu, mode), progress);
}

// The one place the shadow volume's build is chosen: a feeler per cell (uncachedShadow), or the
// light sweep with the meshes' factor applied per cell as uncachedShadow applies it.
// `segmentsWithoutSamples` receives the sweep's count of segments answered without a fetch.
ShadowVolume fillShadowVolume(const PreparedScene& p, const RaycastSetup& s, const RenderPlan& plan,
                              const ShadowState& st, const ProgressFn& progress,
                              uint64_t& segmentsWithoutSamples) {
  if (plan.shadowVolumeBuild == ShadowVolumeBuild::Feelers) {
    std::vector<uint8_t> cells;
    if (plan.sparseShadowVolume)
      cells = cellsAlphaSamplesRead(p.volume, p.table, plan.shadowVolumeResolution,
                                    plan.shadowVolumeSegmentTexels, plan.shadowVolumeReachCells);
    return buildShadowVolume(
        s, plan.shadowVolumeResolution, [&](vec3 q) { return uncachedShadow(st, s, q); }, progress,
        std::move(cells));
  }
  SweepSetup w = namingFile(p.scene.sourceName, [&] {
    return makeSweepSetup(s, st.lightSpace, st.feeler, st.technique == Technique::RaysOpaqueCached,
                          plan.shadowVolumeResolution);
  });
  if (plan.simdSweep) useSimdSweep(w);
  FeelerSkipCounter segments(uint64_t(0));
  w.segmentsWithoutSamples = &segments;
  ShadowVolume v = buildShadowVolumeSweep(w, progress);
  segmentsWithoutSamples = segments.combine([](uint64_t a, uint64_t b) { return a + b; });
  if (st.meshes) {
    const ivec3 r = v.res;
    for (int z = 0; z < r.z; ++z)
      for (int y = 0; y < r.y; ++y)
        for (int x = 0; x < r.x; ++x) {
          float& c = v.factor[size_t(x) + size_t(r.x) * (size_t(y) + size_t(r.y) * size_t(z))];
          c = float(Real(c) *
                    meshShadow(st, st.feeler.offsetWorld, shadowCellWorld(s, r, x, y, z)));
        }
  }
  return v;
}

std::shared_ptr<ShadowState> buildShadowState(const PreparedScene& p, const RaycastSetup& s,
                                              const RenderPlan& plan, const ProgressFn& progress) {
  auto t0 = std::chrono::steady_clock::now();
  std::shared_ptr<ShadowState> st = shadowParameters(p, s, plan);
  const ivec3 mapRes = plan.mapResolution;
  if (plan.meshDepthMap) {
    st->meshMap = buildMeshDepthMap(*st->meshes, st->lightSpace, mapRes);
    st->builtWhat = "mesh depth map";
  }
  auto also = [&](const char* what) {
    st->builtWhat += st->builtWhat.empty() ? what : std::string(" + ") + what;
  };
  if (plan.shadowMap) {
    st->map = buildShadowMap(s, st->lightSpace, st->feeler, mapRes);
    // Meshes are occluders at their own depth.
    if (plan.meshDepthMap)
      for (size_t k = 0; k < st->map.depth.size(); ++k)
        st->map.depth[k] = std::min(st->map.depth[k], st->meshMap.depth[k]);
    also("shadow map");
  }
  if (plan.deepShadowMap) {
    st->deepMap = buildDeepShadowMap(s, st->lightSpace, st->feeler, st->deep, mapRes,
                                     plan.meshDepthMap ? &st->meshMap.depth : nullptr);
    also("deep shadow map");
  }
  if (plan.shadowVolume) {
    st->volume = fillShadowVolume(p, s, plan, *st, progress, st->sweepSegmentsWithoutSamples);
    st->volumeTexture = st->volume.texture();
    st->shadowCellsBuilt = st->volume.built.empty() ? uint64_t(st->volume.factor.size())
                                                    : countCells(st->volume.built);
    also(plan.shadowVolumeBuild == ShadowVolumeBuild::Sweep ? "shadow volume (sweep)"
                                                            : "shadow volume");
  }
  st->feelerSkippedInBuild = st->feelerSkippedTotal();
  if (st->texelSkips)
    st->texelsWithoutSamples =
        st->texelSkips->combine([](uint64_t a, uint64_t b) { return a + b; });
  st->buildMs =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  // A diagnostic, outside the build's time: what the built fraction is measured against (the
  // cells built, when the build's mask is the post-classified one).
  if (plan.shadowVolume)
    st->shadowCellsReadable =
        plan.sparseShadowVolume && plan.shadowVolumeSegmentTexels == 0 &&
                plan.shadowVolumeReachCells == kTrilinearReachCells
            ? st->shadowCellsBuilt
            : countCells(cellsAlphaSamplesRead(p.volume, p.table, plan.shadowVolumeResolution));
  return st;
}

std::shared_ptr<const ShadowState> ShadowCache::get(const PreparedScene& p,
                                                    const RaycastSetup& setup,
                                                    const RenderPlan& plan, bool forceRebuild,
                                                    bool& built, const ProgressFn& progress) {
  // Data built for the scene's technique, or none when the plan left the shadow out.
  std::string key = shadowCacheKey(p.scene, plan.mode) + (plan.shadowLeftOut ? " left out" : "");
  built = forceRebuild || !state_ || key != key_;
  if (built) {
    state_ = buildShadowState(p, setup, plan, progress);
    key_ = std::move(key);
  }
  return state_;
}

}  // namespace vs
