// `volshadow shaders`: every shader variant's expanded stages written to a folder (for
// glslangValidator), all renamed into place together; --compile also compiles and links each.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include "base/atomic_file.h"
#include "base/error.h"
#include "cli/output_dir.h"
#include "commands/commands.h"
#include "gpu_renderer.h"
#include "shader_sources.h"

namespace vs::cli {
namespace {

struct ShadersArgs {
  std::string outDir;
  std::string gl = "osmesa";
  bool compile = false;
};

// glslangValidator picks the stage by the extension.
const char* stageExtension(gpu::ShaderStage s) {
  switch (s) {
    case gpu::ShaderStage::Vertex:
      return ".vert";
    case gpu::ShaderStage::Fragment:
      return ".frag";
    case gpu::ShaderStage::Compute:
      return ".comp";
  }
  return "";
}

void writeStage(OutputBatch& batch, const std::string& outDir, const gpu::ProgramVariant& v,
                gpu::ShaderStage stage) {
  const std::string path =
      (std::filesystem::path(outDir) / (gpu::variantName(v) + stageExtension(stage))).string();
  AtomicFile& file = batch.add(path, "--out");
  std::ofstream out(file.tempPath(), std::ios::binary);
  out << gpu::assembleStage(v, stage);
  out.close();
  if (!out) throw InputError(path, "--out", "cannot write");
}

int runShaders(const ShadersArgs& args) {
  createOutputDir(args.outDir);
  OutputBatch batch;
  for (const auto& v : gpu::allVariants())
    for (auto stage : gpu::passStages(v.pass)) writeStage(batch, args.outDir, v, stage);
  batch.commit();
  std::printf("%zu shader stages written to %s\n", batch.size(), args.outDir.c_str());
  if (args.compile) {
    gpu::GpuOptions go;
    go.backend = gpu::parseGlBackend(args.gl);
    gpu::GpuRenderer gpu(go);
    gpu.compileAll();
    std::printf("%zu programs compile and link on %s\n", gpu::allVariants().size(),
                gpu.description().c_str());
  }
  return 0;
}

}  // namespace

Command addShadersCommand(CLI::App& parent) {
  auto args = std::make_shared<ShadersArgs>();
  CLI::App* app = parent.add_subcommand(
      "shaders", "write every shader variant's expanded stages (for glslangValidator)");
  app->add_option("--out", args->outDir, "output folder")->required();
  app->add_flag("--compile", args->compile, "also compile and link each on --gl");
  app->add_option("--gl", args->gl, "GL context: osmesa or egl")
      ->check(CLI::IsMember({"osmesa", "egl"}));
  return {app, [args] { return runShaders(*args); }, {}};
}

}  // namespace vs::cli
