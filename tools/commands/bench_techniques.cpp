// `volshadow bench-techniques`: the paper's Tables 1 and 2 on the CPU: per technique, ms per
// frame of an orbit with the light fixed, with shadow data recomputed every frame (RC) and
// reused (without RC), and the cache build time.
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli/bench_scene.h"
#include "cli/orbit.h"
#include "cli/scene_options.h"
#include "commands/commands.h"
#include "frame/renderer.h"

namespace vs::cli {
namespace {

using nlohmann::json;

constexpr int kMaxFrames = 10000;
constexpr size_t kTechniquePrefix = sizeof("technique.") - 1;

struct BenchTechniquesArgs {
  SceneOptions options;
  int frames = 5, rcFrames = 36;
};

// The overrides for `name`: a technique parameter only where the technique takes it.
std::vector<Override> overridesOf(const std::vector<Override>& base, const std::string& name) {
  std::vector<Override> overrides;
  for (const auto& o : base)
    if (!o.key.starts_with("technique.") || techniqueTakes(name, o.key.substr(kTechniquePrefix)))
      overrides.push_back(o);
  overrides.push_back({"technique.name", name});
  return overrides;
}

// The mean ms per frame of an orbit of `frames`; `buildMs` the largest shadow build.
double orbitMs(const PreparedScene& p, int threads, int frames, bool recompute, double& buildMs) {
  ShadowCache cache;
  RenderOptions opt;
  opt.threads = threads;
  opt.cache = &cache;
  opt.recomputeShadows = recompute;
  RenderStats st;
  Image image;
  double total = 0;
  buildMs = 0;
  for (int f = 0; f < frames; ++f) {
    opt.azimuthOffsetDeg = orbitAzimuthDeg(f, frames);
    renderFrameInto(p, opt, image, st);
    // Without RC the first frame's build is the one-off cost, reported on its own.
    total += st.renderMs + (recompute ? st.shadowBuildMs : 0.0);
    buildMs = std::max(buildMs, st.shadowBuildMs);
  }
  return total / frames;
}

json benchTechnique(const BenchTechniquesArgs& args, const std::vector<Override>& base,
                    const std::string& name) {
  const PreparedScene p = prepareScene(loadScene(args.options.scene, overridesOf(base, name)));
  double buildMs = 0, rcBuildMs = 0;
  const double without = orbitMs(p, args.options.threads, args.frames, false, buildMs);
  const double rc = orbitMs(p, args.options.threads, args.rcFrames, true, rcBuildMs);
  return {
      {"technique", name},         {"rc_ms_per_frame", rc}, {"without_rc_ms_per_frame", without},
      {"cache_build_ms", buildMs}, {"frames", args.frames}, {"rc_frames", args.rcFrames}};
}

int runBenchTechniques(const BenchTechniquesArgs& args) {
  args.options.applyMemoryLimit();
  const std::vector<Override> base = parseOverrides(benchSets(args.options.sets));
  const bool asJson = args.options.asJson;
  json rows = json::array();
  if (!asJson)
    std::printf("%-24s %14s %18s %16s\n", "technique", "RC ms/frame", "without RC ms/frame",
                "cache build ms");
  for (const auto& name : knownTechniques()) {
    const json row = benchTechnique(args, base, name);
    rows.push_back(row);
    if (asJson) continue;
    std::printf("%-24s %14.1f %18.1f %16.1f\n", name.c_str(), row["rc_ms_per_frame"].get<double>(),
                row["without_rc_ms_per_frame"].get<double>(), row["cache_build_ms"].get<double>());
    std::fflush(stdout);
  }
  if (asJson)
    std::cout << json({{"command", "bench-techniques"},
                       {"scene", args.options.scene},
                       {"rows", rows}})
                     .dump(2)
              << "\n";
  return 0;
}

}  // namespace

Command addBenchTechniquesCommand(CLI::App& parent) {
  auto args = std::make_shared<BenchTechniquesArgs>();
  CLI::App* app = parent.add_subcommand(
      "bench-techniques", "per technique: ms/frame of an orbit with and without RC (36 frames)");
  args->options.addScene(*app, kBenchScene);
  args->options.addSets(*app);
  args->options.addThreads(*app);
  app->add_option("--frames", args->frames, "orbit frames without RC")
      ->check(CLI::Range(1, kMaxFrames));
  app->add_option("--rc-frames", args->rcFrames, "orbit frames with RC")
      ->check(CLI::Range(1, kMaxFrames));
  args->options.addJson(*app, "print the table as JSON");
  args->options.addMemoryLimit(*app);
  return {app, [args] { return runBenchTechniques(*args); },
          [args] { return args->options.scene; }};
}

}  // namespace vs::cli
