// `volshadow render`: a scene to EXR and/or PNG, one frame or an orbit of frames, on the CPU
// reference or the GPU path; --json prints timings and statistics.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "base/atomic_file.h"
#include "base/clock.h"
#include "base/error.h"
#include "base/image_io.h"
#include "cli/orbit.h"
#include "cli/progress.h"
#include "cli/render_stats_json.h"
#include "cli/scene_options.h"
#include "commands/commands.h"
#include "frame/renderer.h"
#include "gpu_renderer.h"

namespace vs::cli {
namespace {

using nlohmann::json;

constexpr int kMaxFrames = 100000;

struct RenderArgs {
  SceneOptions options;
  std::vector<std::string> outputs;
  int frames = 1;
  bool recompute = false;
  std::string mode = "discrete";
  std::string exactError;  // --exact-error, as given (empty: the scene's render.exact_error)
  std::string backend = "cpu", gl = "osmesa", volumeFormat = "r32f";
};

// Every frame's outputs, checked before the render and written under temporary names that are
// renamed into place only when all of them are written.
struct FrameOutputs {
  OutputBatch batch;
  std::vector<std::vector<AtomicFile*>> perFrame;
};

// The sums over the frames that --json reports.
struct RenderTotals {
  double renderMs = 0, shadowMs = 0, writeMs = 0;
  json frames = json::array();
};

// `out.exr` -> `out_0003.exr` for frame 3 of an animation.
std::string framePath(const std::string& path, int frame, int frames) {
  if (frames <= 1) return path;
  std::filesystem::path p(path);
  char suffix[16];
  std::snprintf(suffix, sizeof suffix, "_%04d", frame);
  return (p.parent_path() / (p.stem().string() + suffix + p.extension().string())).string();
}

std::vector<Override> renderOverrides(const RenderArgs& args) {
  std::vector<Override> overrides = args.options.overrides();
  if (!args.exactError.empty()) {
    if (args.mode == "discrete")
      throw InputError("<command line>", "--exact-error",
                       "applies to --mode exact-shadows and exact");
    // The scene parser checks its range and names the field.
    overrides.push_back(parseOverride("render.exact_error=" + args.exactError));
  }
  return overrides;
}

FrameOutputs prepareOutputs(const RenderArgs& args) {
  for (const auto& o : args.outputs)
    if (!isSupportedImagePath(o))
      throw InputError(o, "output", "unsupported image extension (use .exr or .png)");
  FrameOutputs out;
  out.perFrame.resize(size_t(args.frames));
  for (int f = 0; f < args.frames; ++f)
    for (const auto& o : args.outputs)
      out.perFrame[size_t(f)].push_back(&out.batch.add(framePath(o, f, args.frames)));
  return out;
}

// The GPU path renders the discrete mode, building its shadow data every frame; null on the CPU.
std::unique_ptr<gpu::GpuRenderer> makeGpu(const RenderArgs& args) {
  if (args.backend != "gpu") return nullptr;
  if (args.mode != "discrete")
    throw InputError("<command line>", "--mode", "the GPU backend renders --mode discrete");
  gpu::GpuOptions go;
  go.backend = gpu::parseGlBackend(args.gl);
  go.volumeFormat = gpu::parseVolumeFormat(args.volumeFormat);
  return std::make_unique<gpu::GpuRenderer>(go);
}

void renderOneFrame(const PreparedScene& prepared, gpu::GpuRenderer* gpu, const RenderOptions& opt,
                    Image& image, RenderStats& st) {
  if (!gpu) {
    renderFrameInto(prepared, opt, image, st);
    return;
  }
  gpu::GpuFrameStats gs;
  gpu->renderFrame(prepared, opt.azimuthOffsetDeg, image, gs);
  requireFinite(image, "the GPU path");
  st = RenderStats{};
  st.renderMs = gs.renderMs + gs.readbackMs;
  st.shadowBuilt = true;
  st.shadowBuildMs = gs.shadowMs;
  st.shadowBuiltWhat = gs.shadowBuiltWhat;
  st.plan = std::move(gs.plan);
}

json shadowJson(const RenderStats& st) {
  return {{"built", st.shadowBuilt}, {"what", st.shadowBuiltWhat}, {"build_ms", st.shadowBuildMs}};
}

json frameJson(int frame, const RenderOptions& opt, const RenderStats& st) {
  return {{"frame", frame},
          {"azimuth_offset", opt.azimuthOffsetDeg},
          {"render_ms", st.renderMs},
          {"shadow", shadowJson(st)},
          {"samples_evaluated", st.samplesEvaluated},
          {"samples_skipped", st.samplesSkipped}};
}

// Renders every frame of the orbit and writes its outputs; `st` and `image` hold the last.
RenderTotals renderFrames(const RenderArgs& args, const PreparedScene& prepared,
                          gpu::GpuRenderer* gpu, FrameOutputs& outputs, RenderStats& st,
                          Image& image) {
  ShadowCache cache;
  RenderOptions opt;
  opt.threads = args.options.threads;
  opt.mode = parseShadowMode(args.mode);
  opt.cache = &cache;
  opt.recomputeShadows = args.recompute;
  RenderTotals totals;
  for (int f = 0; f < args.frames; ++f) {
    opt.azimuthOffsetDeg = orbitAzimuthDeg(f, args.frames);
    Progress progress(args.frames > 1 ? "frame " + std::to_string(f) : "render");
    opt.progress = [&](size_t d, size_t t) { progress(d, t); };
    Progress shadowProgress("shadow volume", "slices");
    opt.shadowProgress = [&](size_t d, size_t t) { shadowProgress(d, t); };
    renderOneFrame(prepared, gpu, opt, image, st);
    auto tw = Clock::now();
    for (AtomicFile* file : outputs.perFrame[size_t(f)]) writeImage(*file, image);
    totals.writeMs += msSince(tw);
    totals.renderMs += st.renderMs;
    totals.shadowMs += st.shadowBuildMs;
    totals.frames.push_back(frameJson(f, opt, st));
  }
  return totals;
}

json exactErrorJson(const PreparedScene& prepared, const RenderStats& st) {
  return {{"requested", prepared.scene.render.exactError},
          {"colour_max", st.exactErrorMax},
          {"colour_mean", st.exactErrorMean},
          {"shadow_max", st.shadowErrorMax},
          {"shadow_mean", st.shadowErrorMean},
          {"budget_pixels", st.exactBudgetPixels}};
}

json renderJson(const RenderArgs& args, const PreparedScene& prepared, const RenderStats& st,
                const Image& image, const RenderTotals& totals, double totalMs) {
  json j = {{"command", "render"},
            {"scene", args.options.scene},
            {"outputs", args.outputs},
            {"technique", prepared.scene.technique.name},
            {"mode", args.mode},
            {"backend", args.backend},
            {"recompute_every_frame", args.recompute},
            {"width", image.width},
            {"height", image.height},
            {"timings_ms",
             {{"load", prepared.loadMs},
              {"build", prepared.buildMs},
              {"meshes", prepared.meshBuildMs},
              {"shadow_build", totals.shadowMs},
              {"render", totals.renderMs},
              {"per_frame", (totals.renderMs + totals.shadowMs) / args.frames},
              {"write", totals.writeMs},
              {"total", totalMs}}},
            {"stats", renderStatsJson(prepared, st)},
            {"plan", st.plan.toJson()}};
  if (args.mode != "discrete") j["exact_error"] = exactErrorJson(prepared, st);
  if (args.frames > 1)
    j["frames"] = totals.frames;
  else
    j["shadow"] = shadowJson(st);
  return j;
}

int runRender(const RenderArgs& args) {
  args.options.applyMemoryLimit();
  auto t0 = Clock::now();
  const std::vector<Override> overrides = renderOverrides(args);
  // Bad output paths are refused before any time goes into the render.
  FrameOutputs outputs = prepareOutputs(args);
  const PreparedScene prepared = prepareScene(loadScene(args.options.scene, overrides));
  const std::unique_ptr<gpu::GpuRenderer> gpu = makeGpu(args);
  RenderStats st;
  Image image;
  RenderTotals totals = renderFrames(args, prepared, gpu.get(), outputs, st, image);
  auto tc = Clock::now();
  outputs.batch.commit();
  totals.writeMs += msSince(tc);
  if (args.options.asJson)
    std::cout << renderJson(args, prepared, st, image, totals, msSince(t0)).dump(2) << "\n";
  return 0;
}

void addRenderFlags(CLI::App& app, RenderArgs& args) {
  app.add_option("--mode", args.mode,
                 "discrete (what a shader runs), exact-shadows (the discrete march with exact "
                 "shadows) or exact (the continuous ideal)")
      ->check(CLI::IsMember({"discrete", "exact-shadows", "exact"}))
      ->capture_default_str();
  app.add_option("--exact-error", args.exactError,
                 "exact modes: requested absolute error on S and each colour channel "
                 "(default: the scene's render.exact_error, 1e-5)");
  app.add_option("--frames", args.frames, "frames of an orbit around the volume, light fixed")
      ->check(CLI::Range(1, kMaxFrames));
  app.add_flag("--recompute-every-frame", args.recompute,
               "rebuild shadow maps and volumes every frame (the paper's RC)");
  app.add_option("--backend", args.backend, "cpu (the reference) or gpu (GLSL)")
      ->check(CLI::IsMember({"cpu", "gpu"}))
      ->capture_default_str();
  app.add_option("--gl", args.gl, "GL context of the GPU backend: osmesa or egl")
      ->check(CLI::IsMember({"osmesa", "egl"}))
      ->capture_default_str();
  app.add_option("--volume-format", args.volumeFormat, "GPU volume texture: r32f (parity) or r16f")
      ->check(CLI::IsMember({"r32f", "r16f"}))
      ->capture_default_str();
}

}  // namespace

Command addRenderCommand(CLI::App& parent) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* app = parent.add_subcommand("render", "render a scene to EXR and/or PNG");
  args->options.addScene(*app);
  app->add_option("-o,--output", args->outputs, "output file(s): .exr (all channels) or .png")
      ->required();
  args->options.addSets(*app);
  args->options.addThreads(*app);
  args->options.addJson(*app, "print timings and statistics as JSON");
  addRenderFlags(*app, *args);
  args->options.addMemoryLimit(*app);
  return {app, [args] { return runRender(*args); }, [args] { return args->options.scene; }};
}

}  // namespace vs::cli
