// @brief The up-front memory estimate of a render: the bytes of every large buffer it will
// allocate, from the scene before any of them is allocated, for checkMemory
// (base/memory_limit.h) to refuse a render over the budget with the key that sizes the largest.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "base/memory_limit.h"
#include "kernels/real.h"
#include "scene/scene.h"

namespace vs {

// Buffer sizes the estimates count (memory_budget.cpp, and render_plan.cpp's stages).
constexpr uint64_t kTableEntryBytes = 16;  // RGBA float
constexpr uint64_t kDeepVertexBytes = 8;   // (distance, alpha) floats
// Per texel: the uint16 vertex count and its 32-bit word (the SIMD march's gather).
constexpr uint64_t kDeepCountBytes = 2 + 4;

// What a render keeps resident: the render plan's decisions (render_plan.h, memoryNeedsOf),
// or everything the scene names (sceneMemoryNeeds).
struct MemoryNeeds {
  ivec3 volumeDims{0};  // the whole grid (the GPU's volume texture, the deep map's bound)
  ivec3 storedDims{0};  // the volume as stored: a crop's window (reference/volume/volume_crop.h)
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

}  // namespace vs
