// The GPU path as a program: every shader variant compiles and links on llvmpipe, frames are
// deterministic to the byte, compile errors name shaders/<file>.glsl, and bad input or a
// missing context is a clear error (the tool says "GPU path failed").
#include <cstdlib>
#include <cstring>
#include <fstream>

#include "base/error.h"
#include "gpu_error.h"
#include "gpu_renderer.h"
#include "planted_shaders.h"
#include "test_util.h"

namespace vs::test {
namespace {

PreparedScene smallScene(const std::string& scene, const std::string& technique, int pixels = 64) {
  return prepareScene(loadScene("builtin:" + scene, {{"render.width", std::to_string(pixels)},
                                                     {"render.height", std::to_string(pixels)},
                                                     {"technique.name", technique}}));
}

TEST(GpuPath, EveryShaderVariantCompilesAndLinksOnLlvmpipe) {
  gpu::GpuRenderer gpu;
  EXPECT_NO_THROW(gpu.compileAll()) << gpu.description();
}

TEST(GpuPath, LinkingRejectsAUniformBlockThatDiffersFromTheCppStruct) {
  gpu::GpuRenderer gpu;
  try {
    gpu.compile(
        {gpu::ShaderPass::Raycast, Technique::None, false, gpu::ShaderFault::FrameBlockSwapped});
    FAIL() << "a swapped block linked";
  } catch (const gpu::GpuError& e) {
    EXPECT_NE(std::string(e.what()).find("Frame.boxMinWorld is at offset 16 in GLSL, 0 in C++"),
              std::string::npos)
        << e.what();
  }
}

TEST(GpuPath, TwoRunsGiveIdenticalBytes) {
  for (const std::string technique : {"rays", "deep-shadow-map", "rays-cached"}) {
    std::vector<Override> o = {
        {"render.width", "64"}, {"render.height", "64"}, {"technique.name", technique}};
    if (techniqueTakes(technique, "shadow_volume_resolution"))
      o.push_back({"technique.shadow_volume_resolution", "[32,32,32]"});
    PreparedScene p = prepareScene(loadScene("builtin:synthetic", o));
    Image a, b;
    gpu::GpuFrameStats st;
    {
      gpu::GpuRenderer gpu;
      gpu.renderFrame(p, 0.0, a, st);
    }
    gpu::GpuRenderer gpu;  // a fresh context: nothing carried over
    gpu.renderFrame(p, 0.0, b, st);
    EXPECT_TRUE(imagesIdentical(a, b, "gpu_determinism_" + technique));
  }
}

TEST(GpuPath, WritesTheReferenceChannels) {
  PreparedScene p = smallScene("synthetic", "none", 32);
  RenderOptions opt;
  RenderStats cst;
  Image cpu = renderFrame(p, opt, cst);
  gpu::GpuRenderer gpu;
  Image img;
  gpu::GpuFrameStats st;
  gpu.renderFrame(p, 0.0, img, st);
  EXPECT_EQ(img.channels, cpu.channels);
  EXPECT_EQ(img.width, 32);
  EXPECT_EQ(img.height, 32);
  // A corner pixel misses the volume: background, no depth, shadow 1.
  EXPECT_EQ(img.at(0, 0, img.channelIndex("depth")), -1.0f);
  EXPECT_EQ(img.at(0, 0, img.channelIndex("shadow")), 1.0f);
  EXPECT_EQ(img.at(0, 0, 0), cpu.at(0, 0, 0));
}

TEST(GpuPath, R16fVolumeRendersCloseToTheFloatReference) {
  PreparedScene p = smallScene("cloud", "none", 48);
  RenderOptions opt;
  RenderStats cst;
  Image cpu = renderFrame(p, opt, cst);
  gpu::GpuOptions o;
  o.volumeFormat = gpu::VolumeFormat::R16F;
  gpu::GpuRenderer gpu(o);
  Image img;
  gpu::GpuFrameStats st;
  gpu.renderFrame(p, 0.0, img, st);
  double sum = 0, maxAbs = 0;
  size_t differing = 0;
  for (size_t i = 0; i < img.pixels.size(); i += img.channels.size()) {
    double d = std::abs(img.pixels[i] - cpu.pixels[i]);
    sum += d;
    maxAbs = std::max(maxAbs, d);
    differing += d > 0;
  }
  // Half precision moves intensities by up to 2^-11 relative: visible in the last bits, not more.
  EXPECT_GT(differing, 0u) << "R16F was not used";
  EXPECT_LT(sum / double(img.width * img.height), 2e-3);
  EXPECT_LT(maxAbs, 0.05);
}

TEST(GpuPath, TooManyDeepShadowLayersIsAnInputError) {
  PreparedScene p =
      prepareScene(loadScene("builtin:synthetic", {{"render.width", "16"},
                                                   {"render.height", "16"},
                                                   {"technique.name", "deep-shadow-map"},
                                                   {"technique.layers", "12"}}));
  gpu::GpuRenderer gpu;
  Image img;
  gpu::GpuFrameStats st;
  try {
    gpu.renderFrame(p, 0.0, img, st);
    FAIL() << "12 layers accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "technique.layers");
  }
}

TEST(GpuPath, CompilerLogsNameTheShaderFileAndLine) {
  // Mesa's "N:L(C):" and glslang's "ERROR: N:L:" forms; source N is shaderFiles()[N - 1].
  const auto& files = gpu::shaderFiles();
  int n = 0;
  for (size_t i = 0; i < files.size(); ++i)
    if (std::string(files[i].name) == "shadow_rays.glsl") n = int(i) + 1;
  ASSERT_GT(n, 0);
  std::string mesa = gpu::rewriteShaderLog(std::to_string(n) + ":17(5): error: `q' undeclared");
  EXPECT_EQ(mesa, "shaders/shadow_rays.glsl:17(5): error: `q' undeclared");
  std::string glslang = gpu::rewriteShaderLog("ERROR: 0:3: 'x' : undeclared identifier");
  EXPECT_EQ(glslang, "ERROR: <preamble>:3: 'x' : undeclared identifier");
}

TEST(GpuPath, AssembledStagesCarryLineDirectivesForEveryFile) {
  gpu::ProgramVariant v{gpu::ShaderPass::Raycast, Technique::Rays, false, gpu::ShaderFault::None};
  std::string src = gpu::assembleStage(v, gpu::ShaderStage::Fragment);
  EXPECT_EQ(src.rfind("#version 450 core\n", 0), 0u);
  for (const char* f : {"common.glsl", "shadow_rays.glsl", "raycaster.glsl"}) {
    int n = 0;
    for (size_t i = 0; i < gpu::shaderFiles().size(); ++i)
      if (std::string(gpu::shaderFiles()[i].name) == f) n = int(i) + 1;
    EXPECT_NE(src.find("#line 1 " + std::to_string(n) + "\n"), std::string::npos) << f;
  }
  // The shared constants come from the C++ values.
  EXPECT_NE(src.find("const float kSampleCountEpsilon = 9.99999975e-05;"), std::string::npos);
}

TEST(GpuPath, UnknownGlBackendIsAnInputError) {
  EXPECT_THROW(gpu::parseGlBackend("vulkan"), InputError);
  EXPECT_THROW(gpu::parseVolumeFormat("r8"), InputError);
}

class GpuCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = outputDir("gpu-cli/" +
                    std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
  }
  std::string dir;
};

TEST_F(GpuCli, RenderWithTheGpuBackendWritesTheSameFilesAsTheCpu) {
  std::string sets = " --set render.width=40 --set render.height=32 --set technique.name=rays";
  CliRun g = runCli("render builtin:synthetic --backend gpu -o " + dir + "/g.exr -o " + dir +
                    "/g.png" + sets);
  ASSERT_EQ(g.exitCode, 0) << g.output;
  CliRun c = runCli("render builtin:synthetic -o " + dir + "/c.exr" + sets);
  ASSERT_EQ(c.exitCode, 0) << c.output;
  Image gi = readImage(dir + "/g.exr"), ci = readImage(dir + "/c.exr");
  EXPECT_EQ(gi.channels, ci.channels);
  EXPECT_EQ(gi.width, 40);
  EXPECT_EQ(gi.height, 32);
  EXPECT_TRUE(std::filesystem::exists(dir + "/g.png"));
}

TEST_F(GpuCli, ParityWritesImagesAndExitsZeroWithinTolerance) {
  CliRun r = runCli(
      "parity builtin:synthetic --technique shadow-map --set render.width=48 "
      "--set render.height=48 --set technique.resolution=64 --out " +
      dir + " --json");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  for (const char* f : {"cpu.exr", "cpu.png", "gpu.exr", "gpu.png", "diff.png"})
    EXPECT_TRUE(std::filesystem::exists(dir + "/shadow-map/" + f)) << f;
  nlohmann::json j = nlohmann::json::parse(r.output.substr(r.output.find('[')));
  EXPECT_TRUE(j[0]["pass"].get<bool>());
}

TEST_F(GpuCli, ParityReadsTheToleranceBesideTheSceneAndRejectsUnknownKeys) {
  std::string scene = dir + "/s.json";
  std::ofstream(scene) << R"({"volume": {"builtin": "synthetic"},
    "render": {"width": 24, "height": 24}, "parity": {"max_abs": -1}})";
  CliRun r = runCli("parity " + scene + " --technique none --out " + dir);
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_NE(r.output.find("parity.max_abs"), std::string::npos) << r.output;
  std::ofstream(scene) << R"({"volume": {"builtin": "synthetic"},
    "render": {"width": 24, "height": 24}, "parity": {"max_abs": 0.01, "bogus": 1}})";
  r = runCli("parity " + scene + " --technique none --out " + dir);
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_NE(r.output.find("parity.bogus"), std::string::npos) << r.output;
  std::ofstream(scene) << R"({"volume": {"builtin": "synthetic"},
    "render": {"width": 24, "height": 24}, "parity": {"max_abs": 0.01}})";
  r = runCli("parity " + scene + " --technique none --out " + dir);
  EXPECT_EQ(r.exitCode, 0) << r.output;
}

