// volshadow: the command-line tool. Library errors arrive as exceptions; this file turns them
// into one message on stderr and an exit code, one scheme for every command (exit_codes.h).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>

#include "analysis/decompose.h"
#include "base/atomic_file.h"
#include "base/clock.h"
#include "base/error.h"
#include "base/image_io.h"
#include "cli/double_twin.h"
#include "cli/exit_codes.h"
#include "commands/dsm_error_command.h"
#include "commands/fog_command.h"
#include "commands/gpu_commands.h"
#include "commands/plan_command.h"
#include "commands/sheet_command.h"
#include "frame/memory_budget.h"
#include "frame/renderer.h"
#include "gpu_error.h"
#include "gpu_renderer.h"
#include "scene/builtin_scenes.h"
#include "scene/scene.h"
#include "stress.h"
#include "sweep_cli.h"

namespace {

using nlohmann::json;
using vs::Clock;
using vs::msSince;

// A progress line on stderr when it is a terminal and the render has run over a second.
class Progress {
 public:
  explicit Progress(std::string label, std::string unit = "tiles")
      : label_(std::move(label)), unit_(std::move(unit)), start_(Clock::now()) {
    enabled_ = ::isatty(STDERR_FILENO) != 0;
  }
  ~Progress() {
    if (printed_) std::fprintf(stderr, "\n");
  }
  void operator()(size_t done, size_t total) {
    if (!enabled_) return;
    std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
    if (!lock.owns_lock()) return;
    double ms = msSince(start_);
    if (ms < 1000.0 || (ms - lastMs_ < 100.0 && done != total)) return;
    lastMs_ = ms;
    printed_ = true;
    std::fprintf(stderr, "\r%s: %5.1f%% (%zu/%zu %s) %.1f s", label_.c_str(),
                 100.0 * double(done) / double(total), done, total, unit_.c_str(), ms * 1e-3);
    std::fflush(stderr);
  }

