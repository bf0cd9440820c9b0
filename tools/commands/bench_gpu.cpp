// `volshadow bench-gpu`: per technique, the GPU's and the CPU's ms per frame of an orbit, shadow
// data rebuilt every frame (RC), and their ratio.
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "base/clock.h"
#include "cli/bench_scene.h"
#include "cli/orbit.h"
#include "cli/scene_options.h"
#include "cli/technique_selection.h"
#include "commands/commands.h"
#include "frame/renderer.h"
#include "gpu_renderer.h"

namespace vs::cli {
namespace {

using nlohmann::json;

constexpr int kMaxFrames = 10000;

struct BenchGpuArgs {
  SceneOptions options;
  std::string technique = "all";
  std::string gl = "osmesa";
  int frames = 3;
};

// A warm-up frame (compiles programs, uploads textures, spins up the workers), then the timed
// orbit; the mean ms per frame.
template <class Frame>
double msPerFrame(int frames, Frame&& frame) {
  frame(0.0);
  double total = 0;
  for (int f = 0; f < frames; ++f) {
    auto t0 = Clock::now();
    frame(orbitAzimuthDeg(f, frames));
    total += msSince(t0);
  }
  return total / frames;
}

json benchTechnique(const BenchGpuArgs& args, const std::vector<std::string>& sets,
                    const std::string& t, gpu::GpuRenderer& gpu) {
  const PreparedScene p = prepareScene(loadScene(args.options.scene, overridesFor(sets, t)));
  Image image;
  const double gpuMs = msPerFrame(args.frames, [&](double az) {
    gpu::GpuFrameStats st;
    gpu.renderFrame(p, az, image, st);
  });
  const double cpuMs = msPerFrame(args.frames, [&](double az) {
    RenderOptions opt;
    opt.threads = args.options.threads;
    opt.azimuthOffsetDeg = az;
    RenderStats st;
    renderFrameInto(p, opt, image, st);
  });
  return {{"technique", t},
          {"gpu_ms_per_frame", gpuMs},
          {"cpu_ms_per_frame", cpuMs},
          {"gpu_over_cpu", gpuMs / cpuMs}};
}

int runBenchGpu(const BenchGpuArgs& args) {
  args.options.applyMemoryLimit();
  const std::vector<std::string> sets = benchSets(args.options.sets);
  gpu::GpuOptions go;
  go.backend = gpu::parseGlBackend(args.gl);
  gpu::GpuRenderer gpu(go);
  const std::string& scene = args.options.scene;
  const bool asJson = args.options.asJson;
  json rows = json::array();
  if (!asJson) {
    std::printf("%s, %d frames per row, shadow data rebuilt every frame (RC); GPU: %s\n",
                scene.c_str(), args.frames, gpu.description().c_str());
    std::printf("%-24s %14s %14s %10s\n", "technique", "GPU ms/frame", "CPU ms/frame", "GPU/CPU");
  }
  for (const std::string& t : techniquesOf(args.technique)) {
    const json row = benchTechnique(args, sets, t, gpu);
    rows.push_back(row);
    if (asJson) continue;
    std::printf("%-24s %14.1f %14.1f %10.2f\n", t.c_str(), row["gpu_ms_per_frame"].get<double>(),
                row["cpu_ms_per_frame"].get<double>(), row["gpu_over_cpu"].get<double>());
    std::fflush(stdout);
  }
  if (asJson)
    std::cout << json({{"command", "bench-gpu"},
                       {"scene", scene},
                       {"gpu", gpu.description()},
                       {"frames", args.frames},
                       {"rows", rows}})
                     .dump(2)
              << "\n";
  return 0;
}

}  // namespace

Command addBenchGpuCommand(CLI::App& parent) {
  auto args = std::make_shared<BenchGpuArgs>();
  CLI::App* app = parent.add_subcommand(
      "bench-gpu", "per technique: GPU and CPU ms/frame, shadow data rebuilt every frame");
  args->options.addScene(*app, kBenchScene);
  args->options.addSets(*app);
  app->add_option("--technique", args->technique, "technique name or all")->capture_default_str();
  app->add_option("--frames", args->frames, "timed frames per technique and backend")
      ->check(CLI::Range(1, kMaxFrames))
      ->capture_default_str();
  app->add_option("--gl", args->gl, "GL context: osmesa or egl")
      ->check(CLI::IsMember({"osmesa", "egl"}))
      ->capture_default_str();
  args->options.addThreads(*app, "CPU worker threads (0: all)");
  args->options.addJson(*app, "print the table as JSON");
  args->options.addMemoryLimit(*app);
  return {app, [args] { return runBenchGpu(*args); }, [args] { return args->options.scene; }};
}

}  // namespace vs::cli
