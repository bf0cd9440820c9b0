// Bad input found by probing the tool as an adversary would: outputs committed together, numbers
// that overflow, duplicate keys, buffers too large for memory, one exit-code scheme across the
// commands, and messages that name the scene file.
#include <cstdio>
#include <fstream>
#include <sstream>

#include "base/atomic_file.h"
#include "base/error.h"
#include "frame/memory_budget.h"
#include "planted_shaders.h"
#include "test_util.h"

namespace vs::test {
namespace {

namespace fs = std::filesystem;

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void writeFile(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// A fresh folder per test, and a 32^3 uint8 volume of a ball (a real render's input) in it.
class InputErrors : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = outputDir("input_errors/" +
                    std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  std::string ballScene(const std::string& extra = "") {
    constexpr int kSide = 32;
    std::string bytes(size_t(kSide) * kSide * kSide, '\0');
    for (int z = 0; z < kSide; ++z)
      for (int y = 0; y < kSide; ++y)
        for (int x = 0; x < kSide; ++x) {
          const double r = std::hypot(x - 15.5, std::hypot(y - 15.5, z - 15.5));
          bytes[size_t(x) + kSide * (size_t(y) + kSide * size_t(z))] = r < 12 ? char(200) : 0;
        }
    writeFile(dir + "/ball_32x32x32_uint8.raw", bytes);
    const std::string scene = dir + "/ball.json";
    writeFile(scene, R"({"volume": {"file": "ball_32x32x32_uint8.raw"},
      "render": {"width": 64, "height": 64})" +
                         extra + "}");
    return scene;
  }
  // No temporary output was left behind in the folder.
  void expectNoTemporaries() {
    for (const auto& e : fs::directory_iterator(dir))
      EXPECT_FALSE(contains(e.path().filename().string(), ".tmp")) << e.path();
  }
  std::string dir;
};

// ---- 1. outputs committed together ------------------------------------------------------

TEST_F(InputErrors, AnExistingFirstOutputSurvivesAFailingSecondOne) {
  // As root, /proc passes the writability check (access() grants root everything) but no file
  // can be created there, so the second write fails after the first one was written.
  const std::string first = dir + "/a.exr";
  writeFile(first, "previous image");
  CliRun r = runCli("render builtin:synthetic --set render.width=16 --set render.height=16 -o " +
                    first + " -o /proc/volshadow-b.png");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_TRUE(contains(r.output, "/proc/volshadow-b.png")) << r.output;
  EXPECT_EQ(readFile(first), "previous image");
  expectNoTemporaries();
}

TEST_F(InputErrors, NoFrameOutputIsRenamedUntilEveryFrameIsWritten) {
  const std::string first = dir + "/a_0000.exr";
  writeFile(first, "previous frame");
  CliRun r = runCli(
      "render builtin:synthetic --set render.width=16 --set render.height=16 "
      "--frames 2 -o " +
      dir + "/a.exr -o /proc/volshadow-b.png");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_EQ(readFile(first), "previous frame");
  EXPECT_FALSE(fs::exists(dir + "/a_0001.exr"));
  expectNoTemporaries();
}

TEST_F(InputErrors, AnOutputBatchRenamesNothingUnlessCommitted) {
  const std::string a = dir + "/a.txt", b = dir + "/b.txt";
  writeFile(a, "old a");
  {
    OutputBatch batch;
    writeFile(batch.add(a).tempPath(), "new a");
    writeFile(batch.add(b).tempPath(), "new b");
  }  // destroyed without commit: a write failed
  EXPECT_EQ(readFile(a), "old a");
  EXPECT_FALSE(fs::exists(b));
  expectNoTemporaries();
  OutputBatch batch;
  writeFile(batch.add(a).tempPath(), "new a");
  writeFile(batch.add(b).tempPath(), "new b");
  batch.commit();
  EXPECT_EQ(readFile(a), "new a");
  EXPECT_EQ(readFile(b), "new b");
  expectNoTemporaries();
}

TEST_F(InputErrors, TheSameOutputTwiceIsRejected) {
  CliRun r = runCli("render builtin:synthetic --set render.width=16 -o " + dir + "/x.png -o " +
                    dir + "/./x.png");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_TRUE(contains(r.output, "given twice")) << r.output;
  EXPECT_FALSE(fs::exists(dir + "/x.png"));
}

TEST_F(InputErrors, DemoCommitsEveryImageOrNone) {
  // The first scene (synthetic, 128^3: 8 MiB of voxels) fits a 32 MiB budget and is written;
  // the second (balls, 256^3: 64 MiB) does not: then no image of any scene appears.
  CliRun r = runCli("demo --out " + dir +
                    " --set render.width=8 --set render.height=8 --memory-limit 32M");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_TRUE(contains(r.output, "builtin:balls: volume")) << r.output;
  EXPECT_TRUE(fs::is_empty(dir)) << r.output;
}

// ---- 2. numbers that overflow -----------------------------------------------------------

TEST_F(InputErrors, AnOverflowingNumberInTheSceneFileNamesFileAndField) {
  const std::string scene = dir + "/s.json";
  writeFile(scene, R"({"volume": {"builtin": "synthetic"}, "render": {"width": 1e999}})");
  CliRun r = runCli("render " + scene + " -o " + dir + "/x.png");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_TRUE(contains(r.output, scene + ": render.width")) << r.output;
  EXPECT_TRUE(contains(r.output, "1e999")) << r.output;
  writeFile(scene,
            R"({"volume": {"builtin": "synthetic"}, "light": {"direction": [0, -1e999, 1]}})");
  r = runCli("render " + scene + " -o " + dir + "/x.png");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_TRUE(contains(r.output, scene + ": light.direction[1]")) << r.output;
}

TEST_F(InputErrors, AnOverflowingNumberInSetNamesTheFlag) {
  CliRun r = runCli("render builtin:synthetic --set render.step=1e999 -o " + dir + "/x.png");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_TRUE(contains(r.output, "<command line>: --set render.step")) << r.output;
  r = runCli("render builtin:synthetic --set light.direction=1,1e999,0 -o " + dir + "/x.png");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_TRUE(contains(r.output, "--set light.direction")) << r.output;
  r = runCli("info builtin:synthetic --set render.width=-1e400");
  EXPECT_EQ(r.exitCode, 1) << r.output;
}

// ---- 3. duplicate keys ------------------------------------------------------------------

TEST_F(InputErrors, DuplicateKeysInTheSceneFileAreRejectedAtAnyDepth) {
  const std::string scene = dir + "/s.json";
  const std::pair<const char*, const char*> cases[] = {
      {R"({"volume": {"builtin": "synthetic"}, "volume": {"builtin": "cloud"}})", "volume"},
      {R"({"volume": {"builtin": "synthetic"}, "render": {"width": 8, "width": 16}})",
       "render.width"},
      {R"({"volume": {"builtin": "synthetic"},
           "meshes": [{"builtin": "box"}, {"builtin": "plane", "scale": 2, "scale": 3}]})",
       "meshes[1].scale"},
  };
  for (const auto& [text, field] : cases) {
    writeFile(scene, text);
    CliRun r = runCli("info " + scene);
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_TRUE(contains(r.output, scene + ": " + field + ": duplicate key")) << r.output;
  }
}

