#include "frame/prepared_scene.h"

#include "base/clock.h"
#include "mesh/mesh_scene.h"
#include "scene/builtin_scenes.h"
#include "techniques/technique_table.h"

namespace vs {
namespace {

// The parsed model name (scene.cpp admits only these three).
ShadingModel shadingModelOf(const ShadingDesc& d) {
  if (d.model == "emission-absorption") return ShadingModel::EmissionAbsorption;
  if (d.model == "single-scattering") return ShadingModel::SingleScattering;
  return ShadingModel::Phong;
}

// Why the volume is not cropped to the cells its transfer function can see; empty: it may be.
std::string whyNoTransferCrop(const Scene& scene, CropTo cropTo) {
  if (cropTo == CropTo::Content)
    return "the prepared volume serves other techniques and settings (a sweep or contact "
           "sheet): only the content is cropped";
  if (scene.transfer.preintegrated)
    return "pre-integrated segments read the intensity at both ends whatever its alpha: voxels "
           "of alpha 0 are kept";
  return "";
}

}  // namespace

PreparedScene prepareScene(const Scene& scene, CropTo cropTo) {
  auto t0 = Clock::now();
  VolumeSource src = scene.volume.source;
  src.cropToContent = scene.render.leaveOut;
  RawGrid grid = src.builtin.empty() ? loadRawGrid(src) : generateBuiltinVolume(src.builtin);
  double loadMs = msSince(t0);
  PreparedScene p = prepareScene(scene, std::move(grid), cropTo);
  p.loadMs = loadMs;
  return p;
}

std::optional<double> tauTestedBy(const Scene& scene) {
  if (!techniqueTakes(scene.technique.name, "tau")) return std::nullopt;
  return scene.technique.tau;
}

PreparedScene prepareScene(const Scene& scene, RawGrid grid, CropTo cropTo) {
  PreparedScene p;
  p.scene = scene;
  auto t1 = Clock::now();
  if (scene.volume.spacing) grid.spacing = *scene.volume.spacing;
  p.window = scene.volume.window ? *scene.volume.window : defaultWindow(grid);
  p.table.entries = scene.transfer.buildTable();
  if (scene.render.leaveOut) {
    p.volume = cropToContent(grid, p.window, p.crop);
    p.crop.transferReason = whyNoTransferCrop(scene, cropTo);
    if (p.crop.transferReason.empty())
      p.volume = cropToSeen(p.volume, IntensityWindow(p.window)(grid.outside),
                            SeenRule{&p.table, tauTestedBy(scene)}, p.crop);
  } else {
    p.volume = applyWindow(grid, p.window);
    p.crop.reason = "render.leave_out is false";
    p.crop.fullDims = grid.dims;
    p.crop.window = {ivec3(0), grid.dims};
    p.crop.fullBytes = p.crop.storedBytes = p.volume.storedVoxelCount() * sizeof(float);
    p.crop.contentWindow = p.crop.window;
    p.crop.contentBytes = p.crop.storedBytes;
    p.crop.transferReason = "render.leave_out is false";
  }
  if (scene.transfer.preintegrated)
    p.preint = buildPreintegratedTable(p.table.entries,
                                       scene.render.stepVoxels / scene.render.referenceStepVoxels);
  if (scene.render.emptySpaceSkipping) p.skip = buildEmptySpaceGrid(p.volume, p.table);
  p.buildMs = msSince(t1);
  if (!scene.meshes.empty()) {
    auto t2 = Clock::now();
    p.meshes = std::make_shared<MeshScene>(loadMeshes(scene.meshes, scene.sourceName));
    p.meshBuildMs = msSince(t2);
  }
  return p;
}

void refreshPreintegratedTable(PreparedScene& p) {
  const double ratio = p.scene.render.stepVoxels / p.scene.render.referenceStepVoxels;
  if (!p.scene.transfer.preintegrated) {
    p.preint = PreintegratedTable{};
    return;
  }
  if (p.preint.valid() && p.preint.stepRatio == ratio) return;
  p.preint = buildPreintegratedTable(p.table.entries, ratio);
}

RaycastSetup makeRaycastSetup(const PreparedScene& p) {
  const Scene& sc = p.scene;
  const Volume& v = p.volume;
  RaycastSetup s;
  // A volume cropped to what one scene can see (cropToSeen) serves only scenes that see as little.
  const std::string mismatch =
      transferCropMismatch(p.crop, p.table.entries, sc.transfer.preintegrated, tauTestedBy(sc));
  if (!mismatch.empty())
    throw std::logic_error("volume cropped to the cells another scene sees (" + mismatch +
                           "): prepare it with CropTo::Content");
  s.volume = makeVolumeTexture(v.intensity.data(), v.dims, v.windowLo, v.windowDims);
  s.transfer.texels = p.table.entries.data();
  s.transfer.size = p.table.size();
  if (p.preint.valid()) {
    // The table is built for one segment length (prepareScene): a scene whose step changed
    // since must be prepared again.
    if (p.preint.stepRatio != sc.render.stepVoxels / sc.render.referenceStepVoxels)
      throw std::logic_error("pre-integrated table built for another render.step");
    s.preint.texels = p.preint.entries.data();
    s.preint.size = p.preint.size;
  }
  s.boxMinWorld = vec3(v.boxMinWorld());
  s.boxMaxWorld = vec3(v.boxMaxWorld());
  s.invExtentWorld = Real(1) / (s.boxMaxWorld - s.boxMinWorld);
  s.dimsReal = vec3(v.dims);
  s.spacingWorld = vec3(v.spacing);
  s.stepWorld = Real(sc.render.stepVoxels * v.minSpacing());
  s.stepRatio = Real(sc.render.stepVoxels / sc.render.referenceStepVoxels);
  s.terminationOpacity = Real(sc.render.terminationOpacity);
  s.phong = {Real(sc.shading.ambient),   Real(sc.shading.diffuse), Real(sc.shading.specular),
             Real(sc.shading.shininess), sc.shading.enabled,       shadingModelOf(sc.shading),
             Real(sc.shading.anisotropy)};
  s.light.directional = sc.light.type == "directional";
  s.light.toLightWorld = vec3(glm::normalize(sc.light.direction));
  s.light.positionWorld = vec3(sc.light.position);
  s.light.radiance = vec3(sc.light.color * sc.light.intensity);
  glm::dvec4 bg = sc.render.background;
  s.background = vec4(bg.r * bg.a, bg.g * bg.a, bg.b * bg.a, bg.a);
  s.skip = p.skip.valid() ? &p.skip : nullptr;
  return s;
}

}  // namespace vs
