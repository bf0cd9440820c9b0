// Sparse shadow volumes: a cached technique computes only the cells a sample that
// asks for S can fetch. Every output byte matches `render.leave_out=false`, which builds every
// cell; a mask without the trilinear reach, or without a pre-integrated segment's reach,
// fetches a cell never built.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>

#include "frame/render_plan.h"
#include "techniques/shadow_volume_sparse.h"
#include "test_util.h"

namespace vs::test {
namespace {

constexpr int kVoxels = 32;
constexpr int kHalfResolution = kVoxels / 2;  // a shadow cell spans two texels
constexpr double kWideView = 48.0;            // world units: rays through the empty corners too
// The mask may exceed the cells a lattice of samples reads by this factor (the cells at the edge
// of the material whose reading sample falls between lattice points).
constexpr double kTightness = 1.25;
constexpr const char* kCached[] = {"rays-cached", "rays-opaque-cached", "deep-shadow-map-cached"};

// Intensity 0 outside a ball of radius 0.3 of the box, 1 at its centre: the corner and edge
// blocks are empty under a ramp from alpha 0.
float ballField(int x, int y, int z) {
  const glm::dvec3 c(kVoxels * 0.5);
  const double r = glm::length((glm::dvec3(x, y, z) + 0.5 - c) / double(kVoxels));
  return float(std::max(0.0, 1.0 - r / 0.3));
}

// Intensity 1 for texels x <= kSlabLastTexel, 0 beyond: block 0 along x holds material and
// blocks 1.. are empty, while samples in (kSlabLastTexel, kSlabLastTexel + 1) still have alpha.
constexpr int kSlabLastTexel = 6;
float slabField(int x, int, int) { return x <= kSlabLastTexel ? 1.0f : 0.0f; }

PreparedScene litScene(const std::string& technique, float (*field)(int, int, int),
                       const std::function<void(Scene&)>& edit = {}) {
  const ivec3 dims(kVoxels);
  RawGrid grid = makeGrid(dims, [&](int x, int y, int z) { return field(x, y, z); });
  Scene s = headOnScene(0.0, 16);
  s.camera.orthoWidth = kWideView;
  s.shading.enabled = true;
  s.transfer.keys = {{0.0, {1, 1, 1, 0.0}}, {1.0, {1, 1, 1, 0.8}}};
  s.technique.name = technique;
  if (edit) edit(s);
  return prepareScene(s, grid);
}

struct Frame {
  Image image;
  RenderStats stats;
};

Frame renderWith(PreparedScene p, bool leaveOut) {
  p.scene.render.leaveOut = leaveOut;
  Frame f;
  f.image = renderPrepared(p, ShadowMode::Discrete, 0, &f.stats);
  return f;
}

double counter(const RenderStats& st, const char* name) {
  return st.plan.stage("shadow_volume")->counters[name].get<double>();
}

void halfResolution(Scene& s) { s.technique.shadowVolumeResolution = ivec3(kHalfResolution); }

TEST(SparseShadowVolume, EveryOutputByteMatchesTheFullBuild) {
  for (auto field : {ballField, slabField})
    for (const char* technique : kCached)
      for (bool half : {false, true}) {
        PreparedScene p = litScene(technique, field, half ? halfResolution : nullptr);
        ASSERT_GT(p.skip.emptyCount(), 0u);
        Frame on = renderWith(p, true), off = renderWith(p, false);
        ASSERT_TRUE(on.stats.plan.sparseShadowVolume) << technique;
        EXPECT_FALSE(off.stats.plan.sparseShadowVolume) << technique;
        EXPECT_LT(counter(on.stats, "fraction_built"), 1.0) << technique << " half " << half;
        EXPECT_EQ(counter(off.stats, "fraction_built"), 1.0) << technique;
        EXPECT_LT(on.stats.shadowCellsBuilt, off.stats.shadowCellsBuilt) << technique;
        EXPECT_TRUE(imagesIdentical(on.image, off.image, std::string("sparse_") + technique))
            << technique << " half " << half;
      }
}

// The cells a pre-integrated march of `stepVoxels` reads, rendered sparse and dense.
void preintegratedScene(Scene& s, double stepVoxels) {
  s.transfer.preintegrated = true;
  s.render.stepVoxels = stepVoxels;
}

TEST(SparseShadowVolume, PreintegratedSegmentsReadTheirNextSamplesCells) {
  for (double step : {0.5, 2.0}) {
    PreparedScene p =
        litScene("rays-cached", ballField, [&](Scene& s) { preintegratedScene(s, step); });
    ASSERT_TRUE(p.preint.valid());
    Frame on = renderWith(p, true), off = renderWith(p, false);
    ASSERT_TRUE(on.stats.plan.sparseShadowVolume);
    EXPECT_EQ(on.stats.plan.shadowVolumeSegmentTexels, segmentReachTexels(step));
    EXPECT_LT(counter(on.stats, "fraction_built"), 1.0) << step;
    // The segment's reach builds more than the post-classified share.
    EXPECT_GT(counter(on.stats, "fraction_built"), counter(on.stats, "readable_share")) << step;
    EXPECT_TRUE(imagesIdentical(on.image, off.image, "sparse_preintegrated")) << step;
  }
}

// The independent oracle: the shadow cells that lookups from a fine lattice of positions of
// non-zero alpha fetch (every cell a real sample reads, up to the lattice's spacing).
constexpr int kLatticePerTexel = 3;
std::vector<uint8_t> cellsReadFromLattice(const PreparedScene& p, ivec3 res) {
  const RaycastSetup s = makeRaycastSetup(p);
  std::vector<uint8_t> read(size_t(res.x) * res.y * res.z, 0);
  const ivec3 n = p.volume.dims * kLatticePerTexel;
  for (int z = 0; z < n.z; ++z)
    for (int y = 0; y < n.y; ++y)
      for (int x = 0; x < n.x; ++x) {
        const vec3 tex = (vec3(Real(x), Real(y), Real(z)) + Real(0.5)) / vec3(n);
        if (sampleTransfer(s.transfer, sampleVolume(s.volume, tex)).a <= Real(0)) continue;
        const ivec3 base = ivec3(glm::floor(tex * vec3(res) - Real(0.5)));
        for (int dz = 0; dz < 2; ++dz)
          for (int dy = 0; dy < 2; ++dy)
            for (int dx = 0; dx < 2; ++dx) {
              const ivec3 c = glm::clamp(base + ivec3(dx, dy, dz), ivec3(0), res - 1);
              read[size_t(c.x) + size_t(res.x) * (size_t(c.y) + size_t(res.y) * c.z)] = 1;
            }
      }
  return read;
}

TEST(SparseShadowVolume, TheCellsBuiltAreTheCellsSamplesOfNonZeroAlphaRead) {
  for (bool half : {false, true}) {
    PreparedScene p = litScene("rays-cached", ballField, half ? halfResolution : nullptr);
    const ivec3 res = half ? ivec3(kHalfResolution) : p.volume.dims;
    Frame on = renderWith(p, true);
    // The counters agree: the build's mask is the readable share.
    EXPECT_EQ(counter(on.stats, "fraction_built"), counter(on.stats, "readable_share"));
    const std::vector<uint8_t> mask = cellsAlphaSamplesRead(p.volume, p.table, res),
                               lattice = cellsReadFromLattice(p, res);
    EXPECT_EQ(on.stats.shadowCellsBuilt, countCells(mask));
    size_t missed = 0;
    for (size_t k = 0; k < mask.size(); ++k) missed += lattice[k] && !mask[k];
    EXPECT_EQ(missed, 0u) << "half " << half;  // conservative: every cell read is built
    // And tight: the mask holds few cells no lattice sample reads (its one-cell boundary).
    EXPECT_LT(double(countCells(mask)), kTightness * double(countCells(lattice)))
        << "half " << half;
    EXPECT_LT(countCells(mask), mask.size());
  }
}

TEST(SparseShadowVolume, MeshesBuildEveryCellWithOrWithoutTheGrid) {
  // The per-cell mask needs no empty-space grid: a sample of alpha 0 asks for no S either way.
  PreparedScene noGrid =
      litScene("rays-cached", ballField, [](Scene& s) { s.render.emptySpaceSkipping = false; });
  Frame f = renderWith(noGrid, true), full = renderWith(noGrid, false);
  EXPECT_TRUE(f.stats.plan.sparseShadowVolume);
  EXPECT_LT(counter(f.stats, "fraction_built"), 1.0);
  EXPECT_TRUE(imagesIdentical(f.image, full.image, "sparse_without_grid"));
  PreparedScene wall = litScene("rays-cached", ballField, [](Scene& s) {
    MeshDesc m;
    m.builtin = "plane";
    s.meshes.push_back(m);
  });
  RenderPlan plan = makeRenderPlan(wall, Backend::Cpu, ShadowMode::Discrete);
  EXPECT_FALSE(plan.sparseShadowVolume);
  EXPECT_NE(plan.stage("shadow_volume")->detail["sparse_reason"].get<std::string>().find("mesh"),
            std::string::npos);
  EXPECT_FALSE(
      makeRenderPlan(litScene("rays-cached", ballField), Backend::Gpu, ShadowMode::Discrete)
          .sparseShadowVolume);
}

// Rays down -z at continuous texel x in (kSlabLastTexel + 0.5, kSlabLastTexel + 1): every
// shaded sample's shadow lookup at half resolution has base cell 3 and blends cell 4 with a
// non-zero weight, and cell 4 lies past block 0's last base cell.
std::vector<PixelResult> slabRays(const RaycastSetup& s, const ShadowState& st) {
  constexpr int kColumns = 4, kRows = 8;
  std::vector<PixelResult> out;
  RayCounters counters;
  auto lookup = [&](vec3 q, int*) { return shadowVolumeLookup(st.volumeTexture, s, q); };
  for (int i = 0; i < kColumns; ++i)
    for (int j = 0; j < kRows; ++j) {
      const Real u = Real(kSlabLastTexel) + Real(0.55) + Real(0.1) * Real(i);
      const Real x =
          s.boxMinWorld.x + (u + Real(0.5)) / Real(kVoxels) * (s.boxMaxWorld.x - s.boxMinWorld.x);
      const Real y = s.boxMinWorld.y +
                     (Real(j) + Real(0.5)) / Real(kRows) * (s.boxMaxWorld.y - s.boxMinWorld.y);
      out.push_back(castRay(s, vec3(x, y, Real(1000)), vec3(0, 0, -1), counters, lookup));
    }
  EXPECT_GT(counters.shaded, 0u);
  return out;
}

bool sameResult(const PixelResult& a, const PixelResult& b) {
  return std::memcmp(&a.rgba, &b.rgba, sizeof a.rgba) == 0 &&
         std::memcmp(&a.shadowFirst, &b.shadowFirst, sizeof a.shadowFirst) == 0;
}

TEST(SparseShadowVolume, AMaskWithoutTheTrilinearReachChangesAPixel) {
  PreparedScene p = litScene("rays-cached", slabField, halfResolution);
  const RaycastSetup setup = makeRaycastSetup(p);
  RenderPlan plan = makeRenderPlan(p, Backend::Cpu, ShadowMode::Discrete);
  ASSERT_TRUE(plan.sparseShadowVolume);
  RenderPlan full = plan, tooSmall = plan;
  full.sparseShadowVolume = false;
  tooSmall.shadowVolumeReachCells = 0;
  const auto stFull = buildShadowState(p, setup, full), stSparse = buildShadowState(p, setup, plan),
             stSmall = buildShadowState(p, setup, tooSmall);
  EXPECT_LT(stSmall->shadowCellsBuilt, stSparse->shadowCellsBuilt);
  const std::vector<PixelResult> a = slabRays(setup, *stFull), b = slabRays(setup, *stSparse),
                                 c = slabRays(setup, *stSmall);
  int changedBySmall = 0;
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_TRUE(sameResult(a[k], b[k])) << "ray " << k;
    changedBySmall += !sameResult(a[k], c[k]);
  }
  EXPECT_GT(changedBySmall, 0);
}

// Rays down -z through a lattice over the box face.
std::vector<PixelResult> boxRays(const RaycastSetup& s, const ShadowState& st) {
  constexpr int kRaysPerAxis = 24;
  std::vector<PixelResult> out;
  RayCounters counters;
  auto lookup = [&](vec3 q, int*) { return shadowVolumeLookup(st.volumeTexture, s, q); };
  for (int i = 0; i < kRaysPerAxis; ++i)
    for (int j = 0; j < kRaysPerAxis; ++j) {
      const vec3 f((Real(i) + Real(0.5)) / Real(kRaysPerAxis),
                   (Real(j) + Real(0.5)) / Real(kRaysPerAxis), Real(0));
      const vec3 q = s.boxMinWorld + f * (s.boxMaxWorld - s.boxMinWorld);
      out.push_back(castRay(s, vec3(q.x, q.y, Real(1000)), vec3(0, 0, -1), counters, lookup));
    }
  EXPECT_GT(counters.shaded, 0u);
  return out;
}

TEST(SparseShadowVolume, AMaskWithoutThePreintegratedSegmentsReachChangesAPixel) {
  constexpr double kLongStep = 2.0;  // voxels: a segment's back lies two texels on
  PreparedScene p =
      litScene("rays-cached", ballField, [](Scene& s) { preintegratedScene(s, kLongStep); });
  const RaycastSetup setup = makeRaycastSetup(p);
  RenderPlan plan = makeRenderPlan(p, Backend::Cpu, ShadowMode::Discrete);
  ASSERT_TRUE(plan.sparseShadowVolume);
  ASSERT_GT(plan.shadowVolumeSegmentTexels, 0);
  RenderPlan full = plan, tooSmall = plan;
  full.sparseShadowVolume = false;
  tooSmall.shadowVolumeSegmentTexels = 0;
  const auto stFull = buildShadowState(p, setup, full), stSparse = buildShadowState(p, setup, plan),
             stSmall = buildShadowState(p, setup, tooSmall);
  EXPECT_LT(stSmall->shadowCellsBuilt, stSparse->shadowCellsBuilt);
  const std::vector<PixelResult> a = boxRays(setup, *stFull), b = boxRays(setup, *stSparse),
                                 c = boxRays(setup, *stSmall);
  int changedBySmall = 0;
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_TRUE(sameResult(a[k], b[k])) << "ray " << k;
    changedBySmall += !sameResult(a[k], c[k]);
  }
  EXPECT_GT(changedBySmall, 0);
}

