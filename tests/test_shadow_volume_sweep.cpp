// The light-sweep build of the shadow volume (reference/techniques/shadow_volume_sweep.h) against
// closed forms, against the feeler build, and with a deliberately wrong propagation.
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "base/error.h"
#include "frame/render_plan.h"
#include "frame/shadow_technique.h"
#include "simd/simd_march.h"
#include "simd/simd_sweep.h"
#include "techniques/shadow_volume_sweep.h"
#include "test_util.h"
#include "volume/empty_space.h"

namespace vs::test {
namespace {

// A volume of constant intensity 1 whose alpha per reference step is `alpha` everywhere.
PreparedScene homogeneous(int n, double alpha, glm::dvec3 toLight, const std::string& technique) {
  Scene s;
  s.transfer.keys = {{0.0, {1, 1, 1, alpha}}, {1.0, {1, 1, 1, alpha}}};
  s.light.direction = glm::normalize(toLight);
  s.volume.window = glm::dvec2(0, 1);
  s.render.emptySpaceSkipping = false;
  s.technique.name = technique;
  s.technique.build = "sweep";
  return prepareScene(s, makeGrid({n, n, n}, [](int, int, int) { return 1.0f; }));
}

std::vector<float> sweptVolume(const PreparedScene& p) {
  RaycastSetup s = makeRaycastSetup(p);
  return buildShadowState(p, s, ShadowMode::Discrete)->volume.factor;
}

size_t at(ivec3 r, int x, int y, int z) {
  return size_t(x) + size_t(r.x) * (size_t(y) + size_t(r.y) * size_t(z));
}

// The feelers' closed form for light along +z through the homogeneous volume: a cell k slices
// below the lit face has a path of (k + 1/2) cells, sampled from `offset` every `step` voxels,
// each sample taking the opacity-corrected alpha: T = (1 - a_c)^n.
double closedForm(double alpha, double stepVoxels, double offsetVoxels, double cellVoxels, int k) {
  const double length = (k + 0.5) * cellVoxels;
  const int n =
      length < offsetVoxels ? 0 : int(std::floor((length - offsetVoxels) / stepVoxels + 1e-4)) + 1;
  const double corrected = 1 - std::pow(1 - alpha, stepVoxels);  // reference step 1 voxel
  return std::pow(1 - corrected, n);
}

constexpr int kSlabN = 16;
constexpr double kSlabAlpha = 0.08;
// Float sums of n per-sample depths against a double power: a few ulp per sample.
constexpr double kClosedFormTolerance = 2e-6;

TEST(ShadowVolumeSweep, AxisAlignedLightThroughAHomogeneousSlabIsTheClosedFormPower) {
  for (int cellVoxels : {1, 2}) {
    PreparedScene p = homogeneous(kSlabN, kSlabAlpha, {0, 0, 1}, "rays-cached");
    p.scene.technique.offsetVoxels = p.scene.technique.feelerStepVoxels;  // no gather
    const int r = kSlabN / cellVoxels;
    p.scene.technique.shadowVolumeResolution = ivec3(r);
    const std::vector<float> v = sweptVolume(p);
    for (int z = 0; z < r; ++z)
      for (int y = 0; y < r; y += 3)
        for (int x = 0; x < r; x += 3) {
          const int k = r - 1 - z;  // slices below the lit face
          const double expected = closedForm(kSlabAlpha, p.scene.technique.feelerStepVoxels,
                                             p.scene.technique.offsetVoxels, cellVoxels, k);
          EXPECT_NEAR(v[at(ivec3(r), x, y, z)], expected, kClosedFormTolerance * expected)
              << "cell " << x << "," << y << "," << z << " of " << r;
        }
  }
}

TEST(ShadowVolumeSweep, UpstreamReadOneSliceTooFarFailsTheClosedForm) {
  PreparedScene p = homogeneous(kSlabN, kSlabAlpha, {0, 0, 1}, "rays-cached");
  p.scene.technique.offsetVoxels = p.scene.technique.feelerStepVoxels;
  RaycastSetup s = makeRaycastSetup(p);
  auto st = shadowParameters(p, s, makeRenderPlan(p, Backend::Cpu, ShadowMode::Discrete));
  const SweepSetup w = makeSweepSetup(s, st->lightSpace, st->feeler, false, ivec3(kSlabN));
  std::vector<float> swept(size_t(kSlabN) * kSlabN * kSlabN, 1.0f);
  for (int k = 0; k < w.sliceCount(); ++k) {
    const int index = w.sliceIndex(k);
    sweepSlice(w, index, index + 2 * w.towardsLight, swept);  // the mutation
  }
  int wrong = 0;
  for (int z = 0; z < kSlabN; ++z) {
    const double expected = closedForm(kSlabAlpha, p.scene.technique.feelerStepVoxels,
                                       p.scene.technique.offsetVoxels, 1, kSlabN - 1 - z);
    wrong +=
        std::abs(swept[at(ivec3(kSlabN), 5, 5, z)] - expected) > kClosedFormTolerance * expected;
  }
  EXPECT_GT(wrong, kSlabN / 2) << "the closed-form test would not see this propagation error";
}

// Optical thickness of the whole box height, kept as the resolution grows.
constexpr double kObliqueTau = 2.0;

// |S - exp(-tau d / cos)| at the box centre for an N^3 homogeneous volume lit 30 degrees off z.
double obliqueError(int n, bool wrongLength) {
  const double angle = 30.0 * M_PI / 180.0;
  const double sigma = kObliqueTau / n;  // per voxel (world unit)
  PreparedScene p =
      homogeneous(n, 1 - std::exp(-sigma), {std::sin(angle), 0, std::cos(angle)}, "rays-cached");
  // The feeler's own offset (an O(1/N) depth left out) aside: the sweep's error alone.
  p.scene.technique.offsetVoxels = p.scene.technique.feelerStepVoxels;
  RaycastSetup s = makeRaycastSetup(p);
  auto st = buildShadowState(p, s, ShadowMode::Discrete);
  Real got;
  if (wrongLength) {
    // The mutation: the segment taken as the slice spacing, its 1/cos forgotten.
    auto st2 = shadowParameters(p, s, makeRenderPlan(p, Backend::Cpu, ShadowMode::Discrete));
    SweepSetup w = makeSweepSetup(s, st2->lightSpace, st2->feeler, false, ivec3(n));
    w.cellWorld = w.cellWorld * Real(std::cos(angle));
    ShadowVolume v = buildShadowVolumeSweep(w);
    got = shadowVolumeLookup(v.texture(), s, vec3(0));
  } else {
    got = shadowVolumeLookup(st->volumeTexture, s, vec3(0));
  }
  const double depth = 0.5 * n / std::cos(angle);  // the centre's path to the top face
  return std::abs(double(got) - std::exp(-sigma * depth));
}

TEST(ShadowVolumeSweep, ObliqueLightThroughAHomogeneousSlabConvergesToTheBeerLambertLaw) {
  const double e8 = obliqueError(8, false), e16 = obliqueError(16, false),
               e32 = obliqueError(32, false);
  EXPECT_LT(e16, e8);
  EXPECT_LT(e32, e16);
  // First order: the feeler's offset and its first sample's rounding are O(1/N) of the depth.
  EXPECT_LT(e32, 0.6 * e16);
  EXPECT_LT(e32, 0.005);  // measured 0.0017 (8, 16, 32: 0.012, 0.0040, 0.0017)
  EXPECT_GT(obliqueError(32, true), 0.02) << "a segment without 1/cos must fail the bound";
}

// Mean and max |sweep - feelers| over the cells of a small built-in.
struct Difference {
  double mean = 0, max = 0;
};
Difference sweepAgainstFeelers(const std::string& builtin, const std::string& technique,
                               const std::vector<Override>& extra = {}) {
  // Every cell of both builds (the feelers' plan would leave out cells no sample reads).
  std::vector<Override> o = {{"technique.name", technique},
                             {"technique.shadow_volume_resolution", "[24,24,24]"},
                             {"render.leave_out", "false"}};
  o.insert(o.end(), extra.begin(), extra.end());
  PreparedScene p = prepareScene(loadScene(builtin, o));
  RaycastSetup s = makeRaycastSetup(p);
  std::vector<float> feelers = buildShadowState(p, s, ShadowMode::Discrete)->volume.factor;
  p.scene.technique.build = "sweep";
  std::vector<float> sweep = buildShadowState(p, s, ShadowMode::Discrete)->volume.factor;
  Difference d;
  for (size_t i = 0; i < sweep.size(); ++i) {
    const double e = std::abs(double(sweep[i]) - double(feelers[i]));
    d.mean += e / double(sweep.size());
    d.max = std::max(d.max, e);
  }
  return d;
}

// Measured on synthetic at 24^3 (mean / max |sweep - feelers|): rays-cached 0.030 / 0.68,
// rays-opaque-cached 0.022 / 0.66, point light 0.031; the max sits on sharp shadow edges (the
// diffusion bound of shadow_volume_sweep.h), the mean is what the bound below holds.
constexpr double kSweepMeanDifference = 0.04;

TEST(ShadowVolumeSweep, AgreesWithTheFeelersOnASmallBuiltinWithinTheInterpolationError) {
  for (const char* technique : {"rays-cached", "rays-opaque-cached"}) {
    const Difference d = sweepAgainstFeelers("builtin:synthetic", technique);
    EXPECT_LT(d.mean, kSweepMeanDifference) << technique;
    EXPECT_LE(d.max, 1.0) << technique;
  }
  const Difference point =
      sweepAgainstFeelers("builtin:synthetic", "rays-cached",
                          {{"light.type", "point"}, {"light.position", "[0,200,200]"}});
  EXPECT_LT(point.mean, kSweepMeanDifference) << "point light";
}

TEST(ShadowVolumeSweep, ApproachesTheFeelersAsTheShadowVolumeRefines) {
  // Diffusion spreads an edge over sqrt(n) cells of a size 1/n: its width falls as 1/sqrt(n).
  const Difference coarse = sweepAgainstFeelers("builtin:synthetic", "rays-cached");
  const Difference fine = sweepAgainstFeelers(
      "builtin:synthetic", "rays-cached", {{"technique.shadow_volume_resolution", "[48,48,48]"}});
  EXPECT_LT(fine.mean, 0.9 * coarse.mean);  // measured 0.0235 against 0.0301
}

TEST(ShadowVolumeSweep, IsBitwiseTheSameWhateverTheThreadCount) {
  auto build = [](int threads) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(threads));
    PreparedScene p = prepareScene(
        loadScene("builtin:synthetic", {{"technique.name", "rays-cached"},
                                        {"technique.build", "sweep"},
                                        {"technique.shadow_volume_resolution", "[20,20,20]"}}));
    RaycastSetup s = makeRaycastSetup(p);
    return buildShadowState(p, s, ShadowMode::Discrete)->volume.factor;
  };
  const std::vector<float> one = build(1), four = build(4);
  ASSERT_EQ(one.size(), four.size());
  EXPECT_EQ(0, std::memcmp(one.data(), four.data(), one.size() * sizeof(float)));
}

