// The GPU subcommands of volshadow: parity, bench-gpu, shaders.
//
// `parity` exit codes: 0 within tolerance, 1 images differ, 2 GPU path failed, 3 reference
// failed, 4 bad input (scene, flags).
#pragma once

#include <string>
#include <vector>

struct GpuCommandFlags {
  std::string technique = "all";
  std::string outDir = ".build/parity";
  std::string gl = "osmesa";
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