// The figures README "Render plan" quotes (heavy: run by hand with
// --gtest_also_run_disabled_tests --gtest_filter='SparseShadowVolume.DISABLED_*'): engine,
// rays-cached, 64x64 pixels, shadow volume at a quarter of the volume's resolution, four frames
// alternating render.leave_out false and true; prints one JSON line per frame.
TEST(SparseShadowVolume, DISABLED_EngineBuiltFractionAndBuildTime) {
  PreparedScene p = prepareScene(loadScene("builtin:engine"));
  p.scene.technique.name = "rays-cached";
  p.scene.render.width = p.scene.render.height = 64;
  // VOLSHADOW_SPARSE_DIVISOR: the shadow volume at dims / divisor (default 4).
  const char* divisor = std::getenv("VOLSHADOW_SPARSE_DIVISOR");
  p.scene.technique.shadowVolumeResolution = p.volume.dims / (divisor ? std::atoi(divisor) : 4);
  Image images[2];
  for (int frame = 0; frame < 4; ++frame) {
    const bool leaveOut = frame % 2 == 1;
    Frame f = renderWith(p, leaveOut);
    images[leaveOut] = f.image;
    const nlohmann::json& c = f.stats.plan.stage("shadow_volume")->counters;
    std::printf("{\"leave_out\": %s, \"build_ms\": %.1f, \"counters\": %s}\n",
                leaveOut ? "true" : "false", f.stats.shadowBuildMs, c.dump().c_str());
  }
  EXPECT_TRUE(imagesIdentical(images[1], images[0], "sparse_engine"));
}

}  // namespace
}  // namespace vs::test