TEST(ShadowVolumeSweep, APointLightInsideTheBoxIsRefusedNamingTheBuild) {
  PreparedScene p = prepareScene(
      loadScene("builtin:synthetic", {{"technique.name", "rays-cached"},
                                      {"technique.build", "sweep"},
                                      {"technique.shadow_volume_resolution", "[8,8,8]"},
                                      {"light.type", "point"},
                                      {"light.position", "[0,0,0]"}}));
  RaycastSetup s = makeRaycastSetup(p);
  try {
    buildShadowState(p, s, ShadowMode::Discrete);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("technique.build"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("builtin:synthetic"), std::string::npos) << e.what();
  }
}

TEST(ShadowVolumeSweep, AnUnknownBuildIsAnErrorNamingTheField) {
  try {
    loadScene("builtin:synthetic",
              {{"technique.name", "rays-cached"}, {"technique.build", "fast"}});
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("technique.build"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("feelers, sweep"), std::string::npos) << e.what();
  }
}

// Engine-like content at a small size: a machined block (a bore through it, a slot cut into
// its top) in one corner of an otherwise empty box, lit obliquely, so that many segments lie in
// empty blocks, many cross material, and some cross the block's shadow.
constexpr int kBlockBox = 40;
float machinedBlock(int x, int y, int z) {
  const bool body = x >= 4 && x < 24 && y >= 4 && y < 20 && z >= 6 && z < 26;
  const double bore = std::hypot(x + 0.5 - 14.0, y + 0.5 - 12.0);  // along z
  const bool slot = y >= 16 && x >= 12 && x < 16;
  return body && bore > 4.0 && !slot ? 0.9f : 0.0f;
}

