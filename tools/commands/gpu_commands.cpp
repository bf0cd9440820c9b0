#include "commands/gpu_commands.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "base/atomic_file.h"
#include "base/clock.h"
#include "base/error.h"
#include "base/image_io.h"
#include "cli/exit_codes.h"
#include "gpu_error.h"
#include "parity.h"
#include "scene/scene.h"
#include "shader_sources.h"

namespace {

using nlohmann::json;
using vs::Clock;
using vs::msSince;

std::vector<vs::Override> overridesFor(const std::vector<std::string>& sets,
                                       const std::string& technique) {
  std::vector<vs::Override> out;
  for (const auto& s : sets) {
    vs::Override o = vs::parseOverride(s);
    if (o.key.rfind("parity.", 0) == 0) continue;  // tolerances, not scene values
    // A technique parameter applies to the techniques that take it.
    if (o.key.rfind("technique.", 0) == 0 && o.key != "technique.name" &&
        !vs::techniqueTakes(technique, o.key.substr(10)))
      continue;
    out.push_back(o);
  }
  out.push_back({"technique.name", technique});
  return out;
}

std::vector<std::string> techniquesOf(const std::string& flag) {
  if (flag == "all") return vs::knownTechniques();
  const auto& known = vs::knownTechniques();
  if (std::find(known.begin(), known.end(), flag) == known.end()) {
    std::string list;
    for (const auto& n : known) list += ", " + n;
    throw vs::InputError("<command line>", "--technique",
                         "unknown technique '" + flag + "' (all" + list + ")");
  }
  return {flag};
}

void ensureDir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw vs::InputError(dir, "--out", "cannot create directory: " + ec.message());
}

}  // namespace