// ---- 4. the up-front memory check -------------------------------------------------------

TEST_F(InputErrors, ManyDeepShadowLayersAreRefusedBeforeAllocating) {
  // 512^2 texels x 4096 layers x 8 bytes = 8 GiB, over a 1 GiB budget.
  const std::string scene = ballScene();
  CliRun r = runCli("render " + scene +
                    " --set technique.name=deep-shadow-map --set technique.layers=4096 "
                    "--memory-limit 1G -o " +
                    dir + "/x.exr");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_TRUE(contains(r.output, scene + ": technique.layers")) << r.output;
  EXPECT_TRUE(contains(r.output, "8.00 GiB for the deep shadow map")) << r.output;
  EXPECT_TRUE(contains(r.output, "memory limit of 1.00 GiB")) << r.output;
  EXPECT_FALSE(fs::exists(dir + "/x.exr"));
  // The same render with 8 layers is within the budget.
  r = runCli("render " + scene +
             " --set technique.name=deep-shadow-map --set technique.layers=8 "
             "--set technique.resolution=64 --memory-limit 1G -o " +
             dir + "/x.exr");
  EXPECT_EQ(r.exitCode, 0) << r.output;
}

TEST_F(InputErrors, AHugeShadowVolumeIsRefusedWithItsKey) {
  // 2048^3 cells x 4 bytes = 32 GiB.
  const std::string scene = ballScene();
  CliRun r = runCli("render " + scene +
                    " --set technique.name=rays-cached "
                    "--set technique.shadow_volume_resolution=2048,2048,2048 --memory-limit 16G "
                    "-o " +
                    dir + "/x.exr");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_TRUE(contains(r.output, "technique.shadow_volume_resolution")) << r.output;
  EXPECT_TRUE(contains(r.output, "32.00 GiB")) << r.output;
}