PreparedScene blockScene(const std::string& technique) {
  Scene s;
  s.transfer.keys = {{0.0, {1, 1, 1, 0.0}}, {0.2, {1, 1, 1, 0.0}}, {1.0, {1, 1, 1, 0.3}}};
  s.light.direction = glm::normalize(glm::dvec3(0.6, 0.7, 0.4));
  s.volume.window = glm::dvec2(0, 1);
  s.technique.name = technique;
  s.technique.build = "sweep";
  return prepareScene(s, makeGrid(ivec3(kBlockBox), machinedBlock));
}

struct JumpedSweep {
  std::vector<float> field;
  std::vector<float> gathered;  // sweepRows: the offset's gather of `field`
  std::vector<float> built;     // sweepRows: buildShadowVolumeSweep's volume
  uint64_t positions = 0, segments = 0;
};

// The swept field (before the offset's gather) with the segments jumping the blocks of `grid`
// (null: every sample fetched), and what was jumped; the edge cells' feelers fetch every sample.
JumpedSweep sweepJumping(const PreparedScene& p, bool opaque, const EmptySpaceGrid* grid) {
  const RaycastSetup s = makeRaycastSetup(p);
  auto st = shadowParameters(p, s, makeRenderPlan(p, Backend::Cpu, ShadowMode::Discrete));
  FeelerSetup f = st->feeler;
  FeelerSkipCounter positions(uint64_t(0)), segments(uint64_t(0));
  f.skip = f.thresholdSkip = nullptr;
  (opaque ? f.thresholdSkip : f.skip) = grid;
  f.skipped = &positions;
  SweepSetup w = makeSweepSetup(s, st->lightSpace, f, opaque, p.volume.dims);
  w.segmentsWithoutSamples = &segments;
  JumpedSweep out;
  out.field.assign(size_t(kBlockBox) * kBlockBox * kBlockBox, 1.0f);
  for (int k = 0; k < w.sliceCount(); ++k)
    sweepSlice(w, w.sliceIndex(k), w.sliceIndex(k) + w.towardsLight, out.field);
  auto sum = [](FeelerSkipCounter& c) {
    return c.combine([](uint64_t a, uint64_t b) { return a + b; });
  };
  out.positions = sum(positions);
  out.segments = sum(segments);
  return out;
}

