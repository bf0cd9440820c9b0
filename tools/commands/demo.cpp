// `volshadow demo`: every built-in scene rendered to PNG and EXR in a folder, a table of
// timings printed (and with --json the results as JSON); all renamed into place together.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "base/atomic_file.h"
#include "base/image_io.h"
#include "cli/output_dir.h"
#include "cli/progress.h"
#include "cli/render_stats_json.h"
#include "cli/scene_options.h"
#include "commands/commands.h"
#include "frame/renderer.h"
#include "scene/builtin_scenes.h"

namespace vs::cli {
namespace {

using nlohmann::json;

struct DemoArgs {
  SceneOptions options;  // no scene: every built-in
  std::string outDir = ".build/demo";
};

struct SceneFiles {
  AtomicFile* png = nullptr;
  AtomicFile* exr = nullptr;
};

struct RenderResult {
  PreparedScene prepared;
  RenderStats stats;
  Image image;
};

RenderResult renderScene(const std::string& sceneName, const std::vector<Override>& overrides,
                         int threads, const std::string& label) {
  RenderResult r;
  r.prepared = prepareScene(loadScene(sceneName, overrides));
  RenderOptions opt;
  opt.threads = threads;
  Progress progress(label);
  opt.progress = [&](size_t d, size_t t) { progress(d, t); };
  r.image = renderFrame(r.prepared, opt, r.stats);
  return r;
}

// Every scene's outputs, checked writable before the first render.
std::vector<SceneFiles> addOutputs(OutputBatch& batch, const std::string& outDir) {
  std::vector<SceneFiles> files;
  for (const auto& info : builtinScenes()) {
    const std::filesystem::path base = std::filesystem::path(outDir) / info.name;
    SceneFiles f;
    // The EXR first: the order the checks and the renames run in.
    f.exr = &batch.add(base.string() + ".exr", "--out");
    f.png = &batch.add(base.string() + ".png", "--out");
    files.push_back(f);
  }
  return files;
}

json sceneJson(const std::string& name, const SceneFiles& files, const RenderResult& r) {
  return {{"scene", name},
          {"outputs", {files.png->targetPath(), files.exr->targetPath()}},
          {"timings_ms",
           {{"load", r.prepared.loadMs},
            {"build", r.prepared.buildMs},
            {"meshes", r.prepared.meshBuildMs},
            {"render", r.stats.renderMs}}},
          {"stats", renderStatsJson(r.prepared, r.stats)}};
}

void printRow(const std::string& scene, const RenderResult& r, const std::string& png) {
  std::printf("%-12s %9.1f %9.1f %10.1f %12llu %10.1f %10.1f  %s\n", scene.c_str(),
              r.prepared.loadMs, r.prepared.buildMs, r.stats.renderMs,
              (unsigned long long)r.stats.samplesEvaluated, r.stats.samplesPerSecond() * 1e-6,
              r.stats.positionsPerSecond() * 1e-6, png.c_str());
  std::fflush(stdout);
}

int runDemo(const DemoArgs& args) {
  args.options.applyMemoryLimit();
  createOutputDir(args.outDir);
  const std::vector<Override> overrides = args.options.overrides();
  // Every scene's outputs are renamed into place only when all of them are written.
  OutputBatch batch;
  const std::vector<SceneFiles> files = addOutputs(batch, args.outDir);
  json all = json::array();
  std::printf("%-12s %9s %9s %10s %12s %10s %10s  %s\n", "scene", "load ms", "build ms",
              "render ms", "fetched", "Mfetched/s", "Mpos/s", "output");
  for (size_t i = 0; i < builtinScenes().size(); ++i) {
    const auto& info = builtinScenes()[i];
    const std::string name = "builtin:" + info.name;
    const RenderResult r = renderScene(name, overrides, args.options.threads, info.name);
    writeImage(*files[i].png, r.image);
    writeImage(*files[i].exr, r.image);
    printRow(info.name, r, files[i].png->targetPath());
    all.push_back(sceneJson(name, files[i], r));
  }
  batch.commit();
  if (args.options.asJson) std::cout << all.dump(2) << "\n";
  return 0;
}

}  // namespace

Command addDemoCommand(CLI::App& parent) {
  auto args = std::make_shared<DemoArgs>();
  CLI::App* app = parent.add_subcommand("demo", "render every built-in scene and print timings");
  app->add_option("--out", args->outDir, "output folder")->capture_default_str();
  args->options.addSets(*app, "override a value in every scene: key=value (repeatable)");
  args->options.addThreads(*app);
  args->options.addJson(*app, "also print the results as JSON");
  args->options.addMemoryLimit(*app);
  return {app, [args] { return runDemo(*args); }, {}};
}

}  // namespace vs::cli
