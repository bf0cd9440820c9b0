#include "base/memory_limit.h"

#include <fmt/format.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <cmath>
#include <fstream>

#include "base/error.h"

namespace vs {
namespace {

std::atomic<uint64_t> gLimit{0};  // 0: not set, use the default

// Loading a volume: the file's bytes (at most a float each), the decoded and the windowed
// floats.
constexpr uint64_t kVolumeLoadBytesPerVoxel = 4 + 4 + 4;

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
        voxelCount(dims) * kVolumeLoadBytesPerVoxel}},
      file);
}

}  // namespace vs
