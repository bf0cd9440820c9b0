// The GPU subcommands of volshadow: parity, bench-gpu, shaders.
//
// Exit codes are the tool's one scheme (exit_codes.h): `parity` returns 0 within tolerance,
// 1 bad input (scene, flags), 4 GPU path failed, 5 images differ, 6 reference failed.
#pragma once

#include <string>
#include <vector>

struct GpuCommandFlags {
  std::string technique = "all";
  std::string outDir = ".build/parity";
  std::string gl = "osmesa";
  std::string shaderDir;  // parity: read shaders/*.glsl from here instead of the embedded copies
  int localize = 3;
  int frames = 3;
  bool asJson = false;
  bool compile = false;
};

int cmdParity(const std::string& scene, const std::vector<std::string>& sets,
              const GpuCommandFlags& flags);
int cmdBenchGpu(const std::string& scene, const std::vector<std::string>& sets, int threads,
                const GpuCommandFlags& flags);
int cmdShaders(const GpuCommandFlags& flags);