int cmdParity(const std::string& scene, const std::vector<std::string>& sets,
              const GpuCommandFlags& flags) {
  std::vector<std::string> techniques;
  vs::gpu::ParityTolerance tol;
  try {
    techniques = techniquesOf(flags.technique);
    tol = vs::gpu::parityToleranceFor(scene);
    // `--set parity.<key>=<value>` overrides a tolerance.
    nlohmann::json parity = nlohmann::json::object();
    for (const auto& s : sets) {
      vs::Override o = vs::parseOverride(s);
      if (o.key.rfind("parity.", 0) != 0) continue;
      nlohmann::json v;
      try {
        v = vs::parseJsonStrict(o.value, "<command line>", "--set " + o.key);
      } catch (const vs::InputError& e) {
        if (!vs::isMalformedJson(e)) throw;
        throw vs::InputError("<command line>", o.key, "expected a number");
      }
      parity[o.key.substr(7)] = v;
    }
    tol = vs::gpu::parseParityTolerance(parity, "<command line>", tol);
    if (!flags.shaderDir.empty()) vs::gpu::useShaderDirectory(flags.shaderDir);
    ensureDir(flags.outDir);
    for (const auto& s : sets) vs::parseOverride(s);
  } catch (const vs::InputError& e) {
    std::fprintf(stderr, "volshadow: error: %s\n", e.what());
    return vs::exit_code::kBadInput;
  }
  std::unique_ptr<vs::gpu::GpuRenderer> gpu;
  try {
    vs::gpu::GpuOptions go;
    go.backend = vs::gpu::parseGlBackend(flags.gl);
    gpu = std::make_unique<vs::gpu::GpuRenderer>(go);
  } catch (const vs::gpu::GpuError& e) {
    std::fprintf(stderr, "volshadow: error: GPU path failed: %s\n", e.what());
    return vs::exit_code::kGpuFailed;
  }
  int exitCode = vs::exit_code::kOk;
  json reports = json::array();
  // Every technique's images are renamed into place only when all of them are written.
  vs::OutputBatch batch;
  for (const std::string& t : techniques) {
    vs::PreparedScene prepared;
    vs::gpu::ParityRun run;
    try {
      prepared = vs::prepareScene(vs::loadScene(scene, overridesFor(sets, t)));
      run = vs::gpu::runParity(prepared, *gpu, tol, flags.localize);
    } catch (const vs::InputError& e) {
      std::fprintf(stderr, "volshadow: error: %s\n", vs::withFile(e, scene).what());
      return vs::exit_code::kBadInput;
    } catch (const vs::gpu::GpuError& e) {
      std::fprintf(stderr, "volshadow: error: GPU path failed (%s): %s\n", t.c_str(), e.what());
      return vs::exit_code::kGpuFailed;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "volshadow: error: reference failed (%s): %s\n", t.c_str(), e.what());
      return vs::exit_code::kReferenceFailed;
    }
    // The images: both renders (EXR every channel, PNG colour) and the difference heat map.
    std::string dir = (std::filesystem::path(flags.outDir) / t).string();
    ensureDir(dir);
    vs::writeImage(batch.add(dir + "/cpu.exr", "--out"), run.cpu);
    vs::writeImage(batch.add(dir + "/cpu.png", "--out"), run.cpu);
    vs::writeImage(batch.add(dir + "/gpu.exr", "--out"), run.gpu);
    vs::writeImage(batch.add(dir + "/gpu.png", "--out"), run.gpu);
    vs::writeImage(batch.add(dir + "/diff.png", "--out"),
                   vs::gpu::differenceHeatMap(run.cpu, run.gpu, run.report, tol.maxAbs));
    const vs::gpu::ParityReport& r = run.report;
    if (!r.pass()) exitCode = vs::exit_code::kImagesDiffer;
    json j = r.toJson();
    j["technique"] = t;
    j["scene"] = scene;
    j["cpu_ms"] = run.cpuMs;
    j["gpu_ms"] = run.gpuMs;
    j["images"] = dir;
    reports.push_back(j);
    if (flags.asJson) continue;
    const size_t pixels = size_t(r.width) * r.height;
    std::printf("%s %s %dx%d: %s (cpu %.0f ms, gpu %.0f ms, images in %s)\n", scene.c_str(),
                t.c_str(), r.width, r.height, r.pass() ? "within tolerance" : "IMAGES DIFFER",
                run.cpuMs, run.gpuMs, dir.c_str());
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
    std::printf("  worst pixel off the discrete events: (%d, %d) by %.3g\n", r.worstX, r.worstY,
                r.worstAbs);
    std::printf("  noise envelope: worst (%d, %d) at %.3g ulps per sample (allowed %.3g)\n",
                r.noiseX, r.noiseY, r.worstUlpsPerSample, tol.noiseUlpsPerSample);
    for (const auto& l : r.localized) {
      std::string where = l.found ? "first difference at sample " + std::to_string(l.sample) +
                                        ", stage " + l.stage + ": "
                                  : std::string();
      std::printf("  pixel (%d, %d) [%s]: %s%s\n", l.px, l.py, l.why.c_str(), where.c_str(),
                  l.detail.c_str());
      std::printf(
          "    %d samples traced; bitwise equal: t %d, field %d, transfer %d, alpha %d, "
          "shadow %d, dst %d\n",
          l.compared, l.bitwiseT, l.bitwiseField, l.bitwiseTransfer, l.bitwiseAlpha,
          l.bitwiseShadow, l.bitwiseDst);
    }
    for (const auto& f : r.failures) std::printf("  FAIL %s\n", f.c_str());
    std::fflush(stdout);
  }
  batch.commit();
  if (flags.asJson) std::cout << reports.dump(2) << "\n";
  return exitCode;
}