TEST_F(InputErrors, AHugeDeepShadowMapIsRefusedUnderTheDefaultBudget) {
  // 8192^2 texels x 4096 layers x 8 bytes = 2 TiB: over half of any machine's memory here.
  const std::string scene = ballScene();
  CliRun r = runCli("render " + scene +
                    " --set technique.name=deep-shadow-map --set technique.layers=4096 "
                    "--set technique.resolution=8192 -o " +
                    dir + "/x.exr");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_TRUE(contains(r.output, "technique.layers")) << r.output;
  EXPECT_TRUE(contains(r.output, "half the physical memory")) << r.output;
}

TEST_F(InputErrors, AVolumeOverTheBudgetIsRefusedBeforeItIsRead) {
  // 64^3 voxels x 12 bytes at the peak of loading = 3 MiB, over a 1 MiB budget.
  writeFile(dir + "/v_64x64x64_uint8.raw", std::string(64 * 64 * 64, '\x10'));
  writeFile(dir + "/s.json", R"({"volume": {"file": "v_64x64x64_uint8.raw"}})");
  CliRun r = runCli("info " + dir + "/s.json --memory-limit 1M");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_TRUE(contains(r.output, "volume.dims")) << r.output;
  EXPECT_TRUE(contains(r.output, "3.00 MiB")) << r.output;
  EXPECT_EQ(runCli("info " + dir + "/s.json --memory-limit 4M").exitCode, 0);
}

TEST_F(InputErrors, EveryRenderingCommandTakesAMemoryLimit) {
  for (const char* cmd : {"render builtin:synthetic -o x.exr", "info builtin:synthetic", "demo",
                          "bench", "bench-techniques", "parity builtin:synthetic", "bench-gpu"}) {
    CliRun r = runCli(std::string(cmd) + " --memory-limit lots");
    EXPECT_EQ(r.exitCode, 1) << cmd << ": " << r.output;
    EXPECT_TRUE(contains(r.output, "--memory-limit: 'lots' is not a size")) << r.output;
  }
}

TEST(MemorySize, ParsesUnitsAsPowersOf1024) {
  const auto parse = [](const std::string& t) { return parseMemorySize(t, "f", "--memory-limit"); };
  EXPECT_EQ(parse("2G"), uint64_t(2) << 30);
  EXPECT_EQ(parse("512M"), uint64_t(512) << 20);
  EXPECT_EQ(parse("64k"), uint64_t(64) << 10);
  EXPECT_EQ(parse("1.5G"), uint64_t(3) << 29);
  EXPECT_EQ(parse("2GiB"), uint64_t(2) << 30);
  EXPECT_EQ(parse("3TB"), uint64_t(3) << 40);
  EXPECT_EQ(parse("1000"), 1000u);
  for (const char* bad : {"", "G", "lots", "0", "-1G", "2X", "2GG", "1e30T"})
    EXPECT_THROW(parse(bad), InputError) << bad;
}

TEST(MemoryBudget, RefusesExactlyAboveTheLimitAndNamesTheLargestItem) {
  const std::vector<MemoryItem> items = {{"a", "small", 100}, {"b", "large", 900}};
  EXPECT_NO_THROW(checkMemory(items, "s.json", 1000));
  try {
    checkMemory(items, "s.json", 999);
    ADD_FAILURE() << "not refused";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "s.json");
    EXPECT_EQ(e.field(), "b");
  }
}

