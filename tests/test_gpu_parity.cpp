// The GPU path against the CPU reference, pixel by pixel: every technique on every built-in at
// its default settings, at 64x64 and 96x96, within the scene's parity tolerance; every shading
// model and both classifications on every built-in (a covering design); and the oracle can
// fail: deliberately wrong shader variants are caught, with the stage named.
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <xmmintrin.h>

#include <atomic>
#include <set>

#include "frame/prepared_scene.h"
#include "parity.h"
#include "test_util.h"

namespace vs::test {
namespace {

using gpu::ShaderFault;

// The built-in at its default settings (maps, shadow volumes, steps) at `size` x `size`.
PreparedScene defaultScene(const std::string& scene, const std::string& technique, int size) {
  return prepareScene(loadScene("builtin:" + scene, {{"render.width", std::to_string(size)},
                                                     {"render.height", std::to_string(size)},
                                                     {"technique.name", technique}}));
}

// CI-sized: 96x96 pixels, 128^2 maps, 48^3 shadow volumes (llvmpipe on two cores).
PreparedScene ciScene(const std::string& scene, const std::string& technique,
                      std::vector<Override> extra = {}) {
  std::vector<Override> o = {
      {"render.width", "96"}, {"render.height", "96"}, {"technique.name", technique}};
  if (techniqueTakes(technique, "resolution")) o.push_back({"technique.resolution", "128"});
  if (techniqueTakes(technique, "shadow_volume_resolution"))
    o.push_back({"technique.shadow_volume_resolution", "[48,48,48]"});
  for (auto& e : extra) o.push_back(e);
  return prepareScene(loadScene("builtin:" + scene, o));
}

// On failure: the images and the heat map in the test-output folder, and the report.
::testing::AssertionResult withinTolerance(const gpu::ParityRun& run, const std::string& name) {
  if (run.report.pass()) return ::testing::AssertionSuccess();
  std::string dir = outputDir("parity/" + name);
  writeImage(dir + "/cpu.exr", run.cpu);
  writeImage(dir + "/gpu.exr", run.gpu);
  writeImage(dir + "/diff.png", gpu::differenceHeatMap(run.cpu, run.gpu, run.report, 1.0 / 255));
  return ::testing::AssertionFailure()
         << name << ": " << run.report.toJson().dump(2) << "\nimages in " << dir;
}

struct Case {
  std::string scene, technique;
  int size = 0;
};
void PrintTo(const Case& c, std::ostream* os) {
  *os << c.scene << " " << c.technique << " " << c.size;
}

class GpuParity : public ::testing::TestWithParam<Case> {};

TEST_P(GpuParity, EveryChannelWithinTheSceneTolerance) {
  const Case& c = GetParam();
  PreparedScene p = defaultScene(c.scene, c.technique, c.size);
  gpu::GpuRenderer gpu;
  gpu::ParityRun run = gpu::runParity(p, gpu, gpu::parityToleranceFor("builtin:" + c.scene), 1);
  EXPECT_TRUE(withinTolerance(run, c.scene + "_" + c.technique + "_" + std::to_string(c.size)));
  // The discrete events stay rare and the colour error near float rounding; a pixel whose ray
  // ends on a different mesh triangle (a tie on a shared edge: the rasterizer's rule against
  // Embree's) sees another facet's normal, so with such pixels only the error off the discrete
  // events is held to that.
  EXPECT_LT(run.report.worstAbs, 1e-3);
  EXPECT_LE(run.report.discrete.mesh, 3u);
  for (const auto& ch : run.report.channels) {
    if (run.report.discrete.mesh == 0 &&
        (ch.name == "R" || ch.name == "A" || ch.name == "shadow")) {
      EXPECT_LT(ch.maxAbs, 1e-3) << ch.name;
    }
  }
}

// Every built-in with every technique at its default settings, at two of the sizes of
// tools/parity-sizes (which adds 128 and 256: README, "Parity at every size"). `mixed` adds
// meshes (the camera and light-space mesh passes, mesh shadows in every technique); `balls` the
// longest feeler paths (on llvmpipe they need the feeler loops' eight samples an iteration,
// shaders/shadow_rays.glsl, to stay inside the driver's loop limit).
// `balls`' two feeler-cached techniques are left to tools/parity-sizes: a feeler per cell of a
// 128^3 shadow volume through its 256^3 volume costs minutes on each side whatever the image
// size (at 96x96, measured under load 25: 196 s CPU and 605 s llvmpipe for rays-opaque-cached,
// 246 s and 845 s for rays-cached; both within tolerance).
// The other scenes' feeler caches run at the first size only: their cost is the shadow volume's
// build (a feeler per cell, the same at every image size: engine's rays-cached 85 s of the
// matrix's 333 s at 64x64 on the 2-core machine), and the second size would repeat it.
constexpr int kTestedSizes[] = {64, 96};
bool feelerCached(const std::string& technique) {
  return technique == "rays-cached" || technique == "rays-opaque-cached";
}
bool tooDearForTheSuite(const std::string& scene, const std::string& technique, int size) {
  return feelerCached(technique) && (scene == "balls" || size != kTestedSizes[0]);
}
std::vector<Case> allCases() {
  std::vector<Case> out;
  for (int size : kTestedSizes)
    for (const char* scene : {"synthetic", "engine", "cloud", "mixed", "balls"})
      for (const std::string& t : knownTechniques())
        if (!tooDearForTheSuite(scene, t, size)) out.push_back({scene, t, size});
  return out;
}

INSTANTIATE_TEST_SUITE_P(BuiltinScenes, GpuParity, ::testing::ValuesIn(allCases()),
                         [](const ::testing::TestParamInfo<Case>& info) {
                           std::string n = info.param.scene + "_" + info.param.technique + "_" +
                                           std::to_string(info.param.size);
                           for (char& ch : n)
                             if (ch == '-') ch = '_';
                           return n;
                         });

// A wrong shader must fail the comparison and the localization must name its stage.
void expectCaught(const PreparedScene& p, ShaderFault fault, const std::string& stage) {
  gpu::GpuRenderer gpu;
  gpu::ParityRun run = gpu::runParity(p, gpu, gpu::ParityTolerance{}, 3, fault);
  EXPECT_FALSE(run.report.pass()) << "the wrong variant passed parity";
  ASSERT_FALSE(run.report.localized.empty());
  for (const auto& l : run.report.localized) {
    EXPECT_TRUE(l.found) << "pixel (" << l.px << ", " << l.py << "): " << l.detail;
    EXPECT_EQ(l.stage, stage) << "pixel (" << l.px << ", " << l.py << "): " << l.detail;
  }
}

// The light sweep's compute twin (one dispatch per slice, then the offset's gather): its cells
// and the frame within the default tolerances, at small sizes (llvmpipe's shader compiles are
// most of the time).
void expectSweepParity(const char* technique) {
  PreparedScene p = prepareScene(
      loadScene("builtin:synthetic", {{"render.width", "32"},
                                      {"render.height", "32"},
                                      {"technique.name", technique},
                                      {"technique.build", "sweep"},
                                      {"technique.shadow_volume_resolution", "[16,16,16]"}}));
  gpu::GpuRenderer gpu;
  gpu::ParityRun run = gpu::runParity(p, gpu, gpu::ParityTolerance{}, 1);
  EXPECT_TRUE(withinTolerance(run, std::string("synthetic_sweep_") + technique));
  bool sawVolume = false;
  for (const auto& d : run.report.shadowData)
    if (d.what == "shadow volume") {
      sawVolume = true;
      EXPECT_EQ(d.texels, size_t(16 * 16 * 16)) << technique;
      EXPECT_LT(d.maxAbs, 1e-5) << technique;
      EXPECT_LE(d.eventDiffers, d.texels / 1000) << technique;
    }
  EXPECT_TRUE(sawVolume) << technique << ": no shadow volume compared";
}

TEST(GpuParity, TheLightSweepComputePassHoldsToTheReferenceCells) {
  expectSweepParity("rays-cached");
}

// The feelers stop at `shadow_cutoff` on both sides (Frame.technique.z): a cutoff of 0.3 changes
// the CPU image (so a shader that ignored it would differ) and parity holds, for the per-sample
// feeler and the shadow volume's cell feelers.
TEST(GpuParity, AShadowCutoffStopsTheShadersFeelersWhereTheReferenceStops) {
  for (const char* technique : {"rays", "rays-cached"}) {
    auto scene = [&](const char* cutoff) {
      std::vector<Override> o = {{"render.width", "32"},
                                 {"render.height", "32"},
                                 {"technique.name", technique},
                                 {"technique.shadow_cutoff", cutoff}};
      if (techniqueTakes(technique, "shadow_volume_resolution"))
        o.push_back({"technique.shadow_volume_resolution", "[16,16,16]"});
      return prepareScene(loadScene("builtin:synthetic", o));
    };
    const PreparedScene whole = scene("0"), cut = scene("0.3");
    EXPECT_NE(renderPrepared(whole).pixels, renderPrepared(cut).pixels)
        << technique << ": the cutoff changed nothing the test could see";
    gpu::GpuRenderer gpu;
    gpu::ParityRun run = gpu::runParity(cut, gpu, gpu::ParityTolerance{}, 1);
    EXPECT_TRUE(withinTolerance(run, std::string("synthetic_cutoff_") + technique));
  }
}

// The light sweep's opaque cells are continuous (upstream bilinear value times the segment's
// 0/1 test, then the offset's gather), so parity compares them as values; the feelers' opaque
// cells stay threshold outcomes.
TEST(GpuParity, OnlyTheOpaqueFeelersCellsAreOutcomes) {
  EXPECT_TRUE(gpu::shadowVolumeCellsAreOutcomes(Technique::RaysOpaqueCached, "feelers"));
  EXPECT_FALSE(gpu::shadowVolumeCellsAreOutcomes(Technique::RaysOpaqueCached, "sweep"));
  EXPECT_FALSE(gpu::shadowVolumeCellsAreOutcomes(Technique::RaysCached, "feelers"));
  EXPECT_FALSE(gpu::shadowVolumeCellsAreOutcomes(Technique::DeepShadowMapCached, "feelers"));
}

// engine's opaque sweep at its default shadow volume (the volume's resolution): the CPU and GPU
// fields differ in some cells, only where float products approach the smallest normal (4.8e-35
// at most, measured; 1e-30 is far below any visible shadow and far above that noise). Counted
// as outcomes, those cells failed parity (3.37% of cells against 0.1% allowed).
TEST(GpuParity, TheOpaqueLightSweepOnEngineHoldsWithItsCellsComparedAsValues) {
  PreparedScene p =
      prepareScene(loadScene("builtin:engine", {{"render.width", "32"},
                                                {"render.height", "32"},
                                                {"technique.name", "rays-opaque-cached"},
                                                {"technique.build", "sweep"}}));
  gpu::GpuRenderer gpu;
  gpu::ParityRun run = gpu::runParity(p, gpu, gpu::ParityTolerance{}, 1);
  EXPECT_TRUE(withinTolerance(run, "engine_opaque_sweep"));
  bool sawVolume = false;
  for (const auto& d : run.report.shadowData)
    if (d.what == "shadow volume") {
      sawVolume = true;
      EXPECT_GT(d.differing, d.texels / 1000) << "the two fields no longer differ: the test "
                                                 "cannot tell values from outcomes";
      EXPECT_EQ(d.eventDiffers, 0u);
      EXPECT_LT(d.maxAbs, 1e-30);
    }
  EXPECT_TRUE(sawVolume) << "no shadow volume compared";
}

// The opaque twin (passes; left out of the suite's time budget: run with
// --gtest_also_run_disabled_tests).
TEST(GpuParity, DISABLED_TheOpaqueLightSweepComputePassHoldsToTheReferenceCells) {
  expectSweepParity("rays-opaque-cached");
}

TEST(ParityOracle, CatchesDroppedOpacityCorrectionAtThatStage) {
  // Post-classified: a pre-integrated segment's opacity comes corrected from its table.
  expectCaught(ciScene("synthetic", "rays", {{"transfer_function.preintegrated", "false"}}),
               ShaderFault::NoOpacityCorrection, "opacity correction");
}

TEST(ParityOracle, CatchesADeepShadowLayerOffByOneAtTheShadowLookup) {
  expectCaught(ciScene("synthetic", "deep-shadow-map"), ShaderFault::DeepShadowLayerOffByOne,
               "shadow lookup");
}

TEST(ParityOracle, CatchesAPcfKernelShiftedByATexelAtTheShadowLookup) {
  expectCaught(ciScene("synthetic", "shadow-map", {{"technique.pcf", "3"}}),
               ShaderFault::PcfShifted, "shadow lookup");
}

TEST(ParityOracle, CatchesAPlantedPixelLocalErrorOf1e4AtTheCompositing) {
  // One pixel 1e-4 off: under every per-image threshold (abs_error 1e-3, max_abs 1/255, the
  // mean), so only the noise envelope and the traces can see it.
  PreparedScene p = ciScene("synthetic", "none");
  expectCaught(p, ShaderFault::PixelLocalError, "compositing");
  gpu::GpuRenderer gpu;
  gpu::ParityRun run =
      gpu::runParity(p, gpu, gpu::ParityTolerance{}, 0, ShaderFault::PixelLocalError);
  EXPECT_LT(run.report.worstAbs, gpu::ParityTolerance{}.absError);
  EXPECT_GT(run.report.worstUlpsPerSample, gpu::ParityTolerance{}.noiseUlpsPerSample);
  EXPECT_EQ(run.report.noiseX, 48);
  EXPECT_EQ(run.report.noiseY, 48);
  for (const auto& ch : run.report.channels) EXPECT_EQ(ch.over, 0u) << ch.name;
  EXPECT_FALSE(run.report.pass());
}

TEST(ParityOracle, NamesAMarchCutShortByTheDriversLoopLimit) {
  // llvmpipe ends a shader invocation's loops after 65535 iterations in all; feelers 0.05
  // voxel apart through builtin:balls need more, so its marches stop with samples left.
  PreparedScene p = prepareScene(loadScene("builtin:balls", {{"render.width", "32"},
                                                             {"render.height", "32"},
                                                             {"technique.name", "rays"},
                                                             {"technique.feeler_step", "0.05"}}));
  gpu::GpuRenderer gpu;
  gpu::ParityRun run = gpu::runParity(p, gpu, gpu::ParityTolerance{}, 3);
  EXPECT_FALSE(run.report.pass());
  bool named = false;
  for (const auto& l : run.report.localized) named = named || l.stage == "march ended early";
  EXPECT_TRUE(named) << run.report.toJson().dump(2);
}

TEST(ParityOracle, NamesNoStageWhereTheTracesAgree) {
  // The centre pixel's march traced on both sides (the images themselves may be bitwise equal
  // since both run the same transcendentals, so no pixel is picked as the worst): samples
  // recorded, and no stage where they part.
  PreparedScene p = ciScene("engine", "deep-shadow-map");
  auto shadow = buildShadowState(p, makeRaycastSetup(p), ShadowMode::Discrete);
  gpu::GpuRenderer gpu;
  gpu::PixelTrace c = gpu::traceCpuPixel(p, *shadow, 0.0, 48, 48);
  gpu::PixelTrace g = gpu::toPixelTrace(gpu.tracePixel(p, 0.0, 48, 48));
  ASSERT_FALSE(c.samples.empty());
  EXPECT_EQ(c.samples.size(), g.samples.size());
  gpu::Localization l = gpu::compareTraces(c, g);
  EXPECT_FALSE(l.found) << l.stage << ": " << l.detail;
  EXPECT_GT(l.compared, 0);
}

TEST(ParityOracle, CpuTraceReproducesTheRenderedPixel) {
  // The trace reads the reference's own march: its last accumulated colour is the pixel's.
  PreparedScene p = ciScene("engine", "rays");
  RenderOptions opt;
  RenderStats st;
  Image img = renderFrame(p, opt, st);
  auto shadow = buildShadowState(p, makeRaycastSetup(p), ShadowMode::Discrete);
  gpu::PixelTrace t = gpu::traceCpuPixel(p, *shadow, 0.0, 48, 48);
  ASSERT_FALSE(t.samples.empty());
  EXPECT_EQ(t.samples.back().dst.a, img.at(48, 48, img.channelIndex("opacity")));
}

TEST(ParityOracle, FlushingDenormalsChangesNoReferencePixelOnTheBuiltins) {
  // The parity run renders the CPU side with FTZ/DAZ (as llvmpipe runs), every worker of its
  // arena included; on these scenes no value passes through the denormal range, so denormal
  // handling is not a source of difference (README).
  for (const char* scene : {"synthetic", "engine", "cloud"}) {
    PreparedScene p = ciScene(scene, "rays");
    RenderOptions opt;
    RenderStats st;
    Image plain = renderFrame(p, opt, st), flushed;
    {
      gpu::ScopedFlushDenormals ftz;
      tbb::task_arena arena;  // captures the FP settings for its workers
      std::atomic<int> withoutFtz{0};
      arena.execute([&] {
        tbb::parallel_for(0, 256, [&](int) {
          if ((_mm_getcsr() & 0x8040u) != 0x8040u) ++withoutFtz;
        });
        flushed = renderFrame(p, opt, st);
      });
      EXPECT_EQ(withoutFtz.load(), 0) << "an arena worker ran without FTZ/DAZ";
    }
    EXPECT_TRUE(imagesIdentical(flushed, plain, std::string("ftz_") + scene));
  }
}

// Each shading model on the GPU within the reference's tolerance, and the GPU honours the model:
// its single-scattering image is not its Phong image.
TEST(GpuParityShading, EachShadingModelHoldsToParityOnSynthetic) {
  std::vector<Image> gpuImages;
  for (const char* model : {"phong", "emission-absorption", "single-scattering"}) {
    PreparedScene p = ciScene("synthetic", "deep-shadow-map",
                              {{"render.width", "48"},
                               {"render.height", "48"},
                               {"shading.model", std::string("\"") + model + "\""},
                               {"shading.anisotropy", "0.6"}});
    gpu::GpuRenderer gpu;
    gpu::ParityRun run = gpu::runParity(p, gpu, gpu::parityToleranceFor("builtin:synthetic"), 1);
    EXPECT_TRUE(withinTolerance(run, std::string("synthetic_shading_") + model));
    EXPECT_LT(run.report.worstAbs, 1e-3) << model;
    gpuImages.push_back(run.gpu);
  }
  double largest = 0;
  for (size_t i = 0; i < gpuImages[0].pixels.size(); ++i)
    largest = std::max(largest, double(std::abs(gpuImages[0].pixels[i] - gpuImages[2].pixels[i])));
  EXPECT_GT(largest, 0.05);
}

// Pre-integration and each shading model on every built-in, by a covering design instead of
// the cross product (README, Parity, "Shading models and pre-integration on every built-in"):
// each scene runs each model with two techniques, one pre-integrated and one post-classified,
// the techniques rotating so that every technique meets every model and both classifications
// somewhere. The cross product is `tools/parity-sizes --models`.
// Small enough for the suite (llvmpipe's shader compiles are most of a run's time): the frame,
// the maps and the shadow volumes (the feeler caches' build is a feeler per cell).
constexpr int kSize = 16;
constexpr int kMapResolution = 32;
constexpr const char* kShadowVolume = "[8,8,8]";
constexpr int kTechniquesPerCell = 2;  // per (scene, model): one pre-integrated, one not
// Single scattering's g, forward on the even scenes and backward on the odd ones (g != 0: the
// Henyey-Greenstein path, not the isotropic constant).
constexpr double kForward = 0.6, kBackward = -0.4;

// balls third: its cells then hold techniques whose light paths are short at these sizes (its
// 256^3 volume makes feelers from every sample the dearest runs of the design).
const std::vector<std::string> kScenes = {"synthetic", "cloud", "balls", "engine", "mixed"};
const std::vector<std::string> kModels = {"phong", "emission-absorption", "single-scattering"};

struct ModelRun {
  std::string scene, model, technique;
  double anisotropy = 0;
  bool preintegrated = false;
};

// Scene s, model m, slot k: technique (6 s + 2 m + k) mod 8, so the 30 runs pass through the
// technique list almost four times and (with 8 and 6 both even) each technique lands on every
// model; pre-integrated where k + s is even, so each (scene, model) cell and each technique has
// both classifications.
std::vector<ModelRun> design() {
  const std::vector<std::string>& techniques = knownTechniques();
  std::vector<ModelRun> out;
  for (size_t s = 0; s < kScenes.size(); ++s)
    for (size_t m = 0; m < kModels.size(); ++m)
      for (size_t k = 0; k < size_t(kTechniquesPerCell); ++k) {
        const size_t j = (s * kModels.size() + m) * kTechniquesPerCell + k;
        out.push_back({kScenes[s], kModels[m], techniques[j % techniques.size()],
                       s % 2 == 0 ? kForward : kBackward, (k + s) % 2 == 0});
      }
  return out;
}

std::vector<Override> overridesOf(const ModelRun& r) {
  std::vector<Override> o = {
      {"render.width", std::to_string(kSize)},
      {"render.height", std::to_string(kSize)},
      {"technique.name", r.technique},
      {"shading.model", "\"" + r.model + "\""},
      {"shading.anisotropy", std::to_string(r.anisotropy)},
      {"transfer_function.preintegrated", r.preintegrated ? "true" : "false"}};
  if (techniqueTakes(r.technique, "resolution"))
    o.push_back({"technique.resolution", std::to_string(kMapResolution)});
  if (techniqueTakes(r.technique, "shadow_volume_resolution"))
    o.push_back({"technique.shadow_volume_resolution", kShadowVolume});
  return o;
}

std::string nameOf(const ModelRun& r) {
  return r.scene + "_" + r.model + "_" + r.technique + (r.preintegrated ? "_preint" : "_post");
}

TEST(GpuParityModelsDesign, EveryTechniqueMeetsEveryModelAndBothClassifications) {
  std::set<std::pair<std::string, std::string>> techniqueModel, techniqueClass, sceneModelClass;
  for (const ModelRun& r : design()) {
    techniqueModel.insert({r.technique, r.model});
    techniqueClass.insert({r.technique, r.preintegrated ? "pre" : "post"});
    sceneModelClass.insert({r.scene + "/" + r.model, r.preintegrated ? "pre" : "post"});
  }
  const size_t t = knownTechniques().size();
  EXPECT_EQ(techniqueModel.size(), t * kModels.size());
  EXPECT_EQ(techniqueClass.size(), t * 2);
  EXPECT_EQ(sceneModelClass.size(), kScenes.size() * kModels.size() * 2);
}

class GpuParityModels : public ::testing::TestWithParam<std::string> {};

// One scene's runs share its prepared volume (the built-ins' procedural volumes and balls'
// 256^3 cost more to make than to render at 32^2) and one GL context; each run swaps in its
// scene and rebuilds the pre-integrated table where the classification changes (so the volume
// is cropped to its content only: the transfer crop holds for one classification and tau).
TEST_P(GpuParityModels, EachModelAndClassificationWithinTheSceneTolerance) {
  std::vector<ModelRun> runs;
  for (const ModelRun& r : design())
    if (r.scene == GetParam()) runs.push_back(r);
  ASSERT_EQ(runs.size(), kModels.size() * kTechniquesPerCell);
  const std::string scene = "builtin:" + GetParam();
  PreparedScene p = prepareScene(loadScene(scene, overridesOf(runs[0])), CropTo::Content);
  gpu::GpuRenderer gpu;
  for (const ModelRun& r : runs) {
    p.scene = loadScene(scene, overridesOf(r));
    refreshPreintegratedTable(p);
    ASSERT_EQ(p.preint.valid(), r.preintegrated) << nameOf(r);
    gpu::ParityRun run = gpu::runParity(p, gpu, gpu::parityToleranceFor(scene), 1);
    EXPECT_TRUE(withinTolerance(run, nameOf(r)));
    EXPECT_LT(run.report.worstAbs, 1e-3) << nameOf(r);
  }
}

INSTANTIATE_TEST_SUITE_P(BuiltinScenes, GpuParityModels, ::testing::ValuesIn(kScenes),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           return info.param;
                         });

}  // namespace
}  // namespace vs::test
