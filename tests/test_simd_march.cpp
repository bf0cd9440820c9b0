// The SIMD march (reference/simd/simd_march.h) gives every bit of the scalar march: every channel
// of every pixel and the march's counters, on every built-in scene and technique, under each
// shading model and light type, at every instruction set Highway compiled and this processor
// runs (SSE4, AVX2, AVX-512); pre-integration takes the scalar path and the plan says so.
#include <cmath>
#include <random>
#include <string>

#include "frame/render_plan.h"
#include "frame/shadow_technique.h"
#include "simd/simd_march.h"
#include "techniques/technique_table.h"
#include "test_util.h"

namespace vs::test {
namespace {

constexpr int kPixels = 16;             // image side: every built-in at 16x16
constexpr int kMapTexels = 32;          // the maps' side, small enough to build at once
constexpr int kShadowVolumeCells = 16;  // the shadow volumes' side
constexpr const char* kBuiltins[] = {"synthetic", "cloud", "engine", "balls", "mixed"};

// A shaded ball (intensity 1 at its centre, 0 beyond 0.3 of the box) under a ramp from alpha 0,
// so the corner blocks are empty, in front of a mesh wall it shadows: every path of the march
// (jumps, fetches, shading, termination, mesh stops) on a 32^3 volume that renders at once.
constexpr int kBallVoxels = 32;
PreparedScene litBallBeforeAWall(bool wall = true) {
  const ivec3 dims(kBallVoxels);
  RawGrid grid = makeGrid(dims, [&](int x, int y, int z) {
    const glm::dvec3 c = glm::dvec3(dims) * 0.5;
    const double r = glm::length((glm::dvec3(x, y, z) + 0.5 - c) / glm::dvec3(dims));
    return float(std::max(0.0, 1.0 - r / 0.3));
  });
  Scene s = headOnScene(0.0, kPixels);
  s.camera.orthoWidth = 48.0;  // world units: rays through the empty corners too
  s.shading.enabled = true;
  s.shading.specular = 0.4;
  s.render.terminationOpacity = 0.9;  // some rays end early
  s.transfer.keys = {{0.0, {1, 1, 1, 0.0}}, {0.5, {1, 0.6, 0.3, 0.5}}, {1.0, {1, 1, 1, 0.95}}};
  s.light.direction = glm::dvec3(0.3, 0.5, 0.8);
  MeshDesc wallMesh;
  wallMesh.builtin = "plane";
  wallMesh.rotateDeg = glm::dvec3(90, 0, 0);  // the plane's normal +y to +z
  wallMesh.translate = glm::dvec3(0, 0, -20);
  wallMesh.scale = glm::dvec3(40);
  if (wall) s.meshes.push_back(wallMesh);
  s.technique.mapResolution = kMapTexels;
  s.technique.shadowVolumeResolution = ivec3(kShadowVolumeCells);
  // Every technique renders this one prepared volume: cropped to its content only.
  return prepareScene(s, grid, CropTo::Content);
}

PreparedScene smallBuiltin(const std::string& name, bool preintegrated) {
  Scene s = loadScene("builtin:" + name, {{"render.width", std::to_string(kPixels)},
                                          {"render.height", std::to_string(kPixels)},
                                          {"render.tile_size", "8"}});
  s.technique.mapResolution = kMapTexels;
  s.technique.shadowVolumeResolution = ivec3(kShadowVolumeCells);
  s.transfer.preintegrated = preintegrated;
  // Every technique renders this one prepared volume: cropped to its content only.
  return prepareScene(s, CropTo::Content);
}

struct Frame {
  Image image;
  RenderStats stats;
};

Frame renderWith(PreparedScene p, bool simd) {
  p.scene.render.simd = simd;
  Frame f;
  f.image = renderPrepared(p, ShadowMode::Discrete, 0, &f.stats);
  return f;
}

::testing::AssertionResult sameCounters(const RenderStats& a, const RenderStats& b) {
  if (a.samplesEvaluated == b.samplesEvaluated && a.samplesSkipped == b.samplesSkipped &&
      a.samplesShaded == b.samplesShaded && a.meshHits == b.meshHits &&
      a.feelerSkippedInFrame == b.feelerSkippedInFrame)
    return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "counters evaluated/skipped/shaded/mesh hits/feeler samples jumped "
         << a.samplesEvaluated << "/" << a.samplesSkipped << "/" << a.samplesShaded << "/"
         << a.meshHits << "/" << a.feelerSkippedInFrame << " against " << b.samplesEvaluated << "/"
         << b.samplesSkipped << "/" << b.samplesShaded << "/" << b.meshHits << "/"
         << b.feelerSkippedInFrame;
}

// The scalar frame against the SIMD frame at every target; the plan names the path that ran.
void expectSimdMatchesScalar(const PreparedScene& p, const std::string& name) {
  const Frame scalar = renderWith(p, false);
  ASSERT_FALSE(scalar.stats.plan.simdMarch) << name;
  ASSERT_GT(scalar.stats.samplesShaded, 0u) << name << ": nothing shaded, the test is vacuous";
  for (int64_t target : simdTargets()) {
    forceSimdTarget(target);
    const std::string label = name + "_" + simdTargetName(target);
    const Frame simd = renderWith(p, true);
    EXPECT_TRUE(simd.stats.plan.simdMarch)
        << label << ": " << simd.stats.plan.stage("primary_march")->reason;
    EXPECT_EQ(simdTargetName(), simdTargetName(target)) << label;
    EXPECT_TRUE(imagesIdentical(simd.image, scalar.image, label));
    EXPECT_TRUE(sameCounters(simd.stats, scalar.stats)) << label;
  }
  forceSimdTarget(0);
}

class SimdMarchOnBuiltin : public ::testing::TestWithParam<const char*> {};

// Every built-in with every technique (smallBuiltin: 16x16), post-classified and pre-integrated,
// at every target: about 8 s per classification in the Release pass on two cores. The sanitizer
// pass leaves it out: SimdMarch.* run the same code there.
void expectEveryTechniqueMatches(const std::string& name, bool preintegrated) {
  PreparedScene p = smallBuiltin(name, preintegrated);
  for (const TechniqueInfo& row : kTechniques) {
    p.scene.technique.name = std::string(row.name);
    expectSimdMatchesScalar(p, name + (preintegrated ? "_preint_" : "_") + std::string(row.name));
  }
}

TEST_P(SimdMarchOnBuiltin, EveryTechniqueMatchesTheScalarMarchBitForBit) {
  expectEveryTechniqueMatches(GetParam(), false);
}

TEST_P(SimdMarchOnBuiltin, EveryTechniquePreIntegratedMatchesTheScalarMarchBitForBit) {
  expectEveryTechniqueMatches(GetParam(), true);
}

INSTANTIATE_TEST_SUITE_P(Builtins, SimdMarchOnBuiltin, ::testing::ValuesIn(kBuiltins));

TEST(SimdMarch, EveryTechniqueMatchesTheScalarMarchBitForBit) {
  PreparedScene p = litBallBeforeAWall();
  ASSERT_GT(renderWith(p, true).stats.meshHits, 0u) << "no ray ends at the wall";
  for (const TechniqueInfo& row : kTechniques) {
    p.scene.technique.name = std::string(row.name);
    expectSimdMatchesScalar(p, "ball_" + std::string(row.name));
  }
}

// The engine at 16x16 (the benchmark's scene, post-classified), unshadowed and with rays.
TEST(SimdMarch, TheEngineMatchesTheScalarMarchBitForBit) {
  PreparedScene p = smallBuiltin("engine", false);
  for (const char* technique : {"none", "rays"}) {
    p.scene.technique.name = technique;
    expectSimdMatchesScalar(p, std::string("engine_") + technique);
  }
}

TEST(SimdMarch, EveryShadingModelAndAPointLightMatchTheScalarMarchBitForBit) {
  PreparedScene base = litBallBeforeAWall();
  base.scene.technique.name = "rays";
  for (const char* model : {"phong", "emission-absorption", "single-scattering"}) {
    PreparedScene p = base;
    p.scene.shading.model = model;
    p.scene.shading.anisotropy = 0.4;
    expectSimdMatchesScalar(p, std::string("ball_") + model);
  }
  PreparedScene unlit = base;
  unlit.scene.shading.enabled = false;
  expectSimdMatchesScalar(unlit, "ball_unshaded");
  PreparedScene point = base;
  point.scene.light.type = "point";
  point.scene.light.position = glm::dvec3(30, 60, 90);
  expectSimdMatchesScalar(point, "ball_point_light");
  // Without empty-space skipping every sample is fetched: the lanes never jump.
  PreparedScene plain = base;
  plain.scene.render.emptySpaceSkipping = false;
  plain.skip = EmptySpaceGrid{};
  expectSimdMatchesScalar(plain, "ball_no_skipping");
}

// `rays` without meshes: the feelers run in lanes (PlainFeeler), with their jumps, their stop
// at a shadow cutoff, a point light's per-lane directions and no skipping at all.
TEST(SimdMarch, FeelersInLanesMatchTheScalarFeelersBitForBit) {
  PreparedScene base = litBallBeforeAWall(false);
  base.scene.technique.name = "rays";
  ASSERT_TRUE(plainFeelerOf(*buildShadowState(base, makeRaycastSetup(base), ShadowMode::Discrete)));
  expectSimdMatchesScalar(base, "ball_feelers");
  PreparedScene cut = base;
  cut.scene.technique.shadowCutoff = 0.3;
  expectSimdMatchesScalar(cut, "ball_feelers_cutoff");
  PreparedScene point = base;
  point.scene.light.type = "point";
  point.scene.light.position = glm::dvec3(30, 60, 90);
  expectSimdMatchesScalar(point, "ball_feelers_point_light");
  PreparedScene scattering = base;  // shaded lane by lane, its S from the lanes' feelers
  scattering.scene.shading.model = "single-scattering";
  scattering.scene.shading.anisotropy = 0.4;
  expectSimdMatchesScalar(scattering, "ball_feelers_single_scattering");
  PreparedScene plain = base;
  plain.scene.render.emptySpaceSkipping = false;
  plain.skip = EmptySpaceGrid{};
  expectSimdMatchesScalar(plain, "ball_feelers_no_skipping");
}

// Pixels whose colour differs between two frames (a shadow that changes the image).
int differingPixels(const Image& a, const Image& b) {
  int differing = 0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x)
      for (int c = 0; c < 3; ++c)
        if (a.at(x, y, c) != b.at(x, y, c)) {
          ++differing;
          break;
        }
  return differing;
}

// The engine's `deep-shadow-map` (a directional light, no meshes): the lookups run in lanes
// (PlainDeepMap), their texel, polyline walk and layers; with 2 layers most points lie past the
// last vertex, with 16 and no bias most lie on a segment, and other compressions build other
// polylines. A point light's map takes the callable.
TEST(SimdMarch, DeepShadowMapLookupsInLanesMatchTheScalarLookupsBitForBit) {
  PreparedScene base = smallBuiltin("engine", false);
  base.scene.technique.name = "deep-shadow-map";
  ASSERT_TRUE(
      plainDeepMapOf(*buildShadowState(base, makeRaycastSetup(base), ShadowMode::Discrete)));
  PreparedScene unshadowed = base;
  unshadowed.scene.technique.name = "none";
  ASSERT_GT(differingPixels(renderWith(base, false).image, renderWith(unshadowed, false).image),
            kPixels * kPixels / 8)
      << "the map shadows too little to test";
  expectSimdMatchesScalar(base, "engine_deep_map");
  for (int layers : {2, 16}) {
    PreparedScene p = base;
    p.scene.technique.layers = layers;
    p.scene.technique.biasVoxels = layers == 16 ? 0.0 : 2.0;
    expectSimdMatchesScalar(p, "engine_deep_map_layers_" + std::to_string(layers));
  }
  PreparedScene uncompressed = base;
  uncompressed.scene.technique.compression = "uncompressed";
  expectSimdMatchesScalar(uncompressed, "engine_deep_map_uncompressed");
  PreparedScene point = base;
  point.scene.light.type = "point";
  point.scene.light.position = glm::dvec3(600, 400, 300);  // outside the bounding sphere
  EXPECT_FALSE(
      plainDeepMapOf(*buildShadowState(point, makeRaycastSetup(point), ShadowMode::Discrete)));
  expectSimdMatchesScalar(point, "engine_deep_map_point_light");
}

// Shaded balls over a background whose values vary below the transfer function's first alpha:
// its empty blocks hold different values, so a front value kept across a jump (instead of
// fetched again where the march resumes) changes bits. (The built-ins' and the plain ball's
// empty blocks hold 0 everywhere, where a stale front reads the same 0.)
PreparedScene preintegratedBallsOverANoisyBackground() {
  // Two balls one behind the other along the view axis, two empty 8^3 block layers between
  // them: a ray that leaves the first jumps and then marches the second.
  constexpr int kSide = 48;
  const ivec3 dims(kSide);
  RawGrid grid = makeGrid(dims, [&](int x, int y, int z) {
    const glm::dvec3 p = (glm::dvec3(x, y, z) + 0.5) / double(kSide);
    const double near = glm::length(p - glm::dvec3(0.5, 0.5, 0.18));
    const double far = glm::length(p - glm::dvec3(0.5, 0.5, 0.82));
    const double background = 0.05 + 0.01 * double((7 * x + 13 * y + 5 * z) % 10);  // < 0.15
    return float(std::max({background, 1.0 - near / 0.12, 1.0 - far / 0.12}));
  });
  Scene s = headOnScene(0.0, kPixels);
  s.camera.orthoWidth = 48.0;
  s.shading.enabled = true;
  s.shading.specular = 0.4;
  s.render.terminationOpacity = 1.0;  // the rays reach the far ball
  s.transfer.keys = {{0.0, {1, 1, 1, 0.0}},
                     {0.3, {1, 1, 1, 0.0}},
                     {0.6, {1, 0.6, 0.3, 0.5}},
                     {1.0, {1, 1, 1, 0.95}}};
  s.transfer.preintegrated = true;
  s.light.direction = glm::dvec3(0.3, 0.5, 0.8);
  return prepareScene(s, grid, CropTo::Content);
}

TEST(SimdMarch, PreIntegrationOverEmptyBlocksOfVaryingValuesMatchesTheScalarMarch) {
  PreparedScene p = preintegratedBallsOverANoisyBackground();
  ASSERT_TRUE(p.preint.valid());
  const Frame f = renderWith(p, false);
  ASSERT_GT(f.stats.samplesSkipped, 0u) << "no empty block is jumped";
  for (const char* technique : {"none", "rays"}) {
    p.scene.technique.name = technique;
    expectSimdMatchesScalar(p, std::string("preint_noisy_") + technique);
  }
}

// Pre-integrated segments in lanes: the kept front value, the fetch one sample on, the table,
// the jump that stops one sample short, every technique and the mesh stops.
TEST(SimdMarch, PreIntegrationMatchesTheScalarMarchBitForBit) {
  PreparedScene p = litBallBeforeAWall();
  p.scene.transfer.preintegrated = true;
  p.preint = buildPreintegratedTable(
      p.table.entries, p.scene.render.stepVoxels / p.scene.render.referenceStepVoxels);
  for (const TechniqueInfo& row : kTechniques) {
    p.scene.technique.name = std::string(row.name);
    expectSimdMatchesScalar(p, "preint_ball_" + std::string(row.name));
  }
}

// The comparison can fail: every texel one ulp up changes some bit of the frame (a fused
// multiply-add in a lane would change as few bits, see below).
TEST(SimdMarch, APerturbedVolumeIsCaughtByTheBitwiseComparison) {
  PreparedScene p = litBallBeforeAWall();
  const Frame reference = renderWith(p, false);
  for (float& v : p.volume.intensity) v = std::nextafter(v, 2.0f);
  const Frame perturbed = renderWith(p, true);
  EXPECT_FALSE(imagesIdentical(perturbed.image, reference.image, "ball_perturbed_volume"));
}

// What the SIMD path must not do: a lerp as one fused multiply-add rounds once where the
// kernels round twice, and differs in the last bit on many samples.
TEST(SimdMarch, AFusedLerpDiffersFromTheKernelsLerp) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  int differing = 0;
  constexpr int kTrials = 10000;
  for (int k = 0; k < kTrials; ++k) {
    const float a = u(rng), b = u(rng), t = u(rng);
    if (std::fma(t, b - a, a) != lerp(a, b, t)) ++differing;
  }
  EXPECT_GT(differing, kTrials / 10);
}

}  // namespace
}  // namespace vs::test
