#include "memory_budget.h"

#include <fmt/format.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <cmath>
#include <fstream>

#include "error.h"
#include "technique_table.h"

namespace vs {
namespace {

std::atomic<uint64_t> gLimit{0};  // 0: not set, use the default

// Bytes per element of the buffers estimated below.
constexpr uint64_t kFloat = 4;
constexpr uint64_t kFrameChannels = 11;  // frameChannels()
constexpr uint64_t kWriteCopies = 2;     // the frame and an encoded copy while writing
constexpr uint64_t kSkipBlockVoxels = 8 * 8 * 8;
// Per block of the empty-space grid: its flag, the flag as a 32-bit word (the SIMD march's
// gather) and its float value range (EmptySpaceGrid::ranges).
constexpr uint64_t kSkipBytesPerBlock = 1 + 4 + 2 * 4;
// The GPU path: three RGBA32F frame targets, one readback row set, the mesh camera target;
// the deep shadow map's four RGBA32F array layers (kMaxGpuDeepLayers / 2) and its R32F count.
constexpr uint64_t kGpuFrameBytesPerPixel = 3 * 16 + 16 + 4;
constexpr uint64_t kGpuDeepBytesPerTexel = 4 * 16 + 4;
// Loading a volume: the file's bytes (at most a float each), the decoded and the windowed
// floats.
constexpr uint64_t kVolumeLoadBytesPerVoxel = 4 + 4 + 4;

uint64_t voxels(ivec3 d) { return uint64_t(d.x) * uint64_t(d.y) * uint64_t(d.z); }

uint64_t sumOf(const std::vector<MemoryItem>& items) {
  uint64_t total = 0;
  for (const auto& i : items) total += i.bytes;
  return total;
}

std::string limitSource() {
  return gLimit.load() == 0 ? "half the physical memory; --memory-limit changes it"
                            : "set by --memory-limit";
}

}  // namespace

// A container's memory limit (cgroup v2, else v1); 0 when there is none or it cannot be read
// ("max", or v1's near-2^63 "unlimited").
uint64_t cgroupLimitBytes() {
  for (const char* path :
       {"/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"}) {
    std::ifstream in(path);
    uint64_t v = 0;
    if (in >> v) return v;
  }
  return 0;
}

uint64_t physicalMemoryBytes() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
  const uint64_t phys = pages > 0 && page > 0 ? uint64_t(pages) * uint64_t(page) : 0;
  const uint64_t cgroup = cgroupLimitBytes();
  return cgroup > 0 && (phys == 0 || cgroup < phys) ? cgroup : phys;
}

uint64_t defaultMemoryBudget() {
  const uint64_t phys = physicalMemoryBytes();
  return phys > 0 ? phys / 2 : kFallbackMemoryBudget;
}

uint64_t memoryLimitBytes() {
  const uint64_t l = gLimit.load();
  return l > 0 ? l : defaultMemoryBudget();
}

void setMemoryLimitBytes(uint64_t bytes) { gLimit.store(bytes); }

uint64_t parseMemorySize(const std::string& text, const std::string& file,
                         const std::string& field) {
  const auto bad = [&](const std::string& why) {
    return InputError(file, field,
                      "'" + text + "' " + why + " (a size such as 2G, 512M, 64K or bytes)");
  };
  size_t end = 0;
  double value = 0;
  try {
    value = std::stod(text, &end);
  } catch (const std::exception&) {
    throw bad("is not a size");
  }
  std::string unit = text.substr(end);
  for (auto& c : unit) c = char(std::toupper(static_cast<unsigned char>(c)));
  if (unit.size() >= 2 && unit.substr(unit.size() - 2) == "IB")
    unit.resize(unit.size() - 2);
  else if (unit.size() >= 2 && unit.back() == 'B')
    unit.pop_back();
  static const std::string kUnits = "KMGT";
  double scale = 1;
  if (unit.size() == 1 && kUnits.find(unit[0]) != std::string::npos) {
    scale = std::pow(1024.0, double(kUnits.find(unit[0]) + 1));
  } else if (!unit.empty() && unit != "B") {
    throw bad("has an unknown unit");
  }
  const double bytes = value * scale;
  // 2^63: any real budget is far below, and the product stays exact enough in a uint64_t.
  constexpr double kMaxBytes = 9.2e18;
  if (!std::isfinite(bytes) || bytes < 1 || bytes > kMaxBytes) throw bad("is out of range");
  return uint64_t(bytes);
}

std::string formatBytes(uint64_t bytes) {
  static const char* kNames[] = {"B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"};
  double v = double(bytes);
  int u = 0;
  while (v >= 1024.0 && u < 6) {
    v /= 1024.0;
    ++u;
  }
  return u == 0 ? fmt::format("{} B", bytes) : fmt::format("{:.2f} {}", v, kNames[u]);
}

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
  const uint64_t vox = voxels(dims);
  const uint64_t pixels = uint64_t(s.render.width) * uint64_t(s.render.height);
  const std::string size = fmt::format("{}x{}", s.render.width, s.render.height);
  items.push_back({"volume",
                   stored == dims
                       ? fmt::format("volume of {}x{}x{} voxels", dims.x, dims.y, dims.z)
                       : fmt::format("volume of {}x{}x{} voxels cropped from {}x{}x{}", stored.x,
                                     stored.y, stored.z, dims.x, dims.y, dims.z),
                   voxels(stored) * kFloat});
  items.push_back({"render.width", "frame of " + size + " pixels, 11 channels",
                   pixels * kFrameChannels * kFloat * kWriteCopies});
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
                     voxels(r) * kFloat * copies * sweep});
  }
  return items;
}

void checkMemory(const std::vector<MemoryItem>& items, const std::string& file, uint64_t limit) {
  const uint64_t total = sumOf(items);
  if (total <= limit || items.empty()) return;
  const MemoryItem* largest = &items.front();
  for (const auto& i : items)
    if (i.bytes > largest->bytes) largest = &i;
  throw InputError(file, largest->key,
                   fmt::format("the render needs an estimated {} ({} for the {}), over the memory "
                               "limit of {} ({})",
                               formatBytes(total), formatBytes(largest->bytes), largest->what,
                               formatBytes(limit), limitSource()));
}

void checkVolumeMemory(ivec3 dims, const std::string& file, const std::string& field) {
  checkMemory(
      {{field, fmt::format("volume of {}x{}x{} voxels while loading", dims.x, dims.y, dims.z),
        voxels(dims) * kVolumeLoadBytesPerVoxel}},
      file);
}

}  // namespace vs