TEST_F(GpuCli, ParityToleranceOverridesDecideTheExitCode) {
  // The CPU and llvmpipe agree to the bit on the built-ins: a planted difference in the
  // shaders' compositing, which a zero max_abs fails on.
  const std::string args =
      "parity builtin:synthetic --technique rays --set render.width=48 "
      "--set render.height=48 --shader-dir " +
      plantedShaderDir(dir) + " --out " + dir;
  CliRun r = runCli(args + " --set parity.max_abs=0");
  EXPECT_EQ(r.exitCode, 5) << r.output;
  EXPECT_NE(r.output.find("IMAGES DIFFER"), std::string::npos) << r.output;
  r = runCli(args + " --set parity.max_abs=-1");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_NE(r.output.find("parity.max_abs"), std::string::npos) << r.output;
}

TEST_F(GpuCli, ParityRejectsAnUnknownTechniqueAsBadInput) {
  CliRun r = runCli("parity builtin:synthetic --technique sparkles --out " + dir);
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_NE(r.output.find("sparkles"), std::string::npos) << r.output;
}

TEST_F(GpuCli, NoGlContextIsGpuPathFailedWithExitCodeFour) {
  // Mesa then offers GL 3.3 at most, so no 4.5 core context can be made.
  const std::string noGl45 = "MESA_GL_VERSION_OVERRIDE=3.3 ";
  CliRun r = runCli(
      "render builtin:synthetic --backend gpu --set render.width=16 "
      "--set render.height=16 -o " +
          dir + "/x.exr",
      noGl45);
  EXPECT_EQ(r.exitCode, 4) << r.output;
  EXPECT_NE(r.output.find("GPU path failed"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/x.exr"));
  r = runCli("parity builtin:synthetic --technique none --out " + dir, noGl45);
  EXPECT_EQ(r.exitCode, 4) << r.output;
  EXPECT_NE(r.output.find("GPU path failed"), std::string::npos) << r.output;
}

TEST_F(GpuCli, SizesOverTheGlContextsLimitsAreBadInputNamingTheKey) {
  // llvmpipe: GL_MAX_TEXTURE_SIZE 16384, GL_MAX_3D_TEXTURE_SIZE 2048. Without the check these
  // were GL errors after the upload (exit 4, no key named).
  const std::string small = " --set render.width=8 --set render.height=8 -o " + dir + "/g.exr";
  CliRun r = runCli(
      "render builtin:synthetic --backend gpu --set transfer_function.table_size=65536" + small);
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_NE(r.output.find("builtin:synthetic: transfer_function.table_size"), std::string::npos)
      << r.output;
  std::ofstream(dir + "/v_4096x2x2_uint8.raw", std::ios::binary)
      << std::string(4096 * 2 * 2, char(100));
  std::ofstream(dir + "/s.json") << R"({"volume": {"file": "v_4096x2x2_uint8.raw"}})";
  r = runCli("render " + dir + "/s.json --backend gpu" + small);
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_NE(r.output.find("s.json: volume: a volume axis of 4096"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/g.exr"));
  // The CPU renders both.
  EXPECT_EQ(runCli("render " + dir + "/s.json" + small).exitCode, 0);
}

// Appends `option` to the environment variable `name` for the lifetime of the object.
class ScopedEnvAppend {
 public:
  ScopedEnvAppend(const char* name, const std::string& option) : name_(name) {
    const char* v = std::getenv(name);
    had_ = v != nullptr;
    saved_ = had_ ? v : "";
    setenv(name, (saved_ + (saved_.empty() ? "" : ":") + option).c_str(), 1);
  }
  ~ScopedEnvAppend() {
    if (had_)
      setenv(name_, saved_.c_str(), 1);
    else
      unsetenv(name_);
  }

 private:
  const char* name_;
  bool had_ = false;
  std::string saved_;
};

TEST_F(GpuCli, EglEitherRendersOrSaysTheGpuPathFailed) {
  // This machine may have no GPU: then the EGL context fails with exit code 4 and one message.
  // Under the sanitizer pass, Mesa's EGL leaves 112 bytes from a driver module it has already
  // unloaded at exit, whose frames LeakSanitizer cannot name (so tools/lsan.supp cannot match
  // them); leak checking is off for this one child process (ASAN_OPTIONS carries
  // detect_leaks in the sanitizer pass).
  ScopedEnvAppend noLeakCheck("ASAN_OPTIONS", "detect_leaks=0");
  CliRun r = runCli(
      "render builtin:synthetic --backend gpu --gl egl --set render.width=16 "
      "--set render.height=16 -o " +
      dir + "/e.exr");
  if (r.exitCode == 0) {
    EXPECT_TRUE(std::filesystem::exists(dir + "/e.exr"));
  } else {
    EXPECT_EQ(r.exitCode, 4) << r.output;
    EXPECT_NE(r.output.find("GPU path failed"), std::string::npos) << r.output;
    EXPECT_FALSE(std::filesystem::exists(dir + "/e.exr"));
  }
}

}  // namespace
}  // namespace vs::test
