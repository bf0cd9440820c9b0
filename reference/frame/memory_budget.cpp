#include "frame/memory_budget.h"

#include <fmt/format.h>

#include <cmath>

#include "frame/frame_channels.h"
#include "techniques/technique_table.h"

namespace vs {
namespace {

// Bytes per element of the buffers estimated below.
constexpr uint64_t kFloat = 4;
constexpr uint64_t kWriteCopies = 2;  // the frame and an encoded copy while writing
constexpr uint64_t kSkipBlockVoxels = 8 * 8 * 8;
// Per block of the empty-space grid: its flag, the flag as a 32-bit word (the SIMD march's
// gather) and its float value range (EmptySpaceGrid::ranges).
constexpr uint64_t kSkipBytesPerBlock = 1 + 4 + 2 * 4;
// The GPU path: three RGBA32F frame targets, one readback row set, the mesh camera target;
// the deep shadow map's four RGBA32F array layers (kMaxGpuDeepLayers / 2) and its R32F count.
constexpr uint64_t kGpuFrameBytesPerPixel = 3 * 16 + 16 + 4;
constexpr uint64_t kGpuDeepBytesPerTexel = 4 * 16 + 4;

}  // namespace

// Vertices a deep shadow map texel holds (deep_shadow_compression.h): `layers`, two slices a
// layer for opacity slices, and for the uncompressed map at most the samples of a ray across the
// box's diagonal (in smallest-spacing voxels, the spacing unknown before loading: 1 assumed when
// the scene gives none).
namespace {
uint64_t deepShadowVerticesBound(const Scene& s, ivec3 dims) {
  const std::string& c = s.technique.compression;
  if (c == "opacity-slices") return 2 * uint64_t(s.technique.layers);
  if (c != "uncompressed") return uint64_t(s.technique.layers);
  const glm::dvec3 spacing = s.volume.spacing ? *s.volume.spacing : glm::dvec3(1.0);
  const double minSpacing = std::min({spacing.x, spacing.y, spacing.z});
  const double diagonal = glm::length(glm::dvec3(dims) * spacing) / minSpacing;
  return uint64_t(std::ceil(diagonal / s.technique.feelerStepVoxels)) + 1;
}
}  // namespace

MemoryNeeds sceneMemoryNeeds(const Scene& s, ivec3 dims, bool exact, bool gpu) {
  MemoryNeeds n;
  n.volumeDims = n.storedDims = dims;
  n.gpu = gpu;
  // The scene was validated: its technique has a row.
  const TechniqueInfo& info = *findTechnique(s.technique.name);
  if (exact || info.lookup == ShadowLookup::One) return n;
  n.meshDepthMap = !s.meshes.empty();
  n.shadowMap = info.map == MapData::ShadowMap;
  n.deepShadowMap = info.map == MapData::DeepShadowMap;
  n.shadowVolume = info.cached;
  n.sweep = s.technique.build == "sweep" && info.map == MapData::None;
  return n;
}

std::vector<MemoryItem> estimateRenderMemory(const Scene& s, ivec3 dims, bool exact, bool gpu) {
  return estimateRenderMemory(s, sceneMemoryNeeds(s, dims, exact, gpu));
}

std::vector<MemoryItem> estimateRenderMemory(const Scene& s, const MemoryNeeds& needs) {
  std::vector<MemoryItem> items;
  const ivec3 dims = needs.volumeDims, stored = needs.storedDims;
  const bool gpu = needs.gpu;
  const uint64_t vox = voxelCount(dims);
  const uint64_t pixels = uint64_t(s.render.width) * uint64_t(s.render.height);
  const std::string size = fmt::format("{}x{}", s.render.width, s.render.height);
  items.push_back({"volume",
                   stored == dims
                       ? fmt::format("volume of {}x{}x{} voxels", dims.x, dims.y, dims.z)
                       : fmt::format("volume of {}x{}x{} voxels cropped from {}x{}x{}", stored.x,
                                     stored.y, stored.z, dims.x, dims.y, dims.z),
                   voxelCount(stored) * kFloat});
  items.push_back({"render.width",
                   fmt::format("frame of {} pixels, {} channels", size, kFrameChannelCount),
                   pixels * kFrameChannelCount * kFloat * kWriteCopies});
  items.push_back({"transfer_function.table_size", "transfer table",
                   uint64_t(s.transfer.tableSize) * kTableEntryBytes});
  if (s.transfer.preintegrated)
    items.push_back({"transfer_function.preintegrated", "pre-integrated table",
                     uint64_t(s.transfer.tableSize) * uint64_t(s.transfer.tableSize) *
                         kTableEntryBytes * (gpu ? 2 : 1)});
  if (s.render.emptySpaceSkipping)
    items.push_back(
        {"volume", "empty-space grid", (vox / kSkipBlockVoxels + 1) * kSkipBytesPerBlock});
  if (gpu) {
    items.push_back({"volume", "GPU volume texture", vox * kFloat});
    // A cropped volume goes up whole (gpu_renderer.cpp): the uncropped copy while uploading.
    if (stored != dims) items.push_back({"volume", "uncropped upload copy", vox * kFloat});
    items.push_back({"render.width", "GPU frame targets of " + size + " pixels",
                     pixels * kGpuFrameBytesPerPixel});
  }
  const uint64_t res = uint64_t(s.technique.mapResolution);
  const uint64_t texels = res * res;
  const uint64_t copies = gpu ? 2 : 1;  // the GPU's texture beside the CPU's map
  if (needs.meshDepthMap)
    items.push_back({"technique.resolution", fmt::format("mesh depth map of {}^2 texels", res),
                     texels * kFloat * copies});
  if (needs.shadowMap)
    items.push_back({"technique.resolution", fmt::format("shadow map of {}^2 texels", res),
                     texels * kFloat * copies});
  if (needs.deepShadowMap) {
    const uint64_t layers = deepShadowVerticesBound(s, dims);
    items.push_back(
        {s.technique.compression == "uncompressed" ? "technique.compression" : "technique.layers",
         fmt::format("deep shadow map of {}^2 texels (technique.resolution) x {} vertices ({})",
                     res, layers, s.technique.compression),
         texels * (layers * kDeepVertexBytes + kDeepCountBytes) +
             (gpu ? texels * kGpuDeepBytesPerTexel : 0)});
  }
  if (needs.shadowVolume) {
    const ivec3 r = s.technique.shadowVolumeResolution ? *s.technique.shadowVolumeResolution : dims;
    // The light sweep keeps its swept field beside the gathered volume.
    const uint64_t sweep = needs.sweep ? 2 : 1;
    items.push_back({"technique.shadow_volume_resolution",
                     fmt::format("shadow volume of {}x{}x{} cells", r.x, r.y, r.z),
                     voxelCount(r) * kFloat * copies * sweep});
  }
  return items;
}

}  // namespace vs
