// @brief The render plan: one object, built from the prepared scene, the backend and the mode,
// that decides every stage of a frame (runs or left out, and why), with each stage's estimated
// memory and, after a render, its measured time and counters. The CPU renderer builds the
// technique's data the plan names and nothing else; the GPU renderer takes its technique
// parameters and passes from it. Data flows scene -> plan -> passes -> image.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "frame/memory_budget.h"
#include "frame/shadow_technique.h"
#include "techniques/shadow_volume_sweep.h"

namespace vs {

struct PreparedScene;
struct Scene;
struct RenderStats;

enum class Backend { Cpu, Gpu };
Backend parseBackend(const std::string& name);  // "cpu", "gpu"
const char* backendName(Backend backend);

// One stage of the frame.
struct PlanStage {
  std::string name;          // "volume", "transfer_table", "shadow_volume", "gpu_pass:raycast", ...
  bool runs = false;         // false: left out
  std::string reason;        // why it runs, or why it is left out
  uint64_t memoryBytes = 0;  // estimated, 0 when left out
  nlohmann::json detail = nlohmann::json::object();    // resolution, counts
  double measuredMs = -1;                              // after a render; -1: not measured
  nlohmann::json counters = nlohmann::json::object();  // after a render
};

struct RenderPlan {
  Backend backend = Backend::Cpu;
  ShadowMode mode = ShadowMode::Discrete;
  // The technique the frame executes: the scene's, or none when the shadow is left out.
  Technique technique = Technique::None;
  std::string techniqueName = "none";  // the scene's
  // The scene names a technique but nothing its factor scales is lit: no data, no lookups, and
  // every sample's S is 1 (the `shadow` channel holds 1, `layers` 0).
  bool shadowLeftOut = false;
  // The technique's data, each built only when true (mesh depth map: meshes cast into it).
  bool meshDepthMap = false, shadowMap = false, deepShadowMap = false, shadowVolume = false;
  // Transmittance feelers (rays, and rays-cached's cells) jump the empty-space grid's blocks.
  bool feelerSkip = false;
  // The light rays that test intensity against tau (opaque feelers, the maps' texel rays) jump
  // blocks where no sample reaches tau (the deep shadow map's, before its first hit: and of
  // alpha 0); a map texel whose ray meets no other block stores its answer without a sample.
  bool thresholdSkip = false;
  // The CPU's shadow volume computes only the cells a sample asking for S can fetch
  // (reference/techniques/shadow_volume_sparse.h): `shadowVolumeSegmentTexels` widens each sample's
  // texels by a pre-integrated segment's reach (0: post-classified), `shadowVolumeReachCells`
  // is the lookup's trilinear reach.
  bool sparseShadowVolume = false;
  int shadowVolumeSegmentTexels = 0;
  int shadowVolumeReachCells = 1;
  ivec3 mapResolution{0};           // of the maps (z = 1)
  ivec3 shadowVolumeResolution{0};  // of the shadow volume
  // How the ray techniques fill it (`technique.build`; deep-shadow-map-cached reads its map).
  ShadowVolumeBuild shadowVolumeBuild = ShadowVolumeBuild::Feelers;
  bool gradient = false;               // the primary march's samples need a gradient (shading)
  std::string shadingModel = "phong";  // shading.model; "off" with shading.enabled false
  // The CPU's primary march runs in SIMD lanes (reference/simd/simd_march.h), not the scalar path.
  bool simdMarch = false;
  // The CPU's light sweep runs its rows in SIMD lanes (reference/simd/simd_sweep.h); the reason it
  // does not where it is a sweep and does not.
  bool simdSweep = false;
  std::string sweepScalarReason;
  std::vector<PlanStage> stages;  // in execution order

  const PlanStage* stage(const std::string& name) const;  // null when absent
  PlanStage* stage(const std::string& name);
  uint64_t memoryBytes() const;  // over the stages that run
  nlohmann::json toJson() const;
};

// Why nothing the shadow factor scales is lit, or "" when something is: the one place this is
// decided (a shading model that lights more than Phong's diffuse and specular extends it here).
std::string whyShadowScalesNothing(const Scene& scene);

// Decides every stage. Throws InputError (naming the scene file) for an unknown technique.
RenderPlan makeRenderPlan(const PreparedScene& prepared, Backend backend, ShadowMode mode);

// The buffers the plan keeps, for the up-front memory check (memory_budget.h): the volume as
// stored, and only the technique data the plan builds.
MemoryNeeds memoryNeedsOf(const RenderPlan& plan, const PreparedScene& prepared);

// The CPU frame's measured times and counters into the stages that ran.
void recordMeasurements(RenderPlan& plan, const PreparedScene& prepared, const RenderStats& stats);

}  // namespace vs
