// @brief The process's memory limit and the up-front check against it: a large allocation is
// estimated before it is made, and one over the limit is refused with an InputError naming the
// key that sizes the largest buffer, rather than ending in std::bad_alloc (or swapping for
// minutes).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "kernels/real.h"

namespace vs {

// The voxels of a grid of `dims`, in 64 bits.
inline uint64_t voxelCount(ivec3 dims) {
  return uint64_t(dims.x) * uint64_t(dims.y) * uint64_t(dims.z);
}

// Physical memory from the OS (sysconf), or the container's cgroup memory limit when lower;
// 0 when neither can be read.
uint64_t physicalMemoryBytes();
// Half the physical memory (the rest is left to the OS, other processes and the allocator's
// slack), or kFallbackMemoryBudget when the OS does not say.
uint64_t defaultMemoryBudget();
constexpr uint64_t kFallbackMemoryBudget = uint64_t(4) << 30;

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

// Throws InputError(file, key of the largest item) when the items' sum exceeds `limit`.
void checkMemory(const std::vector<MemoryItem>& items, const std::string& file,
                 uint64_t limit = memoryLimitBytes());
// The volume while it loads: its file's bytes, the decoded floats and the windowed floats are
// alive together at the peak. Throws InputError(file, field) over the budget.
void checkVolumeMemory(ivec3 dims, const std::string& file, const std::string& field);

}  // namespace vs