int cmdBenchGpu(const std::string& scene, const std::vector<std::string>& sets, int threads,
                const GpuCommandFlags& flags) {
  std::vector<std::string> base = {"render.width=512", "render.height=512", "render.step=0.5"};
  for (const auto& s : sets) base.push_back(s);
  vs::gpu::GpuOptions go;
  go.backend = vs::gpu::parseGlBackend(flags.gl);
  vs::gpu::GpuRenderer gpu(go);
  json rows = json::array();
  if (!flags.asJson) {
    std::printf("%s, %d frames per row, shadow data rebuilt every frame (RC); GPU: %s\n",
                scene.c_str(), flags.frames, gpu.description().c_str());
    std::printf("%-24s %14s %14s %10s\n", "technique", "GPU ms/frame", "CPU ms/frame", "GPU/CPU");
  }
  for (const std::string& t : techniquesOf(flags.technique)) {
    vs::PreparedScene p = vs::prepareScene(vs::loadScene(scene, overridesFor(base, t)));
    // Each backend renders a warm-up frame (compiles programs, uploads textures, spins up the
    // workers), then the timed orbit.
    auto timeFrames = [&](auto&& frame) {
      frame(0.0);
      double total = 0;
      for (int f = 0; f < flags.frames; ++f) {
        auto t0 = Clock::now();
        frame(360.0 * double(f) / double(flags.frames));
        total += msSince(t0);
      }
      return total / flags.frames;
    };
    vs::Image image;
    double gpuMs = timeFrames([&](double az) {
      vs::gpu::GpuFrameStats st;
      gpu.renderFrame(p, az, image, st);
    });
    double cpuMs = timeFrames([&](double az) {
      vs::RenderOptions opt;
      opt.threads = threads;
      opt.azimuthOffsetDeg = az;
      vs::RenderStats st;
      vs::renderFrameInto(p, opt, image, st);
    });
    rows.push_back({{"technique", t},
                    {"gpu_ms_per_frame", gpuMs},
                    {"cpu_ms_per_frame", cpuMs},
                    {"gpu_over_cpu", gpuMs / cpuMs}});
    if (!flags.asJson) {
      std::printf("%-24s %14.1f %14.1f %10.2f\n", t.c_str(), gpuMs, cpuMs, gpuMs / cpuMs);
      std::fflush(stdout);
    }
  }
  if (flags.asJson)
    std::cout << json({{"command", "bench-gpu"},
                       {"scene", scene},
                       {"gpu", gpu.description()},
                       {"frames", flags.frames},
                       {"rows", rows}})
                     .dump(2)
              << "\n";
  return 0;
}

int cmdShaders(const GpuCommandFlags& flags) {
  ensureDir(flags.outDir);
  // glslangValidator picks the stage by the extension.
  auto extension = [](vs::gpu::ShaderStage s) {
    switch (s) {
      case vs::gpu::ShaderStage::Vertex:
        return ".vert";
      case vs::gpu::ShaderStage::Fragment:
        return ".frag";
      case vs::gpu::ShaderStage::Compute:
        return ".comp";
    }
    return "";
  };
  // The stages are renamed into place only when every one is written.
  vs::OutputBatch batch;
  for (const auto& v : vs::gpu::allVariants())
    for (auto stage : vs::gpu::passStages(v.pass)) {
      std::string path =
          (std::filesystem::path(flags.outDir) / (vs::gpu::variantName(v) + extension(stage)))
              .string();
      vs::AtomicFile& file = batch.add(path, "--out");
      std::ofstream out(file.tempPath(), std::ios::binary);
      out << vs::gpu::assembleStage(v, stage);
      out.close();
      if (!out) throw vs::InputError(path, "--out", "cannot write");
    }
  batch.commit();
  const size_t files = batch.size();
  std::printf("%zu shader stages written to %s\n", files, flags.outDir.c_str());
  if (flags.compile) {
    vs::gpu::GpuOptions go;
    go.backend = vs::gpu::parseGlBackend(flags.gl);
    vs::gpu::GpuRenderer gpu(go);
    gpu.compileAll();
    std::printf("%zu programs compile and link on %s\n", vs::gpu::allVariants().size(),
                gpu.description().c_str());
  }
  return 0;
}
