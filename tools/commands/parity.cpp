// `volshadow parity`: renders CPU and GPU, compares every channel per pixel within the scene's
// tolerances, localizes the worst pixels sample by sample; writes both images and the
// difference per technique. Exit 0 within tolerance, 1 bad input, 4 GPU path failed, 5 images
// differ, 6 reference failed (tools/cli/exit_codes.h).
#include "parity.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "base/atomic_file.h"
#include "base/error.h"
#include "base/image_io.h"
#include "cli/exit_codes.h"
#include "cli/output_dir.h"
#include "cli/scene_options.h"
#include "cli/technique_selection.h"
#include "commands/commands.h"
#include "gpu_error.h"
#include "shader_sources.h"

namespace vs::cli {
namespace {

using nlohmann::json;

constexpr int kMaxLocalized = 100;

struct ParityArgs {
  SceneOptions options;
  std::string technique = "all";
  std::string outDir = ".build/parity";
  std::string gl = "osmesa";
  std::string shaderDir;  // read shaders/*.glsl from here instead of the embedded copies
  int localize = 3;
};

struct ParitySetup {
  std::vector<std::string> techniques;
  gpu::ParityTolerance tol;
};

// `--set parity.<key>=<value>` overrides a tolerance of the scene's.
gpu::ParityTolerance parityTolerance(const ParityArgs& args) {
  const gpu::ParityTolerance sceneTol = gpu::parityToleranceFor(args.options.scene);
  json parity = json::object();
  for (const auto& s : args.options.sets) {
    Override o = parseOverride(s);
    if (!o.key.starts_with("parity.")) continue;
    json v;
    try {
      v = parseJsonStrict(o.value, "<command line>", "--set " + o.key);
    } catch (const InputError& e) {
      if (!isMalformedJson(e)) throw;
      throw InputError("<command line>", o.key, "expected a number");
    }
    parity[o.key.substr(sizeof("parity.") - 1)] = v;
  }
  return gpu::parseParityTolerance(parity, "<command line>", sceneTol);
}

// Every flag checked before the GPU starts. An error here is printed as it is (it is the
// command line's, not the scene's); nothing on success.
std::optional<ParitySetup> checkFlags(const ParityArgs& args) {
  try {
    ParitySetup setup;
    setup.techniques = techniquesOf(args.technique);
    setup.tol = parityTolerance(args);
    if (!args.shaderDir.empty()) gpu::useShaderDirectory(args.shaderDir);
    createOutputDir(args.outDir);
    parseOverrides(args.options.sets);  // every --set is key=value
    return setup;
  } catch (const InputError& e) {
    std::fprintf(stderr, "volshadow: error: %s\n", e.what());
    return std::nullopt;
  }
}

// One technique on both paths; exit 0, or the code of the failure with its message printed.
int compareTechnique(const ParityArgs& args, const ParitySetup& setup, const std::string& t,
                     gpu::GpuRenderer& gpu, gpu::ParityRun& run) {
  const std::string& scene = args.options.scene;
  try {
    const PreparedScene prepared =
        prepareScene(loadScene(scene, overridesFor(args.options.sets, t)));
    run = gpu::runParity(prepared, gpu, setup.tol, args.localize);
  } catch (const InputError& e) {
    std::fprintf(stderr, "volshadow: error: %s\n", withFile(e, scene).what());
    return exit_code::kBadInput;
  } catch (const gpu::GpuError& e) {
    std::fprintf(stderr, "volshadow: error: GPU path failed (%s): %s\n", t.c_str(), e.what());
    return exit_code::kGpuFailed;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "volshadow: error: reference failed (%s): %s\n", t.c_str(), e.what());
    return exit_code::kReferenceFailed;
  }
  return exit_code::kOk;
}

// Both renders (EXR every channel, PNG colour) and the difference heat map, into `dir`.
void writeImages(OutputBatch& batch, const std::string& dir, const gpu::ParityRun& run,
                 const gpu::ParityTolerance& tol) {
  createOutputDir(dir);
  writeImage(batch.add(dir + "/cpu.exr", "--out"), run.cpu);
  writeImage(batch.add(dir + "/cpu.png", "--out"), run.cpu);
  writeImage(batch.add(dir + "/gpu.exr", "--out"), run.gpu);
  writeImage(batch.add(dir + "/gpu.png", "--out"), run.gpu);
  writeImage(batch.add(dir + "/diff.png", "--out"),
             gpu::differenceHeatMap(run.cpu, run.gpu, run.report, tol.maxAbs));
}

json reportJson(const std::string& scene, const std::string& t, const gpu::ParityRun& run,
                const std::string& dir) {
  json j = run.report.toJson();
  j["technique"] = t;
  j["scene"] = scene;
  j["cpu_ms"] = run.cpuMs;
  j["gpu_ms"] = run.gpuMs;
  j["images"] = dir;
  return j;
}

void printChannels(const gpu::ParityReport& r) {
  const size_t pixels = size_t(r.width) * r.height;
  std::printf("  %-15s %11s %11s %11s %9s %9s %9s\n", "channel", "max abs", "mean abs", "rmse",
              "psnr dB", "over tol", "differ");
  for (const auto& c : r.channels)
    std::printf("  %-15s %11.3g %11.3g %11.3g %9.1f %9zu %9zu\n", c.name.c_str(), c.maxAbs,
                c.meanAbs, c.rmse, std::isinf(c.psnr) ? 999.0 : c.psnr, c.over, c.differing);
  std::printf(
      "  discrete-event pixels: %zu (%.4f%%): first hit %zu, samples %zu, shadow test %zu, "
      "layers %zu, mesh triangle %zu, shadow data %zu\n",
      r.discrete.any, 100.0 * double(r.discrete.any) / double(pixels), r.discrete.hit,
      r.discrete.samples, r.discrete.shadow, r.discrete.layers, r.discrete.mesh,
      r.discrete.shadowData);
  for (const auto& d : r.shadowData)
    std::printf(
        "  %s: %zu texels, %zu not bitwise equal, %zu with a different outcome "
        "(hit, polyline vertex), max abs of the rest %.3g\n",
        d.what.c_str(), d.texels, d.differing, d.eventDiffers, d.maxAbs);
}

void printLocalized(const gpu::ParityReport& r) {
  for (const auto& l : r.localized) {
    std::string where = l.found ? "first difference at sample " + std::to_string(l.sample) +
                                      ", stage " + l.stage + ": "
                                : std::string();
    std::printf("  pixel (%d, %d) [%s]: %s%s\n", l.px, l.py, l.why.c_str(), where.c_str(),
                l.detail.c_str());
    std::printf(
        "    %d samples traced; bitwise equal: t %d, field %d, transfer %d, alpha %d, "
        "shadow %d, dst %d\n",
        l.compared, l.bitwiseT, l.bitwiseField, l.bitwiseTransfer, l.bitwiseAlpha, l.bitwiseShadow,
        l.bitwiseDst);
  }
}

void printReport(const std::string& scene, const std::string& t, const gpu::ParityRun& run,
                 const std::string& dir, const gpu::ParityTolerance& tol) {
  const gpu::ParityReport& r = run.report;
  std::printf("%s %s %dx%d: %s (cpu %.0f ms, gpu %.0f ms, images in %s)\n", scene.c_str(),
              t.c_str(), r.width, r.height, r.pass() ? "within tolerance" : "IMAGES DIFFER",
              run.cpuMs, run.gpuMs, dir.c_str());
  printChannels(r);
  std::printf("  worst pixel off the discrete events: (%d, %d) by %.3g\n", r.worstX, r.worstY,
              r.worstAbs);
  std::printf("  noise envelope: worst (%d, %d) at %.3g ulps per sample (allowed %.3g)\n", r.noiseX,
              r.noiseY, r.worstUlpsPerSample, tol.noiseUlpsPerSample);
  printLocalized(r);
  for (const auto& f : r.failures) std::printf("  FAIL %s\n", f.c_str());
  std::fflush(stdout);
}

int runParity(const ParityArgs& args) {
  args.options.applyMemoryLimit();
  const std::optional<ParitySetup> setup = checkFlags(args);
  if (!setup) return exit_code::kBadInput;
  gpu::GpuOptions go;
  go.backend = gpu::parseGlBackend(args.gl);
  gpu::GpuRenderer gpu(go);  // a context that fails is GpuError: exit 4 (command.h)
  int exitCode = exit_code::kOk;
  json reports = json::array();
  // Every technique's images are renamed into place only when all of them are written.
  OutputBatch batch;
  for (const std::string& t : setup->techniques) {
    gpu::ParityRun run;
    if (int failed = compareTechnique(args, *setup, t, gpu, run); failed != exit_code::kOk)
      return failed;
    const std::string dir = (std::filesystem::path(args.outDir) / t).string();
    writeImages(batch, dir, run, setup->tol);
    if (!run.report.pass()) exitCode = exit_code::kImagesDiffer;
    reports.push_back(reportJson(args.options.scene, t, run, dir));
    if (!args.options.asJson) printReport(args.options.scene, t, run, dir, setup->tol);
  }
  batch.commit();
  if (args.options.asJson) std::cout << reports.dump(2) << "\n";
  return exitCode;
}

void addParityFlags(CLI::App& app, ParityArgs& args) {
  app.add_option("--out", args.outDir, "folder for cpu/gpu/diff images")->capture_default_str();
  app.add_option("--gl", args.gl, "GL context: osmesa or egl")
      ->check(CLI::IsMember({"osmesa", "egl"}))
      ->capture_default_str();
  app.add_option("--localize", args.localize, "worst pixels to trace sample by sample")
      ->check(CLI::Range(0, kMaxLocalized))
      ->capture_default_str();
}

}  // namespace

Command addParityCommand(CLI::App& parent) {
  auto args = std::make_shared<ParityArgs>();
  CLI::App* app = parent.add_subcommand(
      "parity", "render CPU and GPU, compare every channel per pixel, localize the worst pixels");
  args->options.addScene(*app);
  app->add_option("--technique", args->technique, "technique name or all")->capture_default_str();
  args->options.addSets(*app);
  addParityFlags(*app, *args);
  args->options.addJson(*app, "print the reports as JSON");
  app->add_option("--shader-dir", args->shaderDir,
                  "read the shader files from this folder instead of the built-in copies "
                  "(tools/mutate runs edited copies this way)");
  args->options.addMemoryLimit(*app);
  return {app, [args] { return runParity(*args); }, [args] { return args->options.scene; }};
}

}  // namespace vs::cli