TEST(MemoryBudget, EstimatesAreTheBuffersClosedFormSizes) {
  Scene s;
  s.render.width = 64;
  s.render.height = 32;
  s.technique.name = "deep-shadow-map-cached";
  s.technique.mapResolution = 100;
  s.technique.layers = 5;
  s.technique.shadowVolumeResolution = glm::ivec3(10, 20, 30);
  const auto items = estimateRenderMemory(s, glm::ivec3(8, 8, 16), false);
  const auto bytesOf = [&](const std::string& key) {
    uint64_t b = 0;
    for (const auto& i : items)
      if (i.key == key) b += i.bytes;
    return b;
  };
  // (distance, alpha) floats per layer plus a 16-bit count and its 32-bit word, per texel.
  EXPECT_EQ(bytesOf("technique.layers"), 100u * 100u * (5u * 8u + 2u + 4u));
  EXPECT_EQ(bytesOf("technique.shadow_volume_resolution"), 10u * 20u * 30u * 4u);
  // 11 float channels, the frame and a copy while writing.
  EXPECT_EQ(bytesOf("render.width"), 64u * 32u * 11u * 4u * 2u);
  // Windowed floats, and per 8^3 block of the empty-space grid a byte, its 32-bit word and two
  // floats of value range.
  EXPECT_EQ(bytesOf("volume"), 8u * 8u * 16u * 4u + (8u * 8u * 16u / 512u + 1u) * (1u + 4u + 8u));
  // Exact mode builds no shadow data.
  EXPECT_EQ(estimateRenderMemory(s, glm::ivec3(8, 8, 16), true).size(), items.size() - 2);
}

TEST(MemoryBudget, DefaultIsHalfThePhysicalMemory) {
  // /proc/meminfo's MemTotal is the kernel's own count, an oracle independent of sysconf; a
  // container's cgroup limit may only lower the figure.
  std::ifstream meminfo("/proc/meminfo");
  std::string label;
  uint64_t totalKiB = 0;
  meminfo >> label >> totalKiB;
  ASSERT_EQ(label, "MemTotal:");
  const uint64_t phys = physicalMemoryBytes();
  ASSERT_GT(phys, 0u);
  EXPECT_LE(phys, totalKiB * 1024);
  EXPECT_EQ(defaultMemoryBudget(), phys / 2);
  EXPECT_EQ(memoryLimitBytes(), defaultMemoryBudget());  // nothing set in this process
}

// ---- 5. exit codes: one scheme ----------------------------------------------------------

TEST_F(InputErrors, RenderExitCodes) {
  EXPECT_EQ(runCli("render builtin:synthetic --set render.width=8 --set render.height=8 -o " + dir +
                   "/x.exr")
                .exitCode,
            0);
  EXPECT_EQ(runCli("render builtin:nothing -o " + dir + "/x.exr").exitCode, 1);
  EXPECT_EQ(runCli("render builtin:synthetic").exitCode, 2);
  CliRun r =
      runCli("render builtin:synthetic --backend gpu --set render.width=8 -o " + dir + "/y.exr",
             "MESA_GL_VERSION_OVERRIDE=3.3 ");
  EXPECT_EQ(r.exitCode, 4) << r.output;
}

TEST_F(InputErrors, InfoScenesDemoAndBenchExitCodes) {
  EXPECT_EQ(runCli("info builtin:synthetic").exitCode, 0);
  EXPECT_EQ(runCli("info builtin:synthetic --set render.widht=3").exitCode, 1);
  EXPECT_EQ(runCli("info").exitCode, 2);
  EXPECT_EQ(runCli("scenes").exitCode, 0);
  EXPECT_EQ(runCli("scenes --bogus").exitCode, 2);
  EXPECT_EQ(runCli("demo --out " + dir + " --set render.step=-1").exitCode, 1);
  EXPECT_EQ(runCli("demo --frobnicate").exitCode, 2);
  EXPECT_EQ(runCli("bench builtin:synthetic --frames 1 --set render.width=8 --set "
                   "render.height=8")
                .exitCode,
            0);
  EXPECT_EQ(runCli("bench builtin:nothing").exitCode, 1);
  EXPECT_EQ(runCli("bench --frames 0").exitCode, 2);
  EXPECT_EQ(runCli("bench-techniques builtin:nothing").exitCode, 1);
  EXPECT_EQ(runCli("bench-techniques --rc-frames x").exitCode, 2);
}

