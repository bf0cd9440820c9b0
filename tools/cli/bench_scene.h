// @brief What the bench commands (bench, bench-techniques, bench-gpu) time by default: the
// engine scene at 512x512 pixels, a step of 0.5 voxel; --set changes any of it.
#pragma once

#include <string>
#include <vector>

namespace vs::cli {

inline constexpr const char* kBenchScene = "builtin:engine";

// The bench frame's overrides ("key=value"), then `sets` (so they win).
std::vector<std::string> benchSets(const std::vector<std::string>& sets);

}  // namespace vs::cli
