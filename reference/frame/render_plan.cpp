#include "frame/render_plan.h"

#include <fmt/format.h>

#include "base/error.h"
#include "frame/memory_budget.h"
#include "frame/renderer.h"
#include "techniques/shadow_volume_sparse.h"
#include "simd/simd_march.h"
#include "simd/simd_sweep.h"

namespace vs {
namespace {

// Buffer sizes, as reference/frame/memory_budget.cpp counts them (the shared ones in memory_budget.h).
constexpr uint64_t kFloatBytes = 4;
constexpr uint64_t kRgba32fBytes = 16;
constexpr int kGpuDeepTargets = 4;        // RGBA32F layers of two vertices each
constexpr uint64_t kGpuFrameTargets = 3;  // RGBA32F colour targets per pixel

uint64_t cells(ivec3 r) { return uint64_t(r.x) * uint64_t(r.y) * uint64_t(r.z); }

PlanStage runs(std::string name, std::string reason, uint64_t bytes = 0) {
  PlanStage s;
  s.name = std::move(name);
  s.runs = true;
  s.reason = std::move(reason);
  s.memoryBytes = bytes;
  return s;
}

PlanStage leftOut(std::string name, std::string reason) {
  PlanStage s;
  s.name = std::move(name);
  s.reason = std::move(reason);
  return s;
}

// Why the technique's light rays fetch every sample, or "" when its feelers jump empty blocks.
// Only a transmittance feeler can: a sample of alpha 0 adds no optical depth. The opaque
// feelers, the shadow map and the deep shadow map test intensity against tau, and a block of
// alpha 0 may hold intensity >= tau.
std::string whyFeelersMarchAll(const RenderPlan& plan, const PreparedScene& p) {
  const Technique t = plan.technique;
  if (t == Technique::None) return "no light rays";
  if (plan.backend == Backend::Gpu)
    return "the GPU's feelers fetch every sample (shaders/shadow_rays.glsl): the same S";
  if (t != Technique::Rays && t != Technique::RaysCached)
    return "the technique's light rays test intensity against tau, which a block of alpha 0 "
           "may reach (threshold_empty_space jumps the blocks below tau)";
  if (!p.skip.valid()) return "render.empty_space_skipping is false";
  if (!p.scene.render.leaveOut) return "render.leave_out is false";
  return "";
}

// Why the technique's light rays that test intensity against tau fetch every sample, or ""
// when they jump the blocks below tau. A deep shadow map compressed other than greedily keeps
// every sample of a texel's ray, so only the greedy build (whose polyline starts at the first
// hit) jumps, and only before that hit.
std::string whyThresholdRaysMarchAll(const RenderPlan& plan, const PreparedScene& p) {
  const TechniqueInfo& info = techniqueInfo(plan.technique);
  if (plan.technique == Technique::None) return "no light rays";
  if (info.lookup != ShadowLookup::FeelerOpaque && info.map == MapData::None)
    return "no light ray of the technique tests tau (its feelers sum alpha: feeler_empty_space)";
  if (plan.backend == Backend::Gpu)
    return "the GPU's light rays and map passes fetch every sample (shaders/shadow_rays.glsl): "
           "the same result";
  const std::string& compression = p.scene.technique.compression;
  if (info.map == MapData::DeepShadowMap && compression != "greedy")
    return "technique.compression " + compression + " keeps every sample of a texel's ray";
  if (!p.skip.valid()) return "render.empty_space_skipping is false";
  if (!p.scene.render.leaveOut) return "render.leave_out is false";
  return "";
}

// Why the shadow volume computes every cell, or "" when it computes only those a sample that
// asks for S can fetch. A mesh hit inside the box looks the volume up at a surface point whose
// alpha may be 0, so with meshes every cell is built.
std::string whyShadowVolumeDense(const RenderPlan& plan, const PreparedScene& p) {
  if (plan.backend == Backend::Gpu) return "the GPU's compute pass fills every cell";
  if (!p.scene.render.leaveOut) return "render.leave_out is false";
  if (p.meshes) return "the scene lists meshes: a mesh hit may look up a cell of alpha 0";
  if (plan.shadowVolumeBuild == ShadowVolumeBuild::Sweep)
    return "the light sweep fills every cell: each one's value feeds the next slice";
  return "";
}

// Whether the light sweep runs its rows in SIMD lanes: the same switch as the primary march's.
void decideSweepLanes(RenderPlan& plan, const PreparedScene& p) {
  if (!plan.shadowVolume || plan.shadowVolumeBuild != ShadowVolumeBuild::Sweep) return;
  if (plan.backend == Backend::Gpu)
    plan.sweepScalarReason = "the GPU sweeps in its compute pass";
  else if (!p.scene.render.simd)
    plan.sweepScalarReason = "render.simd is false";
  else
    plan.sweepScalarReason =
        simdSweepFallback(int64_t(p.volume.storedVoxelCount()), plan.shadowVolumeResolution);
  plan.simdSweep = plan.sweepScalarReason.empty();
}

// What the technique keeps, from its name and the mode: the one place this is decided.
void decideTechniqueData(RenderPlan& plan, const PreparedScene& p) {
  const TechniqueDesc& td = p.scene.technique;
  plan.mapResolution = ivec3(td.mapResolution, td.mapResolution, 1);
  plan.shadowVolumeResolution =
      td.shadowVolumeResolution ? *td.shadowVolumeResolution : p.volume.dims;
  const TechniqueInfo& info = techniqueInfo(plan.technique);
  if (usesExactShadows(plan.mode) || info.lookup == ShadowLookup::One) return;
  plan.meshDepthMap = p.meshes != nullptr;
  plan.shadowMap = info.map == MapData::ShadowMap;
  plan.deepShadowMap = info.map == MapData::DeepShadowMap;
  plan.shadowVolume = info.cached;
  plan.feelerSkip = whyFeelersMarchAll(plan, p).empty();
  plan.thresholdSkip = whyThresholdRaysMarchAll(plan, p).empty();
  if (info.cached && (info.lookup == ShadowLookup::FeelerOpaque ||
                      info.lookup == ShadowLookup::FeelerTransmittance))
    plan.shadowVolumeBuild =
        namingFile(p.scene.sourceName, [&] { return parseShadowVolumeBuild(td.build); });
  plan.sparseShadowVolume = plan.shadowVolume && whyShadowVolumeDense(plan, p).empty();
  decideSweepLanes(plan, p);
  // A pre-integrated sample asks for S when its segment to the next sample has alpha.
  plan.shadowVolumeSegmentTexels =
      p.preint.valid() ? segmentReachTexels(p.scene.render.stepVoxels) : 0;
  plan.shadowVolumeReachCells = kTrilinearReachCells;
}

// The build's cost in volume samples per cell, an estimate for the plan: a feeler runs on
// average half the box's longest side; a sweep cell samples one cell's length (the light's
// obliqueness and the first slice's feelers aside).
double samplesPerCellEstimate(const RenderPlan& plan, const PreparedScene& p) {
  const ivec3 dims = p.volume.dims, r = plan.shadowVolumeResolution;
  const double step = p.scene.technique.feelerStepVoxels;
  if (plan.shadowVolumeBuild == ShadowVolumeBuild::Feelers)
    return 0.5 * double(std::max({dims.x, dims.y, dims.z})) / step;
  double cellVoxels = 0;
  for (int a = 0; a < 3; ++a) cellVoxels = std::max(cellVoxels, double(dims[a]) / double(r[a]));
  return std::max(1.0, cellVoxels / step);
}

std::string whyNoTechniqueData(const RenderPlan& plan, const Scene& scene) {
  if (plan.shadowLeftOut) return whyShadowScalesNothing(scene);
  if (plan.technique == Technique::None) return "technique none: every shadow factor is 1";
  if (usesExactShadows(plan.mode))
    return std::string(shadowModeName(plan.mode)) +
           " mode: the technique's exact factor is integrated at each sample, no data kept";
  return "";
}

nlohmann::json dimsJson(ivec3 d) { return {d.x, d.y, d.z}; }

// The crop prepareScene applied (reference/volume/volume_crop.h): dense memory before and after.
PlanStage cropStage(const PreparedScene& p) {
  const VolumeCrop& c = p.crop;
  PlanStage s = c.applied ? runs("volume_crop", c.reason) : leftOut("volume_crop", c.reason);
  s.detail = {{"dims", dimsJson(c.fullDims)},
              {"window_lo", dimsJson(c.window.lo)},
              {"window_dims", dimsJson(c.window.dims)},
              {"dense_bytes_uncropped", c.fullBytes},
              {"dense_bytes", c.storedBytes},
              {"content_window_dims", dimsJson(c.contentWindow.dims)},
              {"dense_bytes_content", c.contentBytes},
              {"transfer_crop", c.transferApplied},
              {"transfer_function", c.transferReason}};
  return s;
}

void addVolumeStages(RenderPlan& plan, const PreparedScene& p) {
  const Volume& v = p.volume;
  plan.stages.push_back(cropStage(p));
  PlanStage vol =
      runs("volume",
           v.cropped() ? "every sample reads it (its cropped window)" : "every sample reads it",
           uint64_t(v.storedVoxelCount()) * kFloatBytes);
  const std::string source = p.scene.volume.source.builtin.empty()
                                 ? p.scene.volume.source.file
                                 : "builtin:" + p.scene.volume.source.builtin;
  vol.detail = {{"dims", dimsJson(v.dims)},
                {"stored_dims", dimsJson(v.windowDims)},
                {"window", {p.window.x, p.window.y}},
                {"source", source}};
  plan.stages.push_back(std::move(vol));
  PlanStage table = runs("transfer_table", "every sample's colour and alpha",
                         uint64_t(p.table.size()) * kTableEntryBytes);
  table.detail = {{"entries", p.table.size()}, {"at", "j / (N - 1)"}};
  plan.stages.push_back(std::move(table));
  if (!p.preint.valid()) {
    plan.stages.push_back(
        leftOut("preintegrated_table", "transfer_function.preintegrated is false"));
  } else if (plan.mode == ShadowMode::Exact) {
    plan.stages.push_back(leftOut("preintegrated_table",
                                  "exact mode integrates the transfer function continuously, the "
                                  "integral the table approximates"));
  } else {
    const uint64_t n = uint64_t(p.preint.size);
    PlanStage pt = runs("preintegrated_table",
                        "each primary-ray segment's colour and alpha; light paths sample the 1D "
                        "table",
                        n * n * kTableEntryBytes);
    pt.detail = {{"entries", {n, n}}, {"step_ratio", p.preint.stepRatio}};
    plan.stages.push_back(std::move(pt));
  }
  if (p.skip.valid()) {
    PlanStage g = runs("empty_space_grid", "primary rays jump blocks whose alpha is 0",
                       uint64_t(p.skip.empty.size()));
    g.detail = {{"block_size", p.skip.blockSize},
                {"blocks", p.skip.empty.size()},
                {"empty_blocks", p.skip.emptyCount()}};
    plan.stages.push_back(std::move(g));
  } else {
    plan.stages.push_back(leftOut("empty_space_grid", "render.empty_space_skipping is false"));
  }
  if (p.meshes) {
    PlanStage m = runs("meshes", "the scene lists meshes: Embree BVH for primary and light rays");
    m.detail = {{"meshes", p.scene.meshes.size()}, {"triangles", p.meshes->triangleCount()}};
    plan.stages.push_back(std::move(m));
  } else {
    plan.stages.push_back(leftOut("meshes", "the scene lists no meshes: no Embree device, no BVH"));
  }
}

void addTechniqueStages(RenderPlan& plan, const PreparedScene& p) {
  const uint64_t texels = uint64_t(plan.mapResolution.x) * uint64_t(plan.mapResolution.y);
  const std::string none = whyNoTechniqueData(plan, p.scene);
  PlanStage ls =
      runs("light_space", "the light's frame: the light_distance channel and the technique's maps");
  ls.detail = {{"fits", p.meshes ? "volume box and meshes" : "volume box"}};
  plan.stages.push_back(std::move(ls));
  auto mapStage = [&](const char* name, bool on, const std::string& reasonOn,
                      const std::string& reasonOff, uint64_t bytes) {
    if (!on) return plan.stages.push_back(leftOut(name, none.empty() ? reasonOff : none));
    PlanStage s = runs(name, reasonOn, bytes);
    s.detail = {{"resolution", {plan.mapResolution.x, plan.mapResolution.y}}};
    plan.stages.push_back(std::move(s));
  };
  mapStage("mesh_depth_map", plan.meshDepthMap, "meshes cast shadows into the technique",
           "the scene lists no meshes", texels * kFloatBytes);
  mapStage("shadow_map", plan.shadowMap, "technique shadow-map",
           "the technique keeps no shadow map", texels * kFloatBytes);
  const uint64_t layers = uint64_t(p.scene.technique.layers);
  mapStage("deep_shadow_map", plan.deepShadowMap, "the technique keeps a deep shadow map",
           "the technique keeps no deep shadow map",
           texels * (layers * kDeepVertexBytes + kDeepCountBytes));
  if (plan.deepShadowMap) plan.stage("deep_shadow_map")->detail["layers"] = layers;
  if (plan.shadowVolume) {
    const ivec3 r = plan.shadowVolumeResolution;
    // The sweep keeps its swept field beside the gathered volume while it builds.
    const uint64_t copies = plan.shadowVolumeBuild == ShadowVolumeBuild::Sweep ? 2 : 1;
    PlanStage s = runs("shadow_volume", "the technique caches its factor per cell",
                       copies * cells(r) * kFloatBytes);
    s.detail = {{"resolution", {r.x, r.y, r.z}},
                {"cells", cells(r)},
                {"sparse", plan.sparseShadowVolume},
                {"sparse_reason",
                 !plan.sparseShadowVolume ? whyShadowVolumeDense(plan, p)
                 : plan.shadowVolumeSegmentTexels == 0
                     ? "only cells a sample of non-zero alpha can fetch"
                     : "only cells a sample whose pre-integrated segment has non-zero alpha "
                       "can fetch"}};
    if (plan.technique != Technique::DeepShadowMapCached) {
      s.detail["build"] = shadowVolumeBuildName(plan.shadowVolumeBuild);
      s.detail["samples_per_cell_estimate"] = samplesPerCellEstimate(plan, p);
    }
    if (plan.shadowVolumeBuild == ShadowVolumeBuild::Sweep) {
      // Which path filled the sweep's rows, as primary_march says for the march.
      s.detail["sweep_simd"] = plan.simdSweep;
      s.detail["sweep_path"] = plan.simdSweep ? "SIMD lanes (" + simdTargetName() + ", " +
                                                    std::to_string(simdLanes()) + " cells)"
                                              : "scalar (" + plan.sweepScalarReason + ")";
    }
    plan.stages.push_back(std::move(s));
  } else {
    plan.stages.push_back(
        leftOut("shadow_volume", none.empty() ? "the technique caches no shadow volume" : none));
  }
}

// Whether each shaded sample (and each mesh hit) asks the technique for its factor.
void addShadowFactor(RenderPlan& plan, const PreparedScene& p) {
  if (plan.technique != Technique::None) {
    PlanStage s = runs("shadow_factor",
                       "each shaded sample and mesh hit asks the "
                       "technique for S (the shadow channel: the first's)");
    // Transmittance feelers stop at the cutoff (0: at the opaque floor only).
    if (techniqueInfo(plan.technique).lookup == ShadowLookup::FeelerTransmittance &&
        plan.shadowVolumeBuild != ShadowVolumeBuild::Sweep)
      s.detail = {{"shadow_cutoff", p.scene.technique.shadowCutoff}};
    plan.stages.push_back(std::move(s));
    return;
  }
  plan.stages.push_back(leftOut(
      "shadow_factor",
      (plan.shadowLeftOut ? whyShadowScalesNothing(p.scene) : std::string("technique none")) +
          ": S is 1, the shadow channel holds 1"));
}

void addFeelerSkip(RenderPlan& plan, const PreparedScene& p) {
  if (!plan.feelerSkip) {
    const std::string none = whyNoTechniqueData(plan, p.scene);
    plan.stages.push_back(
        leftOut("feeler_empty_space", none.empty() ? whyFeelersMarchAll(plan, p) : none));
    return;
  }
  plan.stages.push_back(
      runs("feeler_empty_space",
           !plan.shadowVolume ? "every sample's feeler jumps blocks whose alpha is 0"
           : plan.shadowVolumeBuild == ShadowVolumeBuild::Sweep
               ? "the light sweep's segment samples and its edge cells' feelers jump blocks whose "
                 "alpha is 0"
               : "the shadow volume's cell feelers jump blocks whose alpha is 0"));
}

void addThresholdSkip(RenderPlan& plan, const PreparedScene& p) {
  if (!plan.thresholdSkip) {
    const std::string none = whyNoTechniqueData(plan, p.scene);
    plan.stages.push_back(
        leftOut("threshold_empty_space", none.empty() ? whyThresholdRaysMarchAll(plan, p) : none));
    return;
  }
  const TechniqueInfo& info = techniqueInfo(plan.technique);
  const bool deep = info.map == MapData::DeepShadowMap;
  const std::string rays = info.map == MapData::ShadowMap ? "the shadow map's texel rays"
                           : deep ? "the deep shadow map's texel rays, up to their first hit,"
                           : plan.shadowVolume && plan.shadowVolumeBuild == ShadowVolumeBuild::Sweep
                               ? "the light sweep's segment samples and its edge cells' feelers"
                           : plan.shadowVolume ? "the shadow volume's cell feelers"
                                               : "every sample's feeler";
  const std::string texels =
      info.map == MapData::None ? "" : "; a texel ray that meets no other block fetches no sample";
  const ivec3 blocks = (p.volume.dims + p.skip.blockSize - 1) / p.skip.blockSize;
  PlanStage s = runs(
      "threshold_empty_space",
      rays + " jump blocks where no sample reaches tau" + (deep ? " and alpha is 0" : "") + texels,
      cells(blocks));
  s.detail = {
      {"block_size", p.skip.blockSize}, {"tau", p.scene.technique.tau}, {"alpha_zero_too", deep}};
  plan.stages.push_back(std::move(s));
}

void addPrimaryMarch(RenderPlan& plan, const PreparedScene& p) {
  const ShadingDesc& sh = p.scene.shading;
  // Only Phong reads a normal (common.h: needsGradient).
  plan.gradient = sh.enabled && sh.model == "phong";
  plan.shadingModel = sh.enabled ? sh.model : "off";
  std::string what =
      plan.mode == ShadowMode::Exact ? "the continuous integral" : "the discrete march";
  // The SIMD march (simd_march.h) where it can take the frame; the scalar one otherwise.
  std::string scalarWhy;
  if (plan.backend != Backend::Cpu)
    scalarWhy = "the GPU marches in its fragment shader";
  else if (plan.mode != ShadowMode::Discrete)
    scalarWhy = "the exact modes march ray by ray on the scalar path";
  else if (!p.scene.render.simd)
    scalarWhy = "render.simd is false";
  else
    scalarWhy = simdMarchFallback(int64_t(p.volume.storedVoxelCount()));
  plan.simdMarch = scalarWhy.empty();
  if (plan.simdMarch)
    what += " in SIMD lanes (" + simdTargetName() + ", " + std::to_string(simdLanes()) + " rays)";
  else if (plan.backend == Backend::Cpu)
    what += " on the scalar path (" + scalarWhy + ")";
  PlanStage m = runs("primary_march", what + " of every pixel's ray");
  nlohmann::json needs = nlohmann::json::array({"field value", "transfer table"});
  if (plan.gradient) needs.push_back("gradient (4x4x4 texels)");
  if (plan.technique != Technique::None) needs.push_back("shadow factor");
  m.detail = {{"gradient", plan.gradient},
              {"shading", sh.enabled ? sh.model : "off (albedo only)"},
              {"empty_space_skipping", p.skip.valid()},
              {"simd", plan.simdMarch},
              {"simd_target", plan.simdMarch ? simdTargetName() : "none"},
              {"sample_needs", needs},
              {"pixels", uint64_t(p.scene.render.width) * uint64_t(p.scene.render.height)}};
  plan.stages.push_back(std::move(m));
}

// The GL objects the GPU renderer creates for the plan (gpu_renderer.cpp: its constructor and
// createPlanObjects), which a test counts in the context; a localising run adds the trace
// buffer and the raycast's trace variant.
void addGpuObjects(RenderPlan& plan, const PreparedScene& p) {
  using List = std::vector<std::string>;
  List textures = {"volume", "transfer_table", "frame_target_0", "frame_target_1",
                   "frame_target_2"};
  List framebuffers = {"frame"}, buffers = {"frame_uniforms"}, programs = {"raycast"};
  auto add = [](List& l, std::initializer_list<const char*> names) {
    for (const char* n : names) l.emplace_back(n);
  };
  if (p.skip.valid()) add(textures, {"empty_space_grid"});
  if (p.preint.valid()) add(textures, {"preintegrated_table"});
  if (p.meshes) {
    add(textures, {"mesh_triangles", "mesh_hit", "mesh_camera_depth"});
    add(framebuffers, {"mesh_camera"});
    add(programs, {"mesh_camera"});
  }
  if (plan.meshDepthMap) {
    add(textures, {"mesh_depth_map"});
    add(buffers, {"mesh_tiles"});
    add(programs, {"mesh_light"});
  }
  if (plan.shadowMap) {
    add(textures, {"shadow_map"});
    add(programs, {"shadow_map"});
  }
  if (plan.deepShadowMap) {
    add(textures, {"deep_layers", "deep_count"});
    add(programs, {"deep_shadow_map"});
  }
  if (plan.meshDepthMap || plan.shadowMap || plan.deepShadowMap) add(framebuffers, {"light_map"});
  if (plan.shadowVolume) {
    add(textures, {"shadow_volume"});
    if (plan.shadowVolumeBuild == ShadowVolumeBuild::Sweep) {
      add(textures, {"swept_field"});
      add(programs, {"shadow_volume_sweep", "shadow_volume_gather"});
    } else {
      add(programs, {"shadow_volume"});
    }
  }
  PlanStage s = runs("gpu_objects", "the GL objects the plan's passes use, and no others");
  s.detail = {{"textures", textures},
              {"framebuffers", framebuffers},
              {"buffers", buffers},
              {"programs", programs},
              {"localising_adds", {{"buffers", {"trace"}}, {"programs", {"raycast_trace"}}}}};
  plan.stages.push_back(std::move(s));
}

// The GPU path's passes and textures, in the order gpu_renderer.cpp runs them.
void addGpuPasses(RenderPlan& plan, const PreparedScene& p) {
  const uint64_t pixels = uint64_t(p.scene.render.width) * uint64_t(p.scene.render.height);
  const uint64_t texels = uint64_t(plan.mapResolution.x) * uint64_t(plan.mapResolution.y);
  auto pass = [&](const char* name, bool on, const std::string& why, uint64_t bytes) {
    plan.stages.push_back(on ? runs(std::string("gpu_pass:") + name, why, bytes)
                             : leftOut(std::string("gpu_pass:") + name, why));
  };
  pass("upload", true,
       p.volume.cropped()
           ? "volume (R32F 3D, the whole grid: the shaders' fetch takes no crop window), transfer "
             "table (RGBA32F 1D), empty-space grid (R8UI 3D)"
           : "volume (R32F 3D), transfer table (RGBA32F 1D), empty-space grid (R8UI 3D)",
       cells(p.volume.dims) * kFloatBytes);
  pass("mesh_light", plan.meshDepthMap,
       plan.meshDepthMap ? "the meshes' light-space depth map: a ray per texel centre against "
                           "its tile's triangles, into an R32F target"
                         : "no mesh depth map in the plan",
       texels * kFloatBytes);
  pass("shadow_map", plan.shadowMap,
       plan.shadowMap ? "light-space pass into an R32F target" : "no shadow map in the plan",
       texels * kFloatBytes);
  pass("deep_shadow_map", plan.deepShadowMap,
       plan.deepShadowMap ? "light-space pass into 4 RGBA32F layers and a count"
                          : "no deep shadow map in the plan",
       texels * (uint64_t(kGpuDeepTargets) * kRgba32fBytes + kFloatBytes));
  pass("shadow_volume", plan.shadowVolume,
       !plan.shadowVolume ? "no shadow volume in the plan"
       : plan.shadowVolumeBuild == ShadowVolumeBuild::Sweep
           ? "light sweep: one compute dispatch per slice, then the offset gather"
           : "compute pass over every cell",
       cells(plan.shadowVolumeResolution) * kFloatBytes);
  pass("mesh_camera", p.meshes != nullptr,
       p.meshes ? "the triangle each pixel's ray ends at" : "the scene lists no meshes",
       pixels * kFloatBytes);
  pass("raycast", true,
       std::string("shader variant raycast/") +
           (plan.shadowLeftOut ? std::string("none") : p.scene.technique.name),
       pixels * kGpuFrameTargets * kRgba32fBytes);
  addGpuObjects(plan, p);
}

}  // namespace

Backend parseBackend(const std::string& name) {
  if (name == "cpu") return Backend::Cpu;
  if (name == "gpu") return Backend::Gpu;
  throw InputError("<command line>", "--backend", "unknown backend '" + name + "'");
}

const char* backendName(Backend b) { return b == Backend::Gpu ? "gpu" : "cpu"; }

const PlanStage* RenderPlan::stage(const std::string& name) const {
  for (const PlanStage& s : stages)
    if (s.name == name) return &s;
  return nullptr;
}

PlanStage* RenderPlan::stage(const std::string& name) {
  return const_cast<PlanStage*>(static_cast<const RenderPlan*>(this)->stage(name));
}

uint64_t RenderPlan::memoryBytes() const {
  uint64_t sum = 0;
  for (const PlanStage& s : stages)
    if (s.runs) sum += s.memoryBytes;
  return sum;
}

nlohmann::json RenderPlan::toJson() const {
  nlohmann::json st = nlohmann::json::array();
  for (const PlanStage& s : stages) {
    nlohmann::json j = {{"stage", s.name},
                        {"runs", s.runs},
                        {"reason", s.reason},
                        {"memory_bytes", s.memoryBytes},
                        {"detail", s.detail}};
    if (s.measuredMs >= 0) j["measured_ms"] = s.measuredMs;
    if (!s.counters.empty()) j["counters"] = s.counters;
    st.push_back(std::move(j));
  }
  return {{"backend", backendName(backend)}, {"mode", shadowModeName(mode)},
          {"technique", techniqueName},      {"shading_model", shadingModel},
          {"memory_bytes", memoryBytes()},   {"stages", st}};
}

std::string whyShadowScalesNothing(const Scene& scene) {
  // reference/kernels/common.h shadeSample: Phong is ambient + S (diffuse + specular) radiance;
  // single scattering c (ambient + S phase radiance); emission-absorption c alone. Meshes are
  // Phong-lit whatever the volume's model.
  const ShadingDesc& sh = scene.shading;
  if (!sh.enabled) return "shading is off: S scales nothing";
  if (sh.model == "single-scattering") return "";
  const bool phongLit = sh.diffuse != 0 || sh.specular != 0;
  if (sh.model == "emission-absorption" && (scene.meshes.empty() || !phongLit))
    return scene.meshes.empty() ? "emission-absorption: the volume is unlit, S scales nothing"
                                : "emission-absorption, and the meshes' diffuse and specular "
                                  "are 0: S scales nothing";
  if (!phongLit) return "diffuse and specular are 0: S scales nothing";
  return "";
}

RenderPlan makeRenderPlan(const PreparedScene& p, Backend backend, ShadowMode mode) {
  RenderPlan plan;
  plan.backend = backend;
  plan.mode = mode;
  plan.techniqueName = p.scene.technique.name;
  plan.technique =
      namingFile(p.scene.sourceName, [&] { return parseTechniqueName(p.scene.technique.name); });
  if (backend == Backend::Gpu && mode != ShadowMode::Discrete)
    throw InputError("<command line>", "--mode", "the GPU backend renders --mode discrete");
  if (p.scene.render.leaveOut && plan.technique != Technique::None &&
      !whyShadowScalesNothing(p.scene).empty()) {
    plan.shadowLeftOut = true;
    plan.technique = Technique::None;
  }
  decideTechniqueData(plan, p);
  addVolumeStages(plan, p);
  addTechniqueStages(plan, p);
  addFeelerSkip(plan, p);
  addThresholdSkip(plan, p);
  addShadowFactor(plan, p);
  addPrimaryMarch(plan, p);
  if (backend == Backend::Gpu) addGpuPasses(plan, p);
  return plan;
}

MemoryNeeds memoryNeedsOf(const RenderPlan& plan, const PreparedScene& p) {
  MemoryNeeds n;
  n.volumeDims = p.volume.dims;
  n.storedDims = p.volume.windowDims;
  n.meshDepthMap = plan.meshDepthMap;
  n.shadowMap = plan.shadowMap;
  n.deepShadowMap = plan.deepShadowMap;
  n.shadowVolume = plan.shadowVolume;
  n.sweep = plan.shadowVolume && plan.shadowVolumeBuild == ShadowVolumeBuild::Sweep;
  n.gpu = plan.backend == Backend::Gpu;
  return n;
}

void recordMeasurements(RenderPlan& plan, const PreparedScene& p, const RenderStats& st) {
  auto set = [&](const char* name, double ms) {
    if (PlanStage* s = plan.stage(name); s && s->runs) s->measuredMs = ms;
  };
  set("volume", p.loadMs);
  set("empty_space_grid", p.buildMs);  // window, table and grid together
  set("meshes", p.meshBuildMs);
  for (const char* name : {"mesh_depth_map", "shadow_map", "deep_shadow_map", "shadow_volume"})
    if (PlanStage* s = plan.stage(name); s && s->runs)
      s->counters["built_this_frame"] = st.shadowBuilt;
  // The technique's data is built in one go: its time goes to the last stage it built.
  for (const char* name : {"shadow_volume", "deep_shadow_map", "shadow_map", "mesh_depth_map"})
    if (PlanStage* s = plan.stage(name); s && s->runs) {
      s->measuredMs = st.shadowBuildMs;
      break;
    }
  if (PlanStage* v = plan.stage("shadow_volume"); v && v->runs && st.shadowCellsAll > 0) {
    const double all = double(st.shadowCellsAll);
    v->counters["cells_built"] = st.shadowCellsBuilt;
    v->counters["fraction_built"] = double(st.shadowCellsBuilt) / all;
    v->counters["readable_share"] = double(st.shadowCellsReadable) / all;
    if (plan.shadowVolumeBuild == ShadowVolumeBuild::Sweep)
      v->counters["segments_without_samples"] = st.shadowBuilt ? st.sweepSegmentsWithoutSamples : 0;
  }
  if (PlanStage* f = plan.stage("feeler_empty_space"); f && f->runs)
    f->counters = {{"positions_skipped_in_build", st.shadowBuilt ? st.feelerSkippedInBuild : 0},
                   {"positions_skipped_in_frame", st.feelerSkippedInFrame}};
  if (PlanStage* f = plan.stage("threshold_empty_space"); f && f->runs)
    f->counters = {{"positions_skipped_in_build", st.shadowBuilt ? st.feelerSkippedInBuild : 0},
                   {"positions_skipped_in_frame", st.feelerSkippedInFrame},
                   {"texels_without_samples", st.shadowBuilt ? st.texelsWithoutSamples : 0}};
  if (PlanStage* m = plan.stage("primary_march")) {
    m->measuredMs = st.renderMs;
    m->counters = {{"rays", st.rays},
                   {"samples_evaluated", st.samplesEvaluated},
                   {"samples_skipped", st.samplesSkipped},
                   {"samples_shaded", st.samplesShaded},
                   {"mesh_hits", st.meshHits}};
    // Each shaded sample and each mesh hit calls the technique's lookup once (marchStep,
    // shadeMesh); the continuous march counts no shaded samples.
    // The exact modes' light paths, by the kind the technique's exact form integrates.
    if (plan.mode != ShadowMode::Discrete) {
      m->counters["exact_transmittance_paths"] = st.exactTransmittancePaths;
      m->counters["exact_opaque_paths"] = st.exactOpaquePaths;
    }
    if (plan.mode != ShadowMode::Exact)
      m->counters["shadow_lookups"] =
          plan.technique == Technique::None ? 0 : st.samplesShaded + st.meshHits;
  }
}

}  // namespace vs