TEST_F(InputErrors, GpuCommandsExitCodes) {
  const std::string noGl45 = "MESA_GL_VERSION_OVERRIDE=3.3 ";
  const std::string small = " --set render.width=16 --set render.height=16";
  EXPECT_EQ(runCli("parity builtin:synthetic --technique none --out " + dir + small).exitCode, 0);
  EXPECT_EQ(runCli("parity builtin:nothing --out " + dir).exitCode, 1);
  EXPECT_EQ(runCli("parity").exitCode, 2);
  EXPECT_EQ(
      runCli("parity builtin:synthetic --technique none --out " + dir + small, noGl45).exitCode, 4);
  // A planted difference in the shaders (the CPU and llvmpipe agree to the bit on the
  // built-ins): a zero max_abs fails on it.
  CliRun r =
      runCli("parity builtin:synthetic --technique rays --set parity.max_abs=0 --out " + dir +
             " --set render.width=48 --set render.height=48 --shader-dir " + plantedShaderDir(dir));
  EXPECT_EQ(r.exitCode, 5) << r.output;
  EXPECT_EQ(runCli("bench-gpu builtin:nothing --technique none").exitCode, 1);
  EXPECT_EQ(runCli("bench-gpu --frames 0").exitCode, 2);
  EXPECT_EQ(
      runCli("bench-gpu builtin:synthetic --technique none --frames 1" + small, noGl45).exitCode,
      4);
  EXPECT_EQ(runCli("shaders --out " + dir + "/sh").exitCode, 0);
  EXPECT_EQ(runCli("shaders --out /proc/volshadow-shaders").exitCode, 1);
  EXPECT_EQ(runCli("shaders").exitCode, 2);
  EXPECT_EQ(runCli("shaders --out " + dir + "/sh --compile", noGl45).exitCode, 4);
}

// ---- 6. messages name the scene file ----------------------------------------------------

TEST_F(InputErrors, GeometryErrorsNameTheSceneFile) {
  const std::string scene = dir + "/s.json";
  writeFile(scene, R"({"volume": {"builtin": "synthetic"}, "render": {"width": 8, "height": 8},
    "camera": {"position": [0, 300, 0], "up": [0, 1, 0]}})");
  CliRun r = runCli("render " + scene + " -o " + dir + "/x.exr");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_TRUE(contains(r.output, scene + ": camera.up: is parallel")) << r.output;
  EXPECT_FALSE(contains(r.output, "<input>")) << r.output;
  writeFile(scene, R"({"volume": {"builtin": "synthetic"}, "render": {"width": 8, "height": 8},
    "light": {"type": "point", "position": [0, 0, 0]}, "technique": {"name": "shadow-map"}})");
  for (const char* backend : {"cpu", "gpu"}) {
    r = runCli("render " + scene + " --backend " + backend + " -o " + dir + "/x.exr");
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_TRUE(contains(r.output, scene + ": light.position")) << r.output;
  }
  r = runCli("parity " + scene + " --out " + dir + " --technique shadow-map");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_TRUE(contains(r.output, scene + ": light.position")) << r.output;
}

TEST_F(InputErrors, AnUnknownParityTechniqueNamesTheFlag) {
  CliRun r = runCli("parity builtin:synthetic --technique sparkles --out " + dir);
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_TRUE(contains(r.output, "<command line>: --technique: unknown technique 'sparkles'"))
      << r.output;
}

TEST_F(InputErrors, ADirectoryGivenAsTheSceneSaysSo) {
  for (const char* cmd : {"render %s -o x.exr", "info %s", "parity %s"}) {
    char line[512];
    std::snprintf(line, sizeof line, cmd, dir.c_str());
    CliRun r = runCli(line);
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_TRUE(contains(r.output, dir + ": is a directory")) << r.output;
    EXPECT_FALSE(contains(r.output, "malformed")) << r.output;
  }
}

TEST_F(InputErrors, RangeMessagesAgreeWithTheCheck) {
  const std::string scene = dir + "/s.json";
  writeFile(dir + "/v.raw", "");
  for (const char* dims : {"[0, 4, 4]", "[20000, 4, 4]"}) {
    writeFile(scene, std::string(R"({"volume": {"file": "v.raw", "type": "uint8", "dims": )") +
                         dims + "}}");
    CliRun r = runCli("info " + scene);
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_TRUE(contains(r.output, scene + ": volume.dims")) << r.output;
    EXPECT_TRUE(contains(r.output, "out of range [1, 16384]")) << r.output;
  }
}

}  // namespace
}  // namespace vs::test
