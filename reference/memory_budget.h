// @brief The up-front memory check: the bytes of every large buffer a render will allocate are
// estimated from the scene before any of them is allocated, and a render whose total exceeds
// the budget is refused with an InputError naming the key that sizes the largest buffer,
// rather than ending in std::bad_alloc (or swapping for minutes).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "real.h"
#include "scene.h"

namespace vs {

// Physical memory from the OS (sysconf), or the container's cgroup memory limit when lower;
// 0 when neither can be read.
uint64_t physicalMemoryBytes();
// Half the physical memory (the rest is left to the OS, other processes and the allocator's
// slack), or kFallbackMemoryBudget when the OS does not say.
uint64_t defaultMemoryBudget();
constexpr uint64_t kFallbackMemoryBudget = uint64_t(4) << 30;

// Buffer sizes the estimates count (memory_budget.cpp, and render_plan.cpp's stages).
constexpr uint64_t kTableEntryBytes = 16;  // RGBA float
constexpr uint64_t kDeepVertexBytes = 8;   // (distance, alpha) floats
// Per texel: the uint16 vertex count and its 32-bit word (the SIMD march's gather).
constexpr uint64_t kDeepCountBytes = 2 + 4;

// The process-wide budget every check uses: defaultMemoryBudget() until set (--memory-limit).
uint64_t memoryLimitBytes();
void setMemoryLimitBytes(uint64_t bytes);

// "2G", "512M", "64K", "1.5G", "3T" or a plain byte count; K, M, G, T are powers of 1024 and may
// be followed by "B" or "iB" ("2GiB"). Zero, negative and malformed sizes are InputErrors
// naming `file` and `field`.
uint64_t parseMemorySize(const std::string& text, const std::string& file,
                         const std::string& field);
// "8.00 GiB", "512 MiB", "10 B".
std::string formatBytes(uint64_t bytes);

struct MemoryItem {
  std::string key;   // the scene key (or flag) that sizes it: "technique.layers"
  std::string what;  // "deep shadow map of 512^2 texels x 4096 layers"
  uint64_t bytes = 0;
};

// What a render keeps resident: the render plan's decisions (render_plan.h, memoryNeedsOf),
// or everything the scene names (sceneMemoryNeeds).
struct MemoryNeeds {
  ivec3 volumeDims{0};  // the whole grid (the GPU's volume texture, the deep map's bound)
  ivec3 storedDims{0};  // the volume as stored: a crop's window (reference/volume_crop.h)
  bool meshDepthMap = false, shadowMap = false, deepShadowMap = false, shadowVolume = false;
  bool sweep = false;  // the shadow volume's light sweep keeps its swept field too
  bool gpu = false;
};
// Every buffer the scene names over an uncropped volume of `volumeDims`, the technique's data
// unless `exact` (exact mode builds none).
MemoryNeeds sceneMemoryNeeds(const Scene& scene, ivec3 volumeDims, bool exact, bool gpu = false);

// The large buffers of rendering `scene` with `needs`: the volume as stored, the frame and its
// writing, the transfer table, the empty-space grid, and the technique's data `needs` keeps.
// `gpu` adds the GPU path's textures and targets (llvmpipe keeps them in host memory; a GPU's
// driver mirrors much of them there). Each item is its buffers' exact size; allocator slack
// and small per-thread state are left out.
std::vector<MemoryItem> estimateRenderMemory(const Scene& scene, const MemoryNeeds& needs);
// estimateRenderMemory(scene, sceneMemoryNeeds(scene, volumeDims, exact, gpu)).
std::vector<MemoryItem> estimateRenderMemory(const Scene& scene, ivec3 volumeDims, bool exact,
                                             bool gpu = false);
// Throws InputError(file, key of the largest item) when the items' sum exceeds `limit`.
void checkMemory(const std::vector<MemoryItem>& items, const std::string& file,
                 uint64_t limit = memoryLimitBytes());
// The volume while it loads: its file's bytes, the decoded floats and the windowed floats are
// alive together at the peak. Throws InputError(file, field) over the budget.
void checkVolumeMemory(ivec3 dims, const std::string& file, const std::string& field);

}  // namespace vs