// The grid each technique's segments jump: alpha 0 (transmittance), below tau (opaque).
EmptySpaceGrid segmentGrid(const PreparedScene& p, bool opaque) {
  return opaque ? buildBelowTauGrid(p.volume, p.table, Real(p.scene.technique.tau), false) : p.skip;
}

bool bitwiseEqual(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

TEST(ShadowVolumeSweep, SegmentsInEmptyBlocksAreJumpedWithTheSameBits) {
  for (const bool opaque : {false, true}) {
    const PreparedScene p = blockScene(opaque ? "rays-opaque-cached" : "rays-cached");
    const EmptySpaceGrid grid = segmentGrid(p, opaque);
    ASSERT_GT(grid.emptyCount(), 0u);
    const JumpedSweep jumped = sweepJumping(p, opaque, &grid),
                      full = sweepJumping(p, opaque, nullptr);
    EXPECT_TRUE(bitwiseEqual(jumped.field, full.field)) << "opaque " << opaque;
    // Most of the box is empty: most segments need no fetch, but not all.
    const uint64_t cells = jumped.field.size();
    EXPECT_GT(jumped.segments, cells / 2) << "opaque " << opaque;
    EXPECT_LT(jumped.segments, cells) << "opaque " << opaque;
    EXPECT_GE(jumped.positions, jumped.segments) << "opaque " << opaque;
    EXPECT_EQ(full.segments, 0u);
    EXPECT_EQ(full.positions, 0u);
  }
}

TEST(ShadowVolumeSweep, AGridThatWronglyMarksEveryBlockChangesTheSweptField) {
  for (const bool opaque : {false, true}) {
    const PreparedScene p = blockScene(opaque ? "rays-opaque-cached" : "rays-cached");
    const EmptySpaceGrid right = segmentGrid(p, opaque);
    EmptySpaceGrid wrong = right;
    std::fill(wrong.empty.begin(), wrong.empty.end(), uint8_t(1));
    const JumpedSweep jumped = sweepJumping(p, opaque, &wrong),
                      full = sweepJumping(p, opaque, nullptr);
    EXPECT_FALSE(bitwiseEqual(jumped.field, full.field)) << "opaque " << opaque;
    // It jumps the segments through the block as well (the edge cells' feelers are no segments).
    EXPECT_GT(jumped.segments, sweepJumping(p, opaque, &right).segments) << "opaque " << opaque;
  }
}

TEST(ShadowVolumeSweep, ThePlanReportsWhichBuildRunsAndItsCost) {
  PreparedScene p = prepareScene(loadScene(
      "builtin:synthetic", {{"technique.name", "rays-cached"}, {"technique.build", "sweep"}}));
  RenderPlan plan = makeRenderPlan(p, Backend::Cpu, ShadowMode::Discrete);
  const PlanStage* sv = plan.stage("shadow_volume");
  ASSERT_NE(sv, nullptr);
  EXPECT_EQ(sv->detail.at("build"), "sweep");
  const double sweepCost = sv->detail.at("samples_per_cell_estimate").get<double>();
  p.scene.technique.build = "feelers";
  plan = makeRenderPlan(p, Backend::Cpu, ShadowMode::Discrete);
  EXPECT_EQ(plan.stage("shadow_volume")->detail.at("build"), "feelers");
  EXPECT_GT(plan.stage("shadow_volume")->detail.at("samples_per_cell_estimate").get<double>(),
            4 * sweepCost);
}

// --- The sweep's rows in SIMD lanes (reference/simd/simd_sweep.h) against the scalar rows ---

// A smooth field in a sub-box of an odd-sized grid (the stored window is cropped to it), with a
// table whose alpha runs from 0 (empty blocks to jump) to 1 (segments that end opaque).
const ivec3 kLaneDims(34, 21, 15);
// The shadow volume's cells span 1 to 2 voxels, so lanes of a row take different sample counts
// under an oblique or point light; rows of 19 and 17 cells leave a partial chunk at every width.
const ivec3 kLaneRes(19, 17, 9);
float laneField(int x, int y, int z) {
  if (x < 17 || y < 3 || z < 2 || y > 18) return 0.0f;  // two empty blocks along x
  return float(0.5 + 0.48 * std::sin(0.7 * x + 0.3) * std::cos(0.5 * y) * std::sin(0.4 * z + 1));
}

PreparedScene laneScene(const LightDesc& light, const RawGrid* grid = nullptr) {
  Scene s;
  s.transfer.keys = {{0.0, {1, 1, 1, 0.0}},
                     {0.2, {1, 1, 1, 0.0}},
                     {0.6, {1, 1, 1, 0.4}},
                     {0.9, {1, 1, 1, 1.0}},
                     {1.0, {1, 1, 1, 1.0}}};
  s.light = light;
  s.volume.window = glm::dvec2(0, 1);
  s.technique.build = "sweep";
  return prepareScene(s, grid ? *grid : makeGrid(kLaneDims, laneField), CropTo::Content);
}

// The swept field and its jump counts, the rows on the scalar path or in lanes.
JumpedSweep sweepRows(const PreparedScene& p, bool opaque, bool skipping, bool simd,
                      ivec3 res = kLaneRes) {
  const RaycastSetup s = makeRaycastSetup(p);
  PreparedScene q = p;
  q.scene.technique.name = opaque ? "rays-opaque-cached" : "rays-cached";
  auto st = shadowParameters(q, s, makeRenderPlan(q, Backend::Cpu, ShadowMode::Discrete));
  FeelerSetup f = st->feeler;
  const EmptySpaceGrid grid = segmentGrid(p, opaque);
  FeelerSkipCounter positions(uint64_t(0)), segments(uint64_t(0));
  f.skip = f.thresholdSkip = nullptr;
  if (skipping) (opaque ? f.thresholdSkip : f.skip) = &grid;
  f.skipped = &positions;
  SweepSetup w = makeSweepSetup(s, st->lightSpace, f, opaque, res);
  if (simd) useSimdSweep(w);
  w.segmentsWithoutSamples = &segments;
  JumpedSweep out;
  out.field.assign(size_t(res.x) * size_t(res.y) * size_t(res.z), 1.0f);
  for (int k = 0; k < w.sliceCount(); ++k)
    sweepSlice(w, w.sliceIndex(k), w.sliceIndex(k) + w.towardsLight, out.field);
  out.gathered = gatherOffset(w, out.field);
  auto sum = [](FeelerSkipCounter& c) {
    return c.combine([](uint64_t a, uint64_t b) { return a + b; });
  };
  out.positions = sum(positions);
  out.segments = sum(segments);
  out.built = buildShadowVolumeSweep(w).factor;
  return out;
}

LightDesc directionalLight(glm::dvec3 toLight) {
  LightDesc l;
  l.direction = glm::normalize(toLight);
  return l;
}

LightDesc pointLight(glm::dvec3 position) {
  LightDesc l;
  l.type = "point";
  l.position = position;
  return l;
}

// Along each axis both ways, two oblique directions, and point lights beyond three faces (the
// box is about 34 x 21 x 15 world units about the origin).
std::vector<std::pair<std::string, LightDesc>> laneLights() {
  std::vector<std::pair<std::string, LightDesc>> lights;
  const char* axes[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a)
    for (const double sign : {1.0, -1.0}) {
      glm::dvec3 d(0);
      d[a] = sign;
      lights.emplace_back(std::string(sign > 0 ? "+" : "-") + axes[a], directionalLight(d));
    }
  lights.emplace_back("oblique", directionalLight({0.6, 0.7, 0.4}));
  lights.emplace_back("oblique2", directionalLight({-0.3, 0.5, -0.8}));
  lights.emplace_back("oblique-x", directionalLight({0.85, 0.4, 0.3}));  // sweeps along x
  lights.emplace_back("point+x", pointLight({45, 3, -2}));
  lights.emplace_back("point-y", pointLight({5, -30, 4}));
  lights.emplace_back("point+z", pointLight({-6, 8, 25}));
  return lights;
}

// The lanes' field and counts equal the scalar rows' at every target the processor runs.
void expectLanesMatchScalar(const PreparedScene& p, const std::string& name, ivec3 res = kLaneRes) {
  for (const bool opaque : {false, true})
    for (const bool skipping : {false, true}) {
      const std::string label =
          name + (opaque ? " opaque" : " transmittance") + (skipping ? " skipping" : "");
      const JumpedSweep scalar = sweepRows(p, opaque, skipping, false, res);
      // The whole build is the slices then the gather.
      EXPECT_TRUE(bitwiseEqual(scalar.built, scalar.gathered)) << label << " built";
      if (skipping) {
        EXPECT_GT(scalar.positions, 0u) << label << ": nothing jumped";
      }
      for (const int64_t target : simdTargets()) {
        forceSimdTarget(target);
        const JumpedSweep lanes = sweepRows(p, opaque, skipping, true, res);
        EXPECT_EQ(simdTargetName(), simdTargetName(target)) << label;
        EXPECT_TRUE(bitwiseEqual(lanes.field, scalar.field)) << label << " " << simdTargetName();
        EXPECT_TRUE(bitwiseEqual(lanes.gathered, scalar.gathered))
            << label << " gather " << simdTargetName();
        EXPECT_TRUE(bitwiseEqual(lanes.built, scalar.gathered))
            << label << " built " << simdTargetName();
        EXPECT_EQ(lanes.positions, scalar.positions) << label << " " << simdTargetName();
        EXPECT_EQ(lanes.segments, scalar.segments) << label << " " << simdTargetName();
      }
      forceSimdTarget(0);
    }
}

TEST(ShadowVolumeSweepSimd, RowsInLanesEqualTheScalarRowsBitForBitAtEveryTarget) {
  for (const auto& [name, light] : laneLights()) {
    const PreparedScene p = laneScene(light);
    ASSERT_TRUE(p.volume.cropped()) << "the stored window should be cropped to the content";
    ASSERT_GT(p.skip.emptyCount(), 0u);
    expectLanesMatchScalar(p, name);
    // One cell a voxel, as engine has it: neighbouring lanes read neighbouring texels (the
    // contiguous loads of loadOrGather, simd_sweep.cpp).
    if (name == "+z" || name == "oblique" || name == "oblique-x" || name == "point+x")
      expectLanesMatchScalar(p, name + " at the volume's resolution", kLaneDims);
  }
}

TEST(ShadowVolumeSweepSimd, AOneUlpVolumeChangeIsCaughtByTheSameComparison) {
  const LightDesc light = directionalLight({0.6, 0.7, 0.4});
  RawGrid grid = makeGrid(kLaneDims, laneField);
  const PreparedScene p = laneScene(light, &grid);
  // Every voxel of the material one ulp up (one voxel alone rounds away in most cells' floats).
  for (float& v : grid.values)
    if (v > 0.0f) v = std::nextafter(v, 2.0f);
  const PreparedScene perturbed = laneScene(light, &grid);
  // Transmittance: an ulp moves every sample's alpha (the opaque test against tau changes only
  // where a sample lies within an ulp of tau, so the 0/1 field hides it).
  const JumpedSweep lanes = sweepRows(p, false, false, true);
  ASSERT_TRUE(bitwiseEqual(lanes.field, sweepRows(p, false, false, false).field));
  const JumpedSweep changed = sweepRows(perturbed, false, false, false);
  EXPECT_FALSE(bitwiseEqual(lanes.field, changed.field));
  EXPECT_FALSE(bitwiseEqual(lanes.gathered, changed.gathered));
}

TEST(ShadowVolumeSweepSimd, RenderSimdSelectsThePathThePlanNamesAndChangesNoBit) {
  PreparedScene p = blockScene("rays-cached");
  p.scene.technique.shadowVolumeResolution = ivec3(20, 20, 20);
  RaycastSetup s = makeRaycastSetup(p);
  std::vector<float> volume[2];
  for (const bool simd : {false, true}) {
    p.scene.render.simd = simd;
    const RenderPlan plan = makeRenderPlan(p, Backend::Cpu, ShadowMode::Discrete);
    EXPECT_EQ(plan.simdSweep, simd);
    const nlohmann::json& detail = plan.stage("shadow_volume")->detail;
    EXPECT_EQ(detail.at("sweep_simd").get<bool>(), simd);
    const std::string path = detail.at("sweep_path").get<std::string>();
    EXPECT_NE(path.find(simd ? "SIMD lanes" : "render.simd is false"), std::string::npos) << path;
    volume[simd] = buildShadowState(p, s, ShadowMode::Discrete)->volume.factor;
  }
  EXPECT_TRUE(bitwiseEqual(volume[0], volume[1]));
  p.scene.technique.build = "feelers";
  EXPECT_EQ(makeRenderPlan(p, Backend::Cpu, ShadowMode::Discrete)
                .stage("shadow_volume")
                ->detail.count("sweep_simd"),
            0u);
}

}  // namespace
}  // namespace vs::test
