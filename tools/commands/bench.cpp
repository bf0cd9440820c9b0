// `volshadow bench`: times frames of one scene (512x512, step 0.5 voxel unless --set changes
// them) after a warm-up; prints the median and minimum ms per frame and the throughput.
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli/bench_scene.h"
#include "cli/scene_options.h"
#include "commands/commands.h"
#include "frame/renderer.h"

namespace vs::cli {
namespace {

using nlohmann::json;

constexpr int kMaxFrames = 10000;

struct BenchArgs {
  SceneOptions options;
  int frames = 5;
};

// The timed frames' ms, sorted, and the last frame's statistics.
struct BenchTimes {
  std::vector<double> ms;
  RenderStats stats;
};

BenchTimes timeFrames(const PreparedScene& p, const BenchArgs& args) {
  RenderOptions opt;
  opt.threads = args.options.threads;
  BenchTimes t;
  Image image;
  renderFrameInto(p, opt, image, t.stats);  // warm-up: page in the volume, spin up the workers
  for (int f = 0; f < args.frames; ++f) {
    renderFrameInto(p, opt, image, t.stats);
    t.ms.push_back(t.stats.renderMs);
  }
  std::sort(t.ms.begin(), t.ms.end());
  return t;
}

int runBench(const BenchArgs& args) {
  args.options.applyMemoryLimit();
  const std::string& scene = args.options.scene;
  const PreparedScene p =
      prepareScene(loadScene(scene, parseOverrides(benchSets(args.options.sets))));
  const BenchTimes t = timeFrames(p, args);
  const RenderStats& st = t.stats;
  const double median = t.ms[t.ms.size() / 2];
  const double sps = double(st.samplesEvaluated) / (median * 1e-3);
  const double pps = double(st.samplesEvaluated + st.samplesSkipped) / (median * 1e-3);
  const auto& render = p.scene.render;
  if (args.options.asJson) {
    std::cout << json({{"command", "bench"},
                       {"scene", scene},
                       {"width", render.width},
                       {"height", render.height},
                       {"step", render.stepVoxels},
                       {"frames", args.frames},
                       {"ms_per_frame_median", median},
                       {"ms_per_frame_min", t.ms.front()},
                       {"samples_per_frame", st.samplesEvaluated},
                       {"samples_skipped_per_frame", st.samplesSkipped},
                       {"samples_per_second", sps},
                       {"sample_positions_per_second", pps},
                       {"threads", st.threads}})
                     .dump(2)
              << "\n";
    return 0;
  }
  std::printf("%s %dx%d step %.2g voxel, %d frames, %d threads\n", scene.c_str(), render.width,
              render.height, render.stepVoxels, args.frames, st.threads);
  std::printf("  ms/frame: median %.1f, min %.1f\n", median, t.ms.front());
  std::printf("  samples/frame: %llu evaluated, %llu skipped as empty\n",
              (unsigned long long)st.samplesEvaluated, (unsigned long long)st.samplesSkipped);
  std::printf(
      "  throughput: %.1f M sample positions/s (fetched or skipped as empty), "
      "%.1f M fetched samples/s\n",
      pps * 1e-6, sps * 1e-6);
  return 0;
}

}  // namespace

Command addBenchCommand(CLI::App& parent) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* app = parent.add_subcommand("bench", "time frames: 512x512, step 0.5 voxel by default");
  args->options.addScene(*app, kBenchScene);
  args->options.addSets(*app);
  args->options.addThreads(*app);
  app->add_option("--frames", args->frames, "timed frames")
      ->check(CLI::Range(1, kMaxFrames))
      ->capture_default_str();
  args->options.addJson(*app, "print the result as JSON");
  args->options.addMemoryLimit(*app);
  return {app, [args] { return runBench(*args); }, [args] { return args->options.scene; }};
}

}  // namespace vs::cli