 private:
  std::string label_, unit_;
  Clock::time_point start_;
  std::mutex mutex_;
  bool enabled_ = false, printed_ = false;
  double lastMs_ = 0;
};

std::vector<vs::Override> parseOverrides(const std::vector<std::string>& sets) {
  std::vector<vs::Override> out;
  for (const auto& s : sets) out.push_back(vs::parseOverride(s));
  return out;
}

json statsJson(const vs::PreparedScene& p, const vs::RenderStats& st) {
  return {{"rays", st.rays},
          {"samples_evaluated", st.samplesEvaluated},
          {"samples_skipped", st.samplesSkipped},
          {"samples_shaded", st.samplesShaded},
          {"samples_per_second", st.samplesPerSecond()},
          {"sample_positions_per_second", st.positionsPerSecond()},
          {"mesh_hits", st.meshHits},
          {"meshes", p.scene.meshes.size()},
          {"mesh_triangles", p.meshes ? p.meshes->triangleCount() : 0},
          {"empty_blocks", p.skip.emptyCount()},
          {"blocks", p.skip.empty.size()},
          {"shadow_volume_cells", st.shadowCellsAll},
          {"shadow_volume_cells_built", st.shadowCellsBuilt},
          {"shadow_volume_cells_readable", st.shadowCellsReadable},
          {"threads", st.threads}};
}

struct RenderResult {
  vs::PreparedScene prepared;
  vs::RenderStats stats;
  vs::Image image;
};

RenderResult renderScene(const std::string& sceneName, const std::vector<vs::Override>& overrides,
                         int threads, const std::string& label) {
  RenderResult r;
  r.prepared = vs::prepareScene(vs::loadScene(sceneName, overrides));
  vs::RenderOptions opt;
  opt.threads = threads;
  Progress progress(label);
  opt.progress = [&](size_t d, size_t t) { progress(d, t); };
  r.image = vs::renderFrame(r.prepared, opt, r.stats);
  return r;
}

// `out.exr` -> `out_0003.exr` for frame 3 of an animation.
std::string framePath(const std::string& path, int frame, int frames) {
  if (frames <= 1) return path;
  std::filesystem::path p(path);
  char suffix[16];
  std::snprintf(suffix, sizeof suffix, "_%04d", frame);
  return (p.parent_path() / (p.stem().string() + suffix + p.extension().string())).string();
}

json shadowJson(const vs::RenderStats& st) {
  return {{"built", st.shadowBuilt}, {"what", st.shadowBuiltWhat}, {"build_ms", st.shadowBuildMs}};
}

struct RenderFlags {
  int threads = 0, frames = 1;
  bool asJson = false, recompute = false;
  std::string mode = "discrete";
  std::string exactError;  // --exact-error, as given (empty: the scene's render.exact_error)
  std::string backend = "cpu", gl = "osmesa", volumeFormat = "r32f";
};

int cmdRender(const std::string& scene, const std::vector<std::string>& outputs,
              const std::vector<std::string>& sets, const RenderFlags& flags) {
  auto t0 = Clock::now();
  auto overrides = parseOverrides(sets);
  if (!flags.exactError.empty()) {
    if (flags.mode == "discrete")
      throw vs::InputError("<command line>", "--exact-error",
                           "applies to --mode exact-shadows and exact");
    // The scene parser checks its range and names the field.
    overrides.push_back(vs::parseOverride("render.exact_error=" + flags.exactError));
  }
  // Refuse bad output paths before spending time on the render. Every frame's outputs are
  // written under temporary names and renamed only when all of them are written.
  for (const auto& o : outputs)
    if (!vs::isSupportedImagePath(o))
      throw vs::InputError(o, "output", "unsupported image extension (use .exr or .png)");
  vs::OutputBatch batch;
  std::vector<std::vector<vs::AtomicFile*>> frameFiles(size_t(flags.frames));
  for (int f = 0; f < flags.frames; ++f)
    for (const auto& o : outputs)
      frameFiles[size_t(f)].push_back(&batch.add(framePath(o, f, flags.frames)));
  vs::PreparedScene prepared = vs::prepareScene(vs::loadScene(scene, overrides));
  // The GPU path renders the discrete mode, building its shadow data every frame.
  std::unique_ptr<vs::gpu::GpuRenderer> gpu;
  if (flags.backend == "gpu") {
    if (flags.mode != "discrete")
      throw vs::InputError("<command line>", "--mode", "the GPU backend renders --mode discrete");
    vs::gpu::GpuOptions go;
    go.backend = vs::gpu::parseGlBackend(flags.gl);
    go.volumeFormat = vs::gpu::parseVolumeFormat(flags.volumeFormat);
    gpu = std::make_unique<vs::gpu::GpuRenderer>(go);
  }
  vs::ShadowCache cache;
  vs::RenderOptions opt;
  opt.threads = flags.threads;
  opt.mode = vs::parseShadowMode(flags.mode);
  opt.cache = &cache;
  opt.recomputeShadows = flags.recompute;
  json frames = json::array();
  double renderMs = 0, shadowMs = 0, writeMs = 0;
  vs::RenderStats st;
  vs::Image image;
  for (int f = 0; f < flags.frames; ++f) {
    // An orbit around the volume with the light fixed, as the paper's benchmark.
    opt.azimuthOffsetDeg = 360.0 * double(f) / double(flags.frames);
    Progress progress(flags.frames > 1 ? "frame " + std::to_string(f) : "render");
    opt.progress = [&](size_t d, size_t t) { progress(d, t); };
    Progress shadowProgress("shadow volume", "slices");
    opt.shadowProgress = [&](size_t d, size_t t) { shadowProgress(d, t); };
    if (gpu) {
      vs::gpu::GpuFrameStats gs;
      gpu->renderFrame(prepared, opt.azimuthOffsetDeg, image, gs);
      vs::requireFinite(image, "the GPU path");
      st = vs::RenderStats{};
      st.renderMs = gs.renderMs + gs.readbackMs;
      st.shadowBuilt = true;
      st.shadowBuildMs = gs.shadowMs;
      st.shadowBuiltWhat = gs.shadowBuiltWhat;
      st.plan = std::move(gs.plan);
    } else {
      vs::renderFrameInto(prepared, opt, image, st);
    }
    auto tw = Clock::now();
    for (vs::AtomicFile* file : frameFiles[size_t(f)]) vs::writeImage(*file, image);
    writeMs += msSince(tw);
    renderMs += st.renderMs;
    shadowMs += st.shadowBuildMs;
    frames.push_back({{"frame", f},
                      {"azimuth_offset", opt.azimuthOffsetDeg},
                      {"render_ms", st.renderMs},
                      {"shadow", shadowJson(st)},
                      {"samples_evaluated", st.samplesEvaluated},
                      {"samples_skipped", st.samplesSkipped}});
  }
  auto tc = Clock::now();
  batch.commit();
  writeMs += msSince(tc);
  if (flags.asJson) {
    json j = {{"command", "render"},
              {"scene", scene},
              {"outputs", outputs},
              {"technique", prepared.scene.technique.name},
              {"mode", flags.mode},
              {"backend", flags.backend},
              {"recompute_every_frame", flags.recompute},
              {"width", image.width},
              {"height", image.height},
              {"timings_ms",
               {{"load", prepared.loadMs},
                {"build", prepared.buildMs},
                {"meshes", prepared.meshBuildMs},
                {"shadow_build", shadowMs},
                {"render", renderMs},
                {"per_frame", (renderMs + shadowMs) / flags.frames},
                {"write", writeMs},
                {"total", msSince(t0)}}},
              {"stats", statsJson(prepared, st)},
              {"plan", st.plan.toJson()}};
    if (flags.mode != "discrete")
      j["exact_error"] = {{"requested", prepared.scene.render.exactError},
                          {"colour_max", st.exactErrorMax},
                          {"colour_mean", st.exactErrorMean},
                          {"shadow_max", st.shadowErrorMax},
                          {"shadow_mean", st.shadowErrorMean},
                          {"budget_pixels", st.exactBudgetPixels}};
    if (flags.frames > 1)
      j["frames"] = frames;
    else
      j["shadow"] = shadowJson(st);
    std::cout << j.dump(2) << "\n";
  }
  return 0;
}

int cmdInfo(const std::string& scene, const std::vector<std::string>& sets) {
  vs::Scene s = vs::loadScene(scene, parseOverrides(sets));
  json j = vs::sceneToJson(s);
  // Resolve what only the data can tell: dims, spacing, window.
  vs::PreparedScene p = vs::prepareScene(s);
  j["volume"]["resolved"] = {
      {"dims", {p.volume.dims.x, p.volume.dims.y, p.volume.dims.z}},
      {"spacing", {p.volume.spacing.x, p.volume.spacing.y, p.volume.spacing.z}},
      {"window", {p.window.x, p.window.y}},
      {"extent_world",
       {p.volume.extentWorld().x, p.volume.extentWorld().y, p.volume.extentWorld().z}}};
  std::cout << j.dump(2) << "\n";
  return 0;
}

// The error decomposition of one technique on one scene (see reference/analysis/decompose.h); the
// float error from the double twin (tools/cli/double_twin.h) on the discrete mode.
int cmdDecompose(const std::string& scene, const std::string& technique,
                 const std::vector<std::string>& sets, const std::string& exactError,
                 const std::string& outDir, const std::string& doubleBinaryFlag, int threads,
                 bool asJson) {
  std::vector<std::string> twinSets = sets;
  twinSets.push_back("technique.name=\"" + technique + "\"");
  if (!exactError.empty()) twinSets.push_back("render.exact_error=" + exactError);
  auto overrides = parseOverrides(twinSets);
  vs::PreparedScene p = vs::prepareScene(vs::loadScene(scene, overrides));
  if (!outDir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(outDir, ec);
    if (ec) throw vs::InputError(outDir, "--out", "cannot create directory: " + ec.message());
  }
  // The twin's absence is a note when it was not asked for, an error when it was.
  const std::string doubleBinary =
      doubleBinaryFlag.empty() ? vs::defaultDoubleBinary() : doubleBinaryFlag;
  const bool haveTwin = !doubleBinaryFlag.empty() || std::filesystem::exists(doubleBinary);
  if (haveTwin) vs::requireDoubleBinary(doubleBinary);  // before minutes of rendering
  vs::Decomposition d = vs::decompose(p, threads);
  vs::Image twin;
  vs::ErrorComponent floatError;
  if (haveTwin) {
    twin = vs::renderDoubleTwin(doubleBinary, scene, twinSets, vs::ShadowMode::Discrete, threads);
    floatError = vs::floatError(d.discrete, twin);
  }
  json images = json::object();
  if (!outDir.empty()) {
    std::vector<std::pair<const char*, const vs::Image*>> all = {
        {"discrete", &d.discrete}, {"exact-shadows", &d.exactShadows}, {"exact", &d.exact}};
    if (haveTwin) all.push_back({"discrete-double", &twin});
    // All of them renamed into place together, or none.
    vs::OutputBatch batch;
    for (auto [name, img] : all) {
      const std::filesystem::path base = std::filesystem::path(outDir) / name;
      vs::writeImage(batch.add(base.string() + ".exr", "--out"), *img);
      vs::writeImage(batch.add(base.string() + ".png", "--out"), *img);
      images[name] = {base.string() + ".exr", base.string() + ".png"};
    }
    batch.commit();
  }
  auto component = [](const vs::ErrorComponent& c) {
    return json{{"max_abs", c.difference.maxAbs},
                {"mean_abs", c.difference.meanAbs},
                {"error_bar", c.errorBar}};
  };
  const std::string floatNote = "not measured: no double twin at " + doubleBinary +
                                " (configure with -DVOLSHADOW_DOUBLE_TWIN=ON)";
  if (asJson) {
    json j = {{"command", "decompose"},
              {"scene", scene},
              {"technique", technique},
              {"width", d.exact.width},
              {"height", d.exact.height},
              {"exact_error", p.scene.render.exactError},
              {"shadow_approximation", component(d.shadowApproximation)},
              {"primary_march", component(d.primaryMarch)},
              {"images", images}};
    if (haveTwin) {
      j["float"] = component(floatError);
      j["float"]["mode"] = "discrete";
      j["float"]["double_binary"] = doubleBinary;
    } else {
      j["float"] = floatNote;
    }
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  auto row = [](const char* what, const vs::ErrorComponent& c) {
    std::printf("%-50s max %.3e  mean %.3e  (+- %.1e)\n", what, c.difference.maxAbs,
                c.difference.meanAbs, c.errorBar);
  };
  std::printf("%s, %s, colour R G B A, %dx%d:\n", scene.c_str(), technique.c_str(), d.exact.width,
              d.exact.height);
  row("shadow approximation (discrete vs exact-shadows)", d.shadowApproximation);
  row("primary march (exact-shadows vs exact)", d.primaryMarch);
  if (haveTwin)
    row("float (discrete: float build vs double build)", floatError);
  else
    std::printf("float error: %s\n", floatNote.c_str());
  return 0;
}

int cmdScenes() {
  for (const auto& s : vs::builtinScenes())
    std::cout << "builtin:" << s.name << "  " << s.description << "\n";
  return 0;
}

int cmdDemo(const std::string& outDir, const std::vector<std::string>& sets, int threads,
            bool asJson) {
  std::error_code ec;
  std::filesystem::create_directories(outDir, ec);
  if (ec) throw vs::InputError(outDir, "--out", "cannot create directory: " + ec.message());
  auto overrides = parseOverrides(sets);
  // Every scene's outputs are renamed into place only when all of them are written.
  vs::OutputBatch batch;
  std::vector<std::pair<vs::AtomicFile*, vs::AtomicFile*>> files;  // png, exr per scene
  for (const auto& info : vs::builtinScenes()) {
    const std::filesystem::path base = std::filesystem::path(outDir) / info.name;
    files.emplace_back(&batch.add(base.string() + ".png", "--out"),
                       &batch.add(base.string() + ".exr", "--out"));
  }
  json all = json::array();
  std::printf("%-12s %9s %9s %10s %12s %10s %10s  %s\n", "scene", "load ms", "build ms",
              "render ms", "fetched", "Mfetched/s", "Mpos/s", "output");
  for (size_t i = 0; i < vs::builtinScenes().size(); ++i) {
    const auto& info = vs::builtinScenes()[i];
    std::string name = "builtin:" + info.name;
    RenderResult r = renderScene(name, overrides, threads, info.name);
    const std::string& png = files[i].first->targetPath();
    const std::string& exr = files[i].second->targetPath();
    vs::writeImage(*files[i].first, r.image);
    vs::writeImage(*files[i].second, r.image);
    std::printf("%-12s %9.1f %9.1f %10.1f %12llu %10.1f %10.1f  %s\n", info.name.c_str(),
                r.prepared.loadMs, r.prepared.buildMs, r.stats.renderMs,
                (unsigned long long)r.stats.samplesEvaluated, r.stats.samplesPerSecond() * 1e-6,
                r.stats.positionsPerSecond() * 1e-6, png.c_str());
    std::fflush(stdout);
    all.push_back({{"scene", name},
                   {"outputs", {png, exr}},
                   {"timings_ms",
                    {{"load", r.prepared.loadMs},
                     {"build", r.prepared.buildMs},
                     {"meshes", r.prepared.meshBuildMs},
                     {"render", r.stats.renderMs}}},
                   {"stats", statsJson(r.prepared, r.stats)}});
  }
  batch.commit();
  if (asJson) std::cout << all.dump(2) << "\n";
  return 0;
}

int cmdBench(const std::string& scene, const std::vector<std::string>& sets, int threads,
             int frames, bool asJson) {
  std::vector<vs::Override> overrides = {
      {"render.width", "512"}, {"render.height", "512"}, {"render.step", "0.5"}};
  for (auto& o : parseOverrides(sets)) overrides.push_back(o);
  vs::PreparedScene p = vs::prepareScene(vs::loadScene(scene, overrides));
  vs::RenderOptions opt;
  opt.threads = threads;
  std::vector<double> ms;
  vs::RenderStats st;
  vs::Image image;
  vs::renderFrameInto(p, opt, image, st);  // warm-up: page in the volume, spin up the workers
  for (int f = 0; f < frames; ++f) {
    vs::renderFrameInto(p, opt, image, st);
    ms.push_back(st.renderMs);
  }
  std::sort(ms.begin(), ms.end());
  double median = ms[ms.size() / 2];
  double sps = double(st.samplesEvaluated) / (median * 1e-3);
  double pps = double(st.samplesEvaluated + st.samplesSkipped) / (median * 1e-3);
  if (asJson) {
    std::cout << json({{"command", "bench"},
                       {"scene", scene},
                       {"width", p.scene.render.width},
                       {"height", p.scene.render.height},
                       {"step", p.scene.render.stepVoxels},
                       {"frames", frames},
                       {"ms_per_frame_median", median},
                       {"ms_per_frame_min", ms.front()},
                       {"samples_per_frame", st.samplesEvaluated},
                       {"samples_skipped_per_frame", st.samplesSkipped},
                       {"samples_per_second", sps},
                       {"sample_positions_per_second", pps},
                       {"threads", st.threads}})
                     .dump(2)
              << "\n";
  } else {
    std::printf("%s %dx%d step %.2g voxel, %d frames, %d threads\n", scene.c_str(),
                p.scene.render.width, p.scene.render.height, p.scene.render.stepVoxels, frames,
                st.threads);
    std::printf("  ms/frame: median %.1f, min %.1f\n", median, ms.front());
    std::printf("  samples/frame: %llu evaluated, %llu skipped as empty\n",
                (unsigned long long)st.samplesEvaluated, (unsigned long long)st.samplesSkipped);
    std::printf(
        "  throughput: %.1f M sample positions/s (fetched or skipped as empty), "
        "%.1f M fetched samples/s\n",
        pps * 1e-6, sps * 1e-6);
  }
  return 0;
}

// The paper's Tables 1 and 2 on the CPU: per technique, ms per frame of an orbit with the light
// fixed, with shadow data recomputed every frame (RC) and reused (without RC), and the cache
// build time.
int cmdBenchTechniques(const std::string& scene, const std::vector<std::string>& sets, int threads,
                       int frames, int rcFrames, bool asJson) {
  std::vector<vs::Override> base = {
      {"render.width", "512"}, {"render.height", "512"}, {"render.step", "0.5"}};
  for (auto& o : parseOverrides(sets)) base.push_back(o);
  json rows = json::array();
  if (!asJson)
    std::printf("%-24s %14s %18s %16s\n", "technique", "RC ms/frame", "without RC ms/frame",
                "cache build ms");
  for (const auto& name : vs::knownTechniques()) {
    // A technique parameter applies to the techniques that take it.
    std::vector<vs::Override> overrides;
    for (const auto& o : base)
      if (o.key.rfind("technique.", 0) != 0 || vs::techniqueTakes(name, o.key.substr(10)))
        overrides.push_back(o);
    overrides.push_back({"technique.name", name});
    vs::PreparedScene p = vs::prepareScene(vs::loadScene(scene, overrides));
    auto run = [&](int n, bool recompute, double& buildMs) {
      vs::ShadowCache cache;
      vs::RenderOptions opt;
      opt.threads = threads;
      opt.cache = &cache;
      opt.recomputeShadows = recompute;
      vs::RenderStats st;
      vs::Image image;
      double total = 0;
      buildMs = 0;
      for (int f = 0; f < n; ++f) {
        opt.azimuthOffsetDeg = 360.0 * double(f) / double(n);
        vs::renderFrameInto(p, opt, image, st);
        // Without RC the first frame's build is the one-off cost, reported on its own.
        total += st.renderMs + (recompute ? st.shadowBuildMs : 0.0);
        buildMs = std::max(buildMs, st.shadowBuildMs);
      }
      return total / n;
    };
    double buildMs = 0, rcBuildMs = 0;
    double without = run(frames, false, buildMs);
    double rc = run(rcFrames, true, rcBuildMs);
    rows.push_back({{"technique", name},
                    {"rc_ms_per_frame", rc},
                    {"without_rc_ms_per_frame", without},
                    {"cache_build_ms", buildMs},
                    {"frames", frames},
                    {"rc_frames", rcFrames}});
    if (!asJson) {
      std::printf("%-24s %14.1f %18.1f %16.1f\n", name.c_str(), rc, without, buildMs);
      std::fflush(stdout);
    }
  }
  if (asJson)
    std::cout << json({{"command", "bench-techniques"}, {"scene", scene}, {"rows", rows}}).dump(2)
              << "\n";
  return 0;
}

}  // namespace

// `volshadow stress`: 0 when every invariant holds, 7 when one fails (the table says which).
int cmdStress(const vs::stress::Options& options, bool asJson) {
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  vs::stress::Report report = vs::stress::runStress(options, [&](const vs::stress::Row& r) {
    if (tty)
      std::fprintf(stderr, "\r\033[K%s %s %s: %s", r.caseName.c_str(), r.technique.c_str(),
                   r.mode.c_str(), r.pass() ? "pass" : "FAIL");
  });
  if (tty) std::fprintf(stderr, "\r\033[K");
  if (asJson) {
    std::printf("%s\n", vs::stress::reportJson(report).dump(2).c_str());
  } else {
    std::printf("%s\n%s", vs::stress::formatTable(report).c_str(),
                vs::stress::formatSummary(report).c_str());
  }
  return report.failures() == 0 ? vs::exit_code::kOk : vs::exit_code::kInvariantFailed;
}

int main(int argc, char** argv) {
  CLI::App app{"volshadow: CPU reference renderer for shadows in direct volume rendering"};
  app.require_subcommand(1);
  std::string scene, outDir = ".build/demo";
  std::vector<std::string> outputs, sets;
  int threads = 0, frames = 5;
  bool asJson = false;

  auto* render = app.add_subcommand("render", "render a scene to EXR and/or PNG");
  render->add_option("scene", scene, "scene JSON file or builtin:<name>")->required();
  render->add_option("-o,--output", outputs, "output file(s): .exr (all channels) or .png")
      ->required();
  render->add_option("--set", sets, "override a scene value: key=value (repeatable)");
  RenderFlags flags;
  render->add_option("--threads", flags.threads, "worker threads (0: all)")
      ->check(CLI::Range(0, 4096));
  render->add_flag("--json", flags.asJson, "print timings and statistics as JSON");
  render
      ->add_option("--mode", flags.mode,
                   "discrete (what a shader runs), exact-shadows (the discrete march with exact "
                   "shadows) or exact (the continuous ideal)")
      ->check(CLI::IsMember({"discrete", "exact-shadows", "exact"}))
      ->capture_default_str();
  render->add_option("--exact-error", flags.exactError,
                     "exact modes: requested absolute error on S and each colour channel "
                     "(default: the scene's render.exact_error, 1e-5)");
  render->add_option("--frames", flags.frames, "frames of an orbit around the volume, light fixed")
      ->check(CLI::Range(1, 100000));
  render->add_flag("--recompute-every-frame", flags.recompute,
                   "rebuild shadow maps and volumes every frame (the paper's RC)");
  render->add_option("--backend", flags.backend, "cpu (the reference) or gpu (GLSL)")
      ->check(CLI::IsMember({"cpu", "gpu"}))
      ->capture_default_str();
  render->add_option("--gl", flags.gl, "GL context of the GPU backend: osmesa or egl")
      ->check(CLI::IsMember({"osmesa", "egl"}))
      ->capture_default_str();
  render
      ->add_option("--volume-format", flags.volumeFormat,
                   "GPU volume texture: r32f (parity) or r16f")
      ->check(CLI::IsMember({"r32f", "r16f"}))
      ->capture_default_str();

  PlanCommand planCommand;
  addPlanCommand(app, planCommand);
  FogCommand fogCommand;
  addFogCommand(app, fogCommand);
  SheetCommand sheetCommand;
  addSheetCommand(app, sheetCommand);

  GpuCommandFlags gpuFlags;
  std::string benchScene = "builtin:engine";
  auto* parity = app.add_subcommand(
      "parity", "render CPU and GPU, compare every channel per pixel, localize the worst pixels");
  parity->add_option("scene", scene, "scene JSON file or builtin:<name>")->required();
  parity->add_option("--technique", gpuFlags.technique, "technique name or all")
      ->capture_default_str();
  parity->add_option("--set", sets, "override a scene value: key=value (repeatable)");
  parity->add_option("--out", gpuFlags.outDir, "folder for cpu/gpu/diff images")
      ->capture_default_str();
  parity->add_option("--gl", gpuFlags.gl, "GL context: osmesa or egl")
      ->check(CLI::IsMember({"osmesa", "egl"}))
      ->capture_default_str();
  parity->add_option("--localize", gpuFlags.localize, "worst pixels to trace sample by sample")
      ->check(CLI::Range(0, 100))
      ->capture_default_str();
  parity->add_flag("--json", gpuFlags.asJson, "print the reports as JSON");
  parity->add_option("--shader-dir", gpuFlags.shaderDir,
                     "read the shader files from this folder instead of the built-in copies "
                     "(tools/mutate runs edited copies this way)");

  auto* benchGpu = app.add_subcommand(
      "bench-gpu", "per technique: GPU and CPU ms/frame, shadow data rebuilt every frame");
  benchGpu->add_option("scene", benchScene, "scene")->capture_default_str();
  benchGpu->add_option("--set", sets, "override a scene value: key=value (repeatable)");
  benchGpu->add_option("--technique", gpuFlags.technique, "technique name or all")
      ->capture_default_str();
  benchGpu->add_option("--frames", gpuFlags.frames, "timed frames per technique and backend")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  benchGpu->add_option("--gl", gpuFlags.gl, "GL context: osmesa or egl")
      ->check(CLI::IsMember({"osmesa", "egl"}))
      ->capture_default_str();
  benchGpu->add_option("--threads", threads, "CPU worker threads (0: all)")
      ->check(CLI::Range(0, 4096));
  benchGpu->add_flag("--json", gpuFlags.asJson, "print the table as JSON");

  auto* shaders = app.add_subcommand(
      "shaders", "write every shader variant's expanded stages (for glslangValidator)");
  shaders->add_option("--out", gpuFlags.outDir, "output folder")->required();
  shaders->add_flag("--compile", gpuFlags.compile, "also compile and link each on --gl");
  shaders->add_option("--gl", gpuFlags.gl, "GL context: osmesa or egl")
      ->check(CLI::IsMember({"osmesa", "egl"}));

  auto* info = app.add_subcommand("info", "print the resolved scene, every default filled in");
  info->add_option("scene", scene, "scene JSON file or builtin:<name>")->required();
  info->add_option("--set", sets, "override a scene value: key=value (repeatable)");

  app.add_subcommand("scenes", "list the built-in scenes");

  auto* decompose = app.add_subcommand(
      "decompose", "a technique's error: shadow approximation and primary march, with error bars");
  std::string decomposeTechnique, decomposeOut, decomposeError, doubleBinary;
  decompose->add_option("scene", scene, "scene JSON file or builtin:<name>")->required();
  decompose->add_option("--technique", decomposeTechnique, "the shadow technique")->required();
  decompose->add_option("--set", sets, "override a scene value: key=value (repeatable)");
  decompose->add_option("--exact-error", decomposeError,
                        "requested absolute error of the exact images (default: the scene's)");
  decompose->add_option("--out", decomposeOut,
                        "folder for the images behind the errors (EXR + PNG)");
  decompose->add_option("--double-binary", doubleBinary,
                        "the reference built in double, for the float error (default: "
                        "volshadow_double beside this executable)");
  decompose->add_option("--threads", threads, "worker threads (0: all)")
      ->check(CLI::Range(0, 4096));
  decompose->add_flag("--json", asJson, "print the result as JSON");

  DsmErrorFlags dsmFlags;
  auto* dsmError = app.add_subcommand(
      "dsm-error", "the deep shadow map's own error texel by texel: greedy, optimal, AVSM, slices");
  dsmError->add_option("scene", scene, "scene JSON file or builtin:<name>")->required();
  dsmError->add_option("--set", dsmFlags.sets, "override a scene value: key=value (repeatable)");
  dsmError->add_option("--vary", dsmFlags.vary, "a grid axis: key=v1,v2,... (repeatable)");
  dsmError->add_option("--out", dsmFlags.outDir, "folder for maps, CSV, JSON and plots");
  dsmError->add_option("--k-max", dsmFlags.kMax, "the K table's largest vertex count")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  dsmError
      ->add_option("--floor-stride", dsmFlags.floorStride,
                   "the optimal floor on every n-th texel per axis (0: at most 1024 texels)")
      ->check(CLI::Range(0, 8192));
  dsmError->add_option("--threads", dsmFlags.threads, "worker threads (0: all)")
      ->check(CLI::Range(0, 4096));
  dsmError->add_flag("--json", dsmFlags.asJson, "print the summary as JSON");
  dsmError->add_flag(
      "--no-plots", [&](int64_t) { dsmFlags.plots = false; }, "skip the matplotlib plots");

  auto* demo = app.add_subcommand("demo", "render every built-in scene and print timings");
  demo->add_option("--out", outDir, "output folder")->capture_default_str();
  demo->add_option("--set", sets, "override a value in every scene: key=value (repeatable)");
  demo->add_option("--threads", threads, "worker threads (0: all)")->check(CLI::Range(0, 4096));
  demo->add_flag("--json", asJson, "also print the results as JSON");

  auto* bench = app.add_subcommand("bench", "time frames: 512x512, step 0.5 voxel by default");
  bench->add_option("scene", benchScene, "scene")->capture_default_str();
  bench->add_option("--set", sets, "override a scene value: key=value (repeatable)");
  bench->add_option("--threads", threads, "worker threads (0: all)")->check(CLI::Range(0, 4096));
  bench->add_option("--frames", frames, "timed frames")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  bench->add_flag("--json", asJson, "print the result as JSON");

  int rcFrames = 36;
  auto* benchTech = app.add_subcommand(
      "bench-techniques", "per technique: ms/frame of an orbit with and without RC (36 frames)");
  benchTech->add_option("scene", benchScene, "scene")->capture_default_str();
  benchTech->add_option("--set", sets, "override a scene value: key=value (repeatable)");
  benchTech->add_option("--threads", threads, "worker threads (0: all)")
      ->check(CLI::Range(0, 4096));
  benchTech->add_option("--frames", frames, "orbit frames without RC")->check(CLI::Range(1, 10000));
  benchTech->add_option("--rc-frames", rcFrames, "orbit frames with RC")
      ->check(CLI::Range(1, 10000));
  benchTech->add_flag("--json", asJson, "print the table as JSON");

  vs::stress::Options stressOptions;
  auto* stress = app.add_subcommand(
      "stress", "the stiff and extreme suite: every technique and mode against invariants");
  stress->add_flag("--quick", stressOptions.quick, "the quick subset (seconds)");
  stress->add_option("--only", stressOptions.only, "only cases and studies whose name has this");
  stress->add_option("--threads", stressOptions.threads, "worker threads (0: all)")
      ->check(CLI::Range(0, 4096));
  stress->add_option("--budget-ms", stressOptions.runBudgetMs, "time limit of one render")
      ->check(CLI::Range(1.0, 3.6e6))
      ->capture_default_str();
  stress->add_flag("--json", asJson, "print the rows and their checks as JSON");

  vs::sweep::CliFlags sweepFlags;
  auto* sweep = vs::sweep::addSweepCommand(app, sweepFlags);

  // Every command that loads a scene takes the memory budget of its up-front check.
  std::string memoryLimit;
  for (auto* sub : {render, info, demo, bench, benchTech, parity, benchGpu, dsmError, sweep})
    sub->add_option("--memory-limit", memoryLimit,
                    "memory budget of the up-front check, e.g. 2G, 512M (default: half the "
                    "physical memory)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? vs::exit_code::kOk : vs::exit_code::kUsage;
  }
  try {
    if (!memoryLimit.empty())
      vs::setMemoryLimitBytes(vs::parseMemorySize(memoryLimit, "<command line>", "--memory-limit"));
    if (render->parsed()) return cmdRender(scene, outputs, sets, flags);
    if (info->parsed()) return cmdInfo(scene, sets);
    if (planCommand.app->parsed()) return runPlanCommand(planCommand);
    if (fogCommand.app->parsed()) return runFogCommand(fogCommand);
    if (sheetCommand.app->parsed()) return runSheetCommand(sheetCommand);
    if (app.got_subcommand("scenes")) return cmdScenes();
    if (decompose->parsed())
      return cmdDecompose(scene, decomposeTechnique, sets, decomposeError, decomposeOut,
                          doubleBinary, threads, asJson);
    if (dsmError->parsed()) return cmdDsmError(scene, dsmFlags);
    if (demo->parsed()) return cmdDemo(outDir, sets, threads, asJson);
    if (bench->parsed()) return cmdBench(benchScene, sets, threads, frames, asJson);
    if (benchTech->parsed())
      return cmdBenchTechniques(benchScene, sets, threads, frames, rcFrames, asJson);
    if (parity->parsed()) return cmdParity(scene, sets, gpuFlags);
    if (benchGpu->parsed()) return cmdBenchGpu(benchScene, sets, threads, gpuFlags);
    if (shaders->parsed()) return cmdShaders(gpuFlags);
    if (stress->parsed()) return cmdStress(stressOptions, asJson);
    if (sweep->parsed()) return vs::sweep::runSweepCommand(sweepFlags);
  } catch (const vs::gpu::GpuError& e) {
    std::fprintf(stderr, "volshadow: error: GPU path failed: %s\n", e.what());
    return vs::exit_code::kGpuFailed;
  } catch (const vs::InputError& e) {
    // An error below the scene loader that names no file is the scene's.
    const bool ownScene = render->parsed() || info->parsed() || parity->parsed() ||
                          dsmError->parsed() || sweep->parsed();
    const bool onPlanScene = planCommand.app->parsed();
    const bool onSheetScene = sheetCommand.app->parsed();
    const bool onBenchScene = bench->parsed() || benchTech->parsed() || benchGpu->parsed();
    const std::string file = sweep->parsed() ? sweepFlags.options.scene
                             : ownScene      ? scene
                             : onPlanScene   ? planCommand.scene
                             : onSheetScene  ? sheetCommand.scene
                             : onBenchScene  ? benchScene
                                             : "<input>";
    std::fprintf(stderr, "volshadow: error: %s\n", vs::withFile(e, file).what());
    return vs::exit_code::kBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "volshadow: internal error: %s\n", e.what());
    return vs::exit_code::kInternal;
  }
  return vs::exit_code::kUsage;
}
