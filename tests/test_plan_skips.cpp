// What the render plan leaves out: each skip is decided in the plan, counted in the
// frame's counters, and changes no output byte against `render.leave_out=false`, which runs
// every stage the scene names.
#include <cstring>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>

#include "frame/render_plan.h"
#include "test_util.h"

namespace vs::test {
namespace {

// Intensity 0 outside a ball of radius 0.3 of the box, rising to 1 at its centre: the corner
// blocks are empty under a ramp from alpha 0.
float ballField(ivec3 dims, int x, int y, int z) {
  const glm::dvec3 c = glm::dvec3(dims) * 0.5;
  const double r = glm::length((glm::dvec3(x, y, z) + 0.5 - c) / glm::dvec3(dims));
  return float(std::max(0.0, 1.0 - r / 0.3));
}

constexpr int kBallVoxels = 32;
constexpr double kWideView = 48.0;  // world units: rays through the empty corners too

// A shaded ball under a ramp from alpha 0, lit from the default direction (from +z: the
// camera's side), optionally with a wall behind it that the ball shadows.
constexpr double kWallDepth = -20.0, kWallScale = 40.0;  // world units; the box spans +-16
constexpr double kStandUpDeg = 90.0;                     // the builtin plane's normal +y to +z

PreparedScene litBall(const std::string& technique, const std::function<void(Scene&)>& edit = {},
                      bool wall = false) {
  const ivec3 dims(kBallVoxels);
  RawGrid grid = makeGrid(dims, [&](int x, int y, int z) { return ballField(dims, x, y, z); });
  Scene s = headOnScene(0.0, 16);
  s.camera.orthoWidth = kWideView;
  s.shading.enabled = true;
  s.transfer.keys = {{0.0, {1, 1, 1, 0.0}}, {1.0, {1, 1, 1, 0.8}}};
  s.technique.name = technique;
  if (wall) {
    MeshDesc m;
    m.builtin = "plane";
    m.rotateDeg = glm::dvec3(kStandUpDeg, 0, 0);
    m.translate = glm::dvec3(0, 0, kWallDepth);
    m.scale = glm::dvec3(kWallScale);
    s.meshes.push_back(m);
  }
  if (edit) edit(s);
  return prepareScene(s, grid);
}

struct Frame {
  Image image;
  RenderStats stats;
};

Frame renderWith(PreparedScene p, bool leaveOut, ShadowMode mode = ShadowMode::Discrete) {
  p.scene.render.leaveOut = leaveOut;
  Frame f;
  f.image = renderPrepared(p, mode, 0, &f.stats);
  return f;
}

uint64_t shadowLookups(const RenderStats& st) {
  return st.plan.stage("primary_march")->counters["shadow_lookups"].get<uint64_t>();
}

// Every value of every channel but `except`, bitwise; the channel lists must match.
::testing::AssertionResult sameChannels(const Image& a, const Image& b,
                                        const std::set<std::string>& except) {
  if (a.channels != b.channels || a.width != b.width || a.height != b.height)
    return ::testing::AssertionFailure() << "the images' shapes or channel lists differ";
  const size_t n = a.channels.size(), pixels = size_t(a.width) * a.height;
  for (size_t c = 0; c < n; ++c) {
    if (except.count(a.channels[c])) continue;
    for (size_t i = 0; i < pixels; ++i)
      if (std::memcmp(&a.pixels[i * n + c], &b.pixels[i * n + c], sizeof(float)) != 0)
        return ::testing::AssertionFailure()
               << "channel " << a.channels[c] << " differs at pixel " << i << ": "
               << a.pixels[i * n + c] << " vs " << b.pixels[i * n + c];
  }
  return ::testing::AssertionSuccess();
}

// Values of one channel over the pixels.
std::vector<float> channel(const Image& img, const std::string& name) {
  const int c = img.channelIndex(name);
  EXPECT_GE(c, 0) << name;
  std::vector<float> v;
  for (size_t i = 0; i < size_t(img.width) * img.height; ++i)
    v.push_back(img.pixels[i * img.channels.size() + size_t(c)]);
  return v;
}

// The channels a left-out shadow may change: S of the first sample (1 when left out) and the
// deep shadow map's layer count there (0). Everything else must be bitwise identical.
const std::set<std::string> kShadowChannels = {"shadow", "layers"};

TEST(PlanSkips, ShadingOffLeavesOutEveryTechniquesDataAndLookups) {
  for (const char* technique : {"rays", "rays-cached", "shadow-map", "deep-shadow-map"}) {
    PreparedScene p = litBall(technique, [](Scene& s) { s.shading.enabled = false; });
    Frame on = renderWith(p, true), off = renderWith(p, false);
    EXPECT_TRUE(on.stats.plan.shadowLeftOut) << technique;
    EXPECT_EQ(on.stats.shadowBuiltWhat, "") << technique;
    EXPECT_FALSE(on.stats.plan.stage("shadow_factor")->runs) << technique;
    EXPECT_EQ(shadowLookups(on.stats), 0u) << technique;
    // The same frame with every stage run does the work the skip saves.
    EXPECT_EQ(off.stats.shadowBuiltWhat.empty(), std::string(technique) == "rays") << technique;
    EXPECT_GT(shadowLookups(off.stats), 0u) << technique;
    EXPECT_TRUE(sameChannels(on.image, off.image, kShadowChannels)) << technique;
    for (float s : channel(on.image, "shadow")) ASSERT_EQ(s, 1.0f) << technique;
  }
}

TEST(PlanSkips, ZeroDiffuseAndSpecularLeaveOutTheShadowAndChangeNoColour) {
  PreparedScene p = litBall(
      "deep-shadow-map", [](Scene& s) { s.shading.diffuse = s.shading.specular = 0; }, true);
  Frame on = renderWith(p, true), off = renderWith(p, false);
  EXPECT_TRUE(on.stats.plan.shadowLeftOut);
  EXPECT_FALSE(on.stats.plan.stage("deep_shadow_map")->runs);
  EXPECT_FALSE(on.stats.plan.stage("mesh_depth_map")->runs);
  EXPECT_NE(on.stats.plan.stage("deep_shadow_map")->reason.find("diffuse and specular"),
            std::string::npos);
  EXPECT_EQ(shadowLookups(on.stats), 0u);
  EXPECT_GT(shadowLookups(off.stats), 0u);
  EXPECT_TRUE(sameChannels(on.image, off.image, kShadowChannels));
  EXPECT_GT(on.stats.meshHits, 0u);
  // The control: the shadow channel is what the skip changes, so it must differ somewhere
  // (the ball shadows itself and the wall), or the exclusion above hides nothing.
  EXPECT_NE(channel(on.image, "shadow"), channel(off.image, "shadow"));
}

TEST(PlanSkips, ALitSceneKeepsItsShadowWork) {
  PreparedScene p = litBall("rays-cached");
  Frame on = renderWith(p, true);
  EXPECT_FALSE(on.stats.plan.shadowLeftOut);
  EXPECT_TRUE(on.stats.plan.stage("shadow_factor")->runs);
  EXPECT_GT(shadowLookups(on.stats), 0u);
  EXPECT_EQ(whyShadowScalesNothing(p.scene), "");
  p.scene.shading.specular = 0;  // diffuse alone is still scaled by S
  EXPECT_EQ(whyShadowScalesNothing(p.scene), "");
  p.scene.shading.enabled = false;
  EXPECT_NE(whyShadowScalesNothing(p.scene), "");
}

TEST(PlanSkips, ExactShadowsModeLeavesOutTheExactFactorWithTheSameColours) {
  PreparedScene p = litBall("rays", [](Scene& s) { s.shading.enabled = false; });
  Frame on = renderWith(p, true, ShadowMode::ExactShadows),
        off = renderWith(p, false, ShadowMode::ExactShadows);
  EXPECT_TRUE(on.stats.plan.shadowLeftOut);
  EXPECT_EQ(shadowLookups(on.stats), 0u);
  EXPECT_EQ(on.stats.exactOpaquePaths + on.stats.exactTransmittancePaths, 0u);
  EXPECT_GT(off.stats.exactTransmittancePaths, 0u);
  EXPECT_EQ(off.stats.exactOpaquePaths, 0u);
  const nlohmann::json& c = on.stats.plan.stage("primary_march")->counters;
  EXPECT_EQ(c["exact_transmittance_paths"].get<uint64_t>(), 0u);
  // shadow_error: the first sample's factor is exactly 1, with no error.
  std::set<std::string> except = kShadowChannels;
  except.insert("shadow_error");
  EXPECT_TRUE(sameChannels(on.image, off.image, except));
}

TEST(PlanSkips, ExactModeLeavesOutTheOpaqueFactorWithTheSameColours) {
  // Phong still on: the continuous march would split its steps at the 0/1 factor's jumps.
  PreparedScene p = litBall("rays-opaque", [](Scene& s) {
    s.shading.diffuse = s.shading.specular = 0;
    s.render.width = s.render.height = 8;
  });
  Frame on = renderWith(p, true, ShadowMode::Exact), off = renderWith(p, false, ShadowMode::Exact);
  EXPECT_TRUE(on.stats.plan.shadowLeftOut);
  // No exact light path with the skip; without it only the technique's own kind (the factor of
  // the first sample, the shadow channel's).
  EXPECT_EQ(on.stats.exactOpaquePaths + on.stats.exactTransmittancePaths, 0u);
  EXPECT_GT(off.stats.exactOpaquePaths, 0u);
  EXPECT_EQ(off.stats.exactTransmittancePaths, 0u);
  std::set<std::string> except = kShadowChannels;
  except.insert("shadow_error");
  EXPECT_TRUE(sameChannels(on.image, off.image, except));
}

const nlohmann::json& feelerCounters(const RenderStats& st) {
  return st.plan.stage("feeler_empty_space")->counters;
}

TEST(PlanSkips, TransmittanceFeelersJumpEmptyBlocksWithTheSameBits) {
  PreparedScene p = litBall("rays");
  ASSERT_GT(p.skip.emptyCount(), 0u);
  Frame on = renderWith(p, true), off = renderWith(p, false);
  ASSERT_TRUE(on.stats.plan.stage("feeler_empty_space")->runs);
  EXPECT_FALSE(off.stats.plan.stage("feeler_empty_space")->runs);
  EXPECT_GT(feelerCounters(on.stats)["positions_skipped_in_frame"].get<uint64_t>(), 0u);
  EXPECT_TRUE(imagesIdentical(on.image, off.image, "feelers_jump_empty_blocks"));
}

TEST(PlanSkips, ShadowVolumeCellFeelersJumpEmptyBlocksWithTheSameBits) {
  PreparedScene p = litBall("rays-cached");
  Frame on = renderWith(p, true), off = renderWith(p, false);
  ASSERT_TRUE(on.stats.plan.stage("feeler_empty_space")->runs);
  EXPECT_GT(feelerCounters(on.stats)["positions_skipped_in_build"].get<uint64_t>(), 0u);
  // The frame's samples read the cached volume: no feeler runs in the march.
  EXPECT_EQ(feelerCounters(on.stats)["positions_skipped_in_frame"].get<uint64_t>(), 0u);
  EXPECT_TRUE(imagesIdentical(on.image, off.image, "cell_feelers_jump_empty_blocks"));
}

TEST(PlanSkips, LightSweepSegmentsJumpEmptyBlocksWithTheSameBits) {
  for (const char* technique : {"rays-cached", "rays-opaque-cached"}) {
    PreparedScene p = litBall(technique, [](Scene& s) {
      s.technique.build = "sweep";
      s.light.direction = glm::normalize(glm::dvec3(0.5, 0.8, 0.6));  // oblique: lateral lerps
    });
    Frame on = renderWith(p, true), off = renderWith(p, false);
    auto segments = [](const Frame& f) {
      return f.stats.plan.stage("shadow_volume")
          ->counters.at("segments_without_samples")
          .get<uint64_t>();
    };
    EXPECT_GT(segments(on), 0u) << technique;
    EXPECT_EQ(segments(off), 0u) << technique;
    EXPECT_TRUE(imagesIdentical(on.image, off.image, std::string("sweep_") + technique))
        << technique;
  }
}

TEST(PlanSkips, FeelerJumpsGiveEveryPointsTransmittanceBitwise) {
  PreparedScene p = litBall("rays");
  const RaycastSetup setup = makeRaycastSetup(p);
  RenderPlan plan = makeRenderPlan(p, Backend::Cpu, ShadowMode::Discrete);
  std::shared_ptr<ShadowState> st = buildShadowState(p, setup, plan);
  ASSERT_NE(st->feeler.skip, nullptr);
  FeelerSetup full = st->feeler;
  full.skip = nullptr;
  // The control: a grid that calls every block empty jumps real material, and must change S.
  EmptySpaceGrid allEmpty = p.skip;
  std::fill(allEmpty.empty.begin(), allEmpty.empty.end(), uint8_t(1));
  FeelerSetup wrong = full;
  wrong.skip = &allEmpty;
  constexpr int kPointsPerAxis = 12;
  int changedByWrongGrid = 0;
  for (int z = 0; z < kPointsPerAxis; ++z)
    for (int y = 0; y < kPointsPerAxis; ++y)
      for (int x = 0; x < kPointsPerAxis; ++x) {
        const vec3 f = (vec3(Real(x), Real(y), Real(z)) + Real(0.5)) / Real(kPointsPerAxis);
        const vec3 q = setup.boxMinWorld + f * (setup.boxMaxWorld - setup.boxMinWorld);
        const Real fullS = shadowRayTransmittance(setup, st->lightSpace, full, q);
        ASSERT_EQ(shadowRayTransmittance(setup, st->lightSpace, st->feeler, q), fullS)
            << x << "," << y << "," << z;
        changedByWrongGrid += shadowRayTransmittance(setup, st->lightSpace, wrong, q) != fullS;
      }
  EXPECT_GT(st->feelerSkippedTotal(), 0u);
  EXPECT_GT(changedByWrongGrid, 0);
}

TEST(PlanSkips, TauTestingLightRaysAndTheGpuJumpNoAlphaZeroBlock) {
  for (const char* technique : {"rays-opaque", "shadow-map", "deep-shadow-map"}) {
    RenderPlan plan = makeRenderPlan(litBall(technique), Backend::Cpu, ShadowMode::Discrete);
    EXPECT_FALSE(plan.feelerSkip) << technique;
    EXPECT_NE(plan.stage("feeler_empty_space")->reason.find("tau"), std::string::npos);
  }
  EXPECT_FALSE(makeRenderPlan(litBall("rays"), Backend::Gpu, ShadowMode::Discrete).feelerSkip);
}

TEST(PlanSkips, TheGpuPlanRunsNoShadowPassWhenNothingItScalesIsLit) {
  RenderPlan plan =
      makeRenderPlan(litBall(
                         "deep-shadow-map", [](Scene& s) { s.shading.enabled = false; }, true),
                     Backend::Gpu, ShadowMode::Discrete);
  EXPECT_TRUE(plan.shadowLeftOut);
  EXPECT_EQ(plan.technique, Technique::None);  // what the GPU renderer compiles and uploads
  for (const char* pass : {"gpu_pass:mesh_light", "gpu_pass:deep_shadow_map"})
    EXPECT_FALSE(plan.stage(pass)->runs) << pass;
  EXPECT_TRUE(plan.stage("gpu_pass:mesh_camera")->runs);
  EXPECT_NE(plan.stage("gpu_pass:raycast")->reason.find("raycast/none"), std::string::npos);
}

// The tau-testing light rays: the opaque feelers and the maps' texel rays jump the
// blocks no sample of which reaches tau (the deep shadow map's: and of alpha 0, up to the first
// hit), with every output byte unchanged.
constexpr const char* kThresholdTechniques[] = {"rays-opaque", "rays-opaque-cached", "shadow-map",
                                                "deep-shadow-map", "deep-shadow-map-cached"};

// A small light-space map keeps the map builds cheap; its corner texels still miss the ball.
constexpr int kSmallMap = 64;
void smallMap(Scene& s) { s.technique.mapResolution = kSmallMap; }

const nlohmann::json& thresholdCounters(const RenderStats& st) {
  return st.plan.stage("threshold_empty_space")->counters;
}

uint64_t thresholdCounter(const RenderStats& st, const char* name) {
  return thresholdCounters(st)[name].get<uint64_t>();
}

TEST(PlanSkips, ThresholdLightRaysJumpBlocksBelowTauWithTheSameBits) {
  for (const char* technique : kThresholdTechniques) {
    PreparedScene p = litBall(technique, smallMap);
    Frame on = renderWith(p, true), off = renderWith(p, false);
    ASSERT_TRUE(on.stats.plan.stage("threshold_empty_space")->runs) << technique;
    EXPECT_FALSE(off.stats.plan.stage("threshold_empty_space")->runs) << technique;
    const bool uncached = std::string(technique) == "rays-opaque";
    EXPECT_GT(thresholdCounter(
                  on.stats, uncached ? "positions_skipped_in_frame" : "positions_skipped_in_build"),
              0u)
        << technique;
    // The maps' texel rays through the empty corners fetch nothing at all.
    const bool map = std::string(technique).find("map") != std::string::npos;
    EXPECT_EQ(thresholdCounter(on.stats, "texels_without_samples") > 0, map) << technique;
    EXPECT_TRUE(imagesIdentical(on.image, off.image, std::string("threshold_") + technique))
        << technique;
  }
}

// The plan's grid, none, and a grid that wrongly calls every block skippable (the control: it
// jumps real occluders and must change the result), on each tau-testing light ray.
TEST(PlanSkips, ThresholdJumpsGiveEveryPointAndTexelTheSameBits) {
  for (const char* technique : {"rays-opaque", "shadow-map", "deep-shadow-map"}) {
    PreparedScene p = litBall(technique, smallMap);
    const RaycastSetup setup = makeRaycastSetup(p);
    std::shared_ptr<ShadowState> st =
        buildShadowState(p, setup, makeRenderPlan(p, Backend::Cpu, ShadowMode::Discrete));
    ASSERT_NE(st->feeler.thresholdSkip, nullptr) << technique;
    FeelerSetup none = st->feeler;
    none.thresholdSkip = nullptr;
    EmptySpaceGrid allSkippable = *st->feeler.thresholdSkip;
    std::fill(allSkippable.empty.begin(), allSkippable.empty.end(), uint8_t(1));
    FeelerSetup wrong = none;
    wrong.thresholdSkip = &allSkippable;
    auto outcome = [&](const FeelerSetup& f) -> std::vector<float> {
      const std::string t = technique;
      if (t == "shadow-map") return buildShadowMap(setup, st->lightSpace, f, st->map.res).depth;
      if (t == "deep-shadow-map") {
        const DeepShadowMap m =
            buildDeepShadowMap(setup, st->lightSpace, f, st->deep, st->deepMap.res);
        std::vector<float> v(m.count.begin(), m.count.end());
        for (const glm::vec2& x : m.vertices) v.insert(v.end(), {x.x, x.y});
        return v;
      }
      constexpr int kPointsPerAxis = 12;
      std::vector<float> v;
      for (int z = 0; z < kPointsPerAxis; ++z)
        for (int y = 0; y < kPointsPerAxis; ++y)
          for (int x = 0; x < kPointsPerAxis; ++x) {
            const vec3 u = (vec3(Real(x), Real(y), Real(z)) + Real(0.5)) / Real(kPointsPerAxis);
            const vec3 q = setup.boxMinWorld + u * (setup.boxMaxWorld - setup.boxMinWorld);
            v.push_back(float(shadowRayOpaque(setup, st->lightSpace, f, q)));
          }
      return v;
    };
    const std::vector<float> full = outcome(none), jumped = outcome(st->feeler);
    ASSERT_EQ(full.size(), jumped.size());
    EXPECT_EQ(std::memcmp(full.data(), jumped.data(), full.size() * sizeof(float)), 0) << technique;
    EXPECT_NE(outcome(wrong), full) << technique;
    EXPECT_GT(st->feelerSkippedTotal(), 0u) << technique;
  }
}

TEST(PlanSkips, TheGpuAndTheOtherCompressionsFetchEveryThresholdSample) {
  EXPECT_FALSE(
      makeRenderPlan(litBall("shadow-map"), Backend::Gpu, ShadowMode::Discrete).thresholdSkip);
  RenderPlan avsm =
      makeRenderPlan(litBall("deep-shadow-map", [](Scene& s) { s.technique.compression = "avsm"; }),
                     Backend::Cpu, ShadowMode::Discrete);
  EXPECT_FALSE(avsm.thresholdSkip);
  EXPECT_NE(avsm.stage("threshold_empty_space")->reason.find("avsm"), std::string::npos);
  EXPECT_FALSE(makeRenderPlan(litBall("rays"), Backend::Cpu, ShadowMode::Discrete).thresholdSkip);
}

}  // namespace
}  // namespace vs::test
