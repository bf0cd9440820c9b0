// The meshes' light-space depth map on the GPU is the reference's, bit for bit: both cast the
// same ray from each texel centre and run the same ray-triangle test (rayTriangleHit, edges
// included) on the same tile lists. Pinned on `mixed` and on a plane whose shared diagonal runs
// exactly through texel centres, where the edge test's tie rule alone decides; a strict edge
// test (`>=` as `>`) leaves cracks there and fails.
#include <filesystem>
#include <fstream>
#include <sstream>

#include "frame/shadow_technique.h"
#include "mesh/ray_triangle.h"
#include "parity.h"
#include "shader_sources.h"
#include "test_util.h"

namespace vs::test {
namespace {

constexpr int kMapTexels = 32;  // a power of two: the texel centres' sx = sy is exact
constexpr float kPlaneHalfWidth = 30.0f, kPlaneY = -12.0f;

// A 16^3 ball over a 60 x 60 plane (two triangles sharing the x = z diagonal), lit straight
// from above; the light frame is centred on the x = z = 0 axis, so texel (i, i)'s ray has
// origin x = z exactly and meets the diagonal with an edge side of exactly 0.
PreparedScene sharedEdgeScene() {
  Scene s = headOnScene(0.3, 16);
  s.shading.enabled = true;
  s.light.direction = glm::dvec3(0, 1, 0);
  s.technique.name = "rays-opaque";
  s.technique.mapResolution = kMapTexels;
  MeshDesc m;
  m.builtin = "plane";
  m.translate = glm::dvec3(0, kPlaneY, 0);
  m.scale = glm::dvec3(kPlaneHalfWidth);
  s.meshes.push_back(m);
  const RawGrid ball = makeGrid(ivec3(16), [](int x, int y, int z) {
    return glm::length(glm::dvec3(x, y, z) - glm::dvec3(7.5)) < 5.0 ? 0.8f : 0.0f;
  });
  return prepareScene(s, ball);
}

std::shared_ptr<ShadowState> cpuShadow(const PreparedScene& p) {
  return buildShadowState(p, makeRaycastSetup(p), ShadowMode::Discrete);
}

// The parity run's comparison of the two mesh depth maps.
gpu::ShadowDataDiff meshMapDiff(const PreparedScene& p) {
  gpu::GpuRenderer gpu;
  const gpu::ParityRun run = gpu::runParity(p, gpu, gpu::ParityTolerance{}, 0);
  for (const gpu::ShadowDataDiff& d : run.report.shadowData)
    if (d.what == "mesh depth map") return d;
  ADD_FAILURE() << "no mesh depth map compared";
  return {};
}

// `dir`/strict-edge-shaders: mesh.glsl's edge test with both comparisons strict.
std::string strictEdgeShaderDir(const std::string& dir) {
  namespace fs = std::filesystem;
  const fs::path out = fs::path(dir) / "strict-edge-shaders";
  fs::remove_all(out);
  fs::copy(fs::path(VOLSHADOW_SOURCE_DIR) / "shaders", out);
  std::ifstream in(out / "mesh.glsl");
  std::stringstream text;
  text << in.rdbuf();
  std::string s = text.str();
  for (const auto& [from, to] :
       {std::pair<std::string, std::string>{"e0 >= 0.0 && e1 >= 0.0 && e2 >= 0.0",
                                            "e0 > 0.0 && e1 > 0.0 && e2 > 0.0"},
        {"e0 <= 0.0 && e1 <= 0.0 && e2 <= 0.0", "e0 < 0.0 && e1 < 0.0 && e2 < 0.0"}}) {
    const size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << "mesh.glsl's edge test moved: " << from;
    if (at != std::string::npos) s.replace(at, from.size(), to);
  }
  std::ofstream(out / "mesh.glsl") << s;
  return out.string();
}

TEST(GpuMeshDepthMap, EqualsTheReferenceMapBitwiseOnMixed) {
  // The default 512^2 map of the torus over the ground plane, behind a 16x16 image.
  const PreparedScene p = prepareScene(
      loadScene("builtin:mixed",
                {{"render.width", "16"}, {"render.height", "16"}, {"technique.name", "rays"}}));
  const gpu::ShadowDataDiff d = meshMapDiff(p);
  EXPECT_EQ(d.texels, size_t(512 * 512));
  EXPECT_EQ(d.differing, 0u);
  EXPECT_EQ(d.eventDiffers, 0u);
}

TEST(GpuMeshDepthMap, PlaneWithItsDiagonalThroughTexelCentresHasNoCrackOnEitherSide) {
  const PreparedScene p = sharedEdgeScene();
  const std::shared_ptr<ShadowState> st = cpuShadow(p);
  const LightSpace& ls = st->lightSpace;
  const ivec3 res(kMapTexels, kMapTexels, 1);
  // The premise: texel centres lie exactly on the shared edge (an edge side of exactly 0).
  const vec3 corner0(-kPlaneHalfWidth, kPlaneY, -kPlaneHalfWidth),
      corner2(kPlaneHalfWidth, kPlaneY, kPlaneHalfWidth);
  int onEdge = 0, inside = 0;
  for (int j = 0; j < kMapTexels; ++j)
    for (int i = 0; i < kMapTexels; ++i) {
      vec3 o, d;
      ls.texelRay(i, j, res, o, d);
      onEdge += edgeSide(o, d, corner0, corner2) == Real(0);
      // The closed form: a centre over the plane's inside hits it at its light distance.
      const vec3 below = o + d * (o.y - Real(kPlaneY));
      if (std::abs(below.x) < kPlaneHalfWidth - 1 && std::abs(below.z) < kPlaneHalfWidth - 1) {
        ++inside;
        const Real expected = ls.lightDistance(vec3(below.x, kPlaneY, below.z));
        EXPECT_NEAR(st->meshMap.at(i, j), expected, 1e-5 * expected) << i << ", " << j;
      }
    }
  EXPECT_GE(onEdge, kMapTexels / 2) << "no texel centre on the shared edge: the test is moot";
  EXPECT_GT(inside, kMapTexels * kMapTexels / 4);
  // The GPU's map: the same bits.
  const gpu::ShadowDataDiff d = meshMapDiff(p);
  EXPECT_EQ(d.texels, size_t(kMapTexels * kMapTexels));
  EXPECT_EQ(d.differing, 0u);
}

// The planted folder for one scope: the embedded shaders come back even when a run throws.
struct PlantedShaders {
  explicit PlantedShaders(const std::string& dir) { gpu::useShaderDirectory(dir); }
  ~PlantedShaders() { gpu::useEmbeddedShaders(); }
  PlantedShaders(const PlantedShaders&) = delete;
  PlantedShaders& operator=(const PlantedShaders&) = delete;
};

TEST(GpuMeshDepthMap, AStrictEdgeTestLeavesCracksOnTheSharedEdgeAndFails) {
  const PreparedScene p = sharedEdgeScene();
  gpu::ShadowDataDiff d;
  {
    const PlantedShaders planted(strictEdgeShaderDir(outputDir("gpu_mesh_map")));
    d = meshMapDiff(p);
  }
  // The texels whose centres lie on the diagonal inside the plane miss both triangles.
  EXPECT_GE(d.eventDiffers, size_t(kMapTexels / 2));
  EXPECT_GE(d.differing, d.eventDiffers);
}

}  // namespace
}  // namespace vs::test
