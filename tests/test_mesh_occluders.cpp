// Mesh occluders: primary rays end at meshes, meshes shadow each other and the volume, and the
// volume shadows meshes, each against a closed form or an independent Embree query; meshes load
// from OBJ and PLY; a scene without meshes makes no Embree device.
#include <fstream>

#include "base/error.h"
#include "frame/shadow_technique.h"
#include "mesh/mesh_scene.h"
#include "scene/camera.h"
#include "test_util.h"

namespace vs::test {
namespace {

MeshDesc builtinAt(const std::string& name, glm::dvec3 translate, double scale,
                   glm::dvec3 color = glm::dvec3(0.8)) {
  MeshDesc m;
  m.builtin = name;
  m.translate = translate;
  m.scale = glm::dvec3(scale);
  m.color = color;
  return m;
}

// An invisible volume (alpha 0 everywhere) of 64^3 voxels, box [-32, 32]^3, with meshes.
Scene meshOnlyScene(std::vector<MeshDesc> meshes, glm::dvec3 toLight, int pixels) {
  Scene s;
  s.sourceName = "test";
  s.transfer.keys = {{0.0, {1, 1, 1, 0}}, {1.0, {1, 1, 1, 0}}};
  s.volume.window = glm::dvec2(0, 1);
  s.light.direction = glm::normalize(toLight);
  s.render.width = s.render.height = pixels;
  s.render.background = glm::dvec4(0.0);
  s.meshes = std::move(meshes);
  return s;
}

RawGrid constantGrid(int n, float value) {
  return makeGrid({n, n, n}, [&](int, int, int) { return value; });
}

// The world point of each pixel's first contributing sample (the channels' depth), or nothing.
struct FirstPoints {
  std::vector<vec3> points;
  std::vector<bool> valid;
};
FirstPoints firstPoints(const PreparedScene& p, const Image& img) {
  Camera cam = makeCamera(p.scene.camera, p.volume.extentWorld(), img.width, img.height);
  FirstPoints f;
  const int depth = img.channelIndex("depth");
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      vec3 o, d;
      cam.generateRay(x, y, o, d);
      float t = img.at(x, y, depth);
      f.points.push_back(o + Real(t) * d);
      f.valid.push_back(t >= 0);
    }
  return f;
}

Image renderWith(const PreparedScene& p, ShadowMode mode, RenderStats* stats = nullptr) {
  return renderPrepared(p, mode, 0, stats);
}

TEST(MeshOccluders, SceneWithoutMeshesCreatesNoEmbreeDevice) {
  const int before = meshDevicesCreated();
  Scene s = loadScene("builtin:synthetic", {{"render.width", "16"},
                                            {"render.height", "16"},
                                            {"technique.name", "\"shadow-map\""},
                                            {"technique.resolution", "32"}});
  PreparedScene p = prepareScene(s);
  EXPECT_EQ(p.meshes, nullptr);
  RenderStats st;
  renderWith(p, ShadowMode::Discrete, &st);
  renderWith(p, ShadowMode::Exact);
  EXPECT_EQ(meshDevicesCreated(), before);
  EXPECT_EQ(st.meshHits, 0u);
  // The counter does count: a scene with a mesh makes exactly one device.
  PreparedScene withMesh = prepareScene(
      meshOnlyScene({builtinAt("box", {0, 0, 0}, 5)}, {0, 1, 0}, 8), constantGrid(8, 0));
  EXPECT_NE(withMesh.meshes, nullptr);
  EXPECT_EQ(meshDevicesCreated(), before + 1);
}

TEST(MeshOccluders, PrimaryRaysEndAtThePlaneWithItsPhongColour) {
  Scene s =
      meshOnlyScene({builtinAt("plane", {0, -10, 0}, 200, {0.5, 0.6, 0.7})}, {0.3, 1, 0.2}, 24);
  s.camera.position = glm::dvec3(40, 150, 90);
  PreparedScene p = prepareScene(s, constantGrid(64, 0));
  RenderStats st;
  Image img = renderWith(p, ShadowMode::Discrete, &st);
  Camera cam = makeCamera(s.camera, p.volume.extentWorld(), 24, 24);
  const glm::dvec3 L = glm::normalize(s.light.direction), albedo(0.5, 0.6, 0.7);
  int hits = 0;
  for (int y = 0; y < 24; ++y)
    for (int x = 0; x < 24; ++x) {
      vec3 o, d;
      cam.generateRay(x, y, o, d);
      if (d.y >= 0) continue;
      const double t = (-10.0 - o.y) / d.y;  // the plane y = -10, analytically
      if (std::abs(o.x + t * d.x) > 190 || std::abs(o.z + t * d.z) > 190) continue;
      ++hits;
      EXPECT_NEAR(img.at(x, y, img.channelIndex("depth")), t, 1e-3 * t) << x << "," << y;
      // Phong with n = +y: ambient + diffuse n.L + specular (r.v)^shininess, no shadow.
      glm::dvec3 n(0, 1, 0), v = -glm::dvec3(d), r = 2 * glm::dot(n, L) * n - L;
      double spec = s.shading.specular * std::pow(std::max(glm::dot(r, v), 0.0), 32.0);
      for (int c = 0; c < 3; ++c) {
        double want =
            s.shading.ambient * albedo[c] + s.shading.diffuse * glm::dot(n, L) * albedo[c] + spec;
        EXPECT_NEAR(img.at(x, y, c), want, 1e-5) << x << "," << y << " channel " << c;
      }
      EXPECT_EQ(img.at(x, y, 3), 1.0f);
    }
  EXPECT_GT(hits, 200);
  EXPECT_EQ(st.meshHits, uint64_t(hits));
}

// A box of half-size 10 at height 20 over a plane at y = -25, lit from straight above: the
// box's shadow on the plane is the square |x|, |z| < 10. Pixels on the plane within 1.5 world
// units of the square's edge (the mesh depth map's texels are 0.4 wide) are not judged.
void expectBoxShadowOnPlane(const std::string& technique, ShadowMode mode) {
  Scene s = meshOnlyScene({builtinAt("plane", {0, -25, 0}, 60), builtinAt("box", {0, 20, 0}, 10)},
                          {0, 1, 0}, 64);
  s.camera.position = glm::dvec3(30, 140, 110);
  s.technique.name = technique;
  s.technique.mapResolution = 256;
  PreparedScene p = prepareScene(s, constantGrid(64, 0));
  Image img = renderWith(p, mode);
  FirstPoints f = firstPoints(p, img);
  const int shadow = img.channelIndex("shadow");
  int inside = 0, outside = 0, wrong = 0;
  for (size_t k = 0; k < f.points.size(); ++k) {
    vec3 q = f.points[k];
    if (!f.valid[k] || std::abs(q.y + 25) > 1e-2) continue;  // not on the plane
    double edge = std::max(std::abs(q.x), std::abs(q.z));
    if (std::abs(edge - 10) < 1.5) continue;
    float want = edge < 10 ? 0.0f : 1.0f;
    (edge < 10 ? inside : outside)++;
    if (img.pixels[k * img.channels.size() + size_t(shadow)] != want) ++wrong;
  }
  EXPECT_GT(inside, 30) << technique;
  EXPECT_GT(outside, 300) << technique;
  EXPECT_EQ(wrong, 0) << technique << " " << shadowModeName(mode);
}

TEST(MeshOccluders, BoxShadowsThePlaneUnderItInEveryTechnique) {
  for (const char* t : {"rays-opaque", "rays", "rays-opaque-cached", "rays-cached", "shadow-map",
                        "deep-shadow-map", "deep-shadow-map-cached"}) {
    expectBoxShadowOnPlane(t, ShadowMode::Discrete);
  }
  expectBoxShadowOnPlane("rays", ShadowMode::Exact);
  expectBoxShadowOnPlane("rays-opaque", ShadowMode::Exact);
  expectBoxShadowOnPlane("rays", ShadowMode::ExactShadows);
  expectBoxShadowOnPlane("shadow-map", ShadowMode::ExactShadows);
}

// A plane under a homogeneous slab of height H (the whole 32^3 volume box) lit from straight
// above receives the slab's transmittance: discrete `rays` takes n = H / dt_s + 1 feeler
// samples from the box's entry face to its exit face, S = (1 - a_c)^n; exact is
// exp(-sigma H) = (1 - a)^(H / dt_ref).
TEST(MeshOccluders, PlaneUnderAHomogeneousSlabReceivesItsTransmittance) {
  const double a = 0.02;
  Scene s = meshOnlyScene({builtinAt("plane", {0, -40, 0}, 12)}, {0, 1, 0}, 24);
  s.transfer.keys = {{0.0, {1, 1, 1, a}}, {1.0, {1, 1, 1, a}}};
  s.camera.position = glm::dvec3(0, -200, 1);  // below the plane, looking up at it
  s.technique.name = "rays";
  s.technique.feelerStepVoxels = 0.5;
  PreparedScene p = prepareScene(s, constantGrid(32, 0.5f));
  const double H = 32, dt = 0.5;
  const int n = int(std::floor(H / dt + 1e-4)) + 1;
  const double discrete = std::pow(1 - (1 - std::pow(1 - a, dt)), n);
  const double exact = std::pow(1 - a, H);
  for (ShadowMode mode : {ShadowMode::Discrete, ShadowMode::Exact}) {
    Image img = renderWith(p, mode);
    FirstPoints f = firstPoints(p, img);
    int judged = 0;
    for (size_t k = 0; k < f.points.size(); ++k) {
      vec3 q = f.points[k];
      if (!f.valid[k] || std::abs(q.y + 40) > 1e-2 || std::abs(q.x) > 10 || std::abs(q.z) > 10)
        continue;
      ++judged;
      float S = img.pixels[k * img.channels.size() + size_t(img.channelIndex("shadow"))];
      if (mode == ShadowMode::Discrete)
        EXPECT_NEAR(S, discrete, 2e-5);
      else
        EXPECT_NEAR(S, exact, 1e-5);
    }
    EXPECT_GT(judged, 30);
  }
  // The two differ by more than the tolerances: the test tells them apart.
  EXPECT_GT(std::abs(discrete - exact), 1e-3);
}

// In `mixed`, the torus's shadow on the engine and its fins lies where an Embree occlusion
// query against the torus alone says: every sample robustly inside the torus's shadow (the
// query agrees at points 1.5 map texels to either side in the map plane) has S = 0 and every
// sample robustly outside it keeps the shadow it has without the torus.
TEST(MeshOccluders, TorusShadowInMixedLandsWhereEmbreeSays) {
  const std::vector<Override> common = {
      {"render.width", "96"}, {"render.height", "96"}, {"technique.name", "\"rays-opaque\""}};
  Scene withTorus = loadScene("builtin:mixed", common);
  ASSERT_EQ(withTorus.meshes.size(), 2u);
  Scene planeOnly = withTorus;
  planeOnly.meshes.pop_back();
  Scene torusOnly = withTorus;
  torusOnly.meshes.erase(torusOnly.meshes.begin());
  PreparedScene pA = prepareScene(withTorus), pB = prepareScene(planeOnly);
  MeshScene torus(loadMeshes(torusOnly.meshes, "test"));
  Image A = renderWith(pA, ShadowMode::Discrete), B = renderWith(pB, ShadowMode::Discrete);

  RaycastSetup setup = makeRaycastSetup(pA);
  auto stA = buildShadowState(pA, setup, ShadowMode::Discrete);
  const LightSpace& ls = stA->lightSpace;
  const vec3 L = ls.toLightWorld;
  const Real texel = Real(2) * ls.radius / Real(withTorus.technique.mapResolution);
  auto shadowedByTorus = [&](vec3 q) { return torus.occluded(q, L, Real(0.05), Real(1e30)); };
  FirstPoints fA = firstPoints(pA, A), fB = firstPoints(pB, B);
  const int sh = A.channelIndex("shadow");
  int inShadow = 0, wrongIn = 0, wrongOut = 0, lostWithoutTorus = 0;
  for (size_t k = 0; k < fA.points.size(); ++k) {
    if (!fA.valid[k] || !fB.valid[k] || glm::length(fA.points[k] - fB.points[k]) > 1e-3) continue;
    vec3 q = fA.points[k];
    bool here = shadowedByTorus(q), robust = true;
    for (vec3 dq : {ls.rightWorld, -ls.rightWorld, ls.upWorld, -ls.upWorld})
      robust &= shadowedByTorus(q + Real(1.5) * texel * dq) == here;
    if (!robust) continue;
    float sA = A.pixels[k * A.channels.size() + size_t(sh)];
    float sB = B.pixels[k * B.channels.size() + size_t(sh)];
    if (here) {
      ++inShadow;
      if (sA != 0.0f) ++wrongIn;
      if (sB != 0.0f) ++lostWithoutTorus;
    } else if (sA != sB) {
      ++wrongOut;
    }
  }
  EXPECT_GT(inShadow, 40);
  EXPECT_EQ(wrongIn, 0);
  EXPECT_EQ(wrongOut, 0);
  // Without the torus many of those samples are lit (the rest lie in the fins' own shadow): the
  // check can fail.
  EXPECT_GT(lostWithoutTorus, 20);
}

TEST(MeshFiles, ObjAndPlyLoadTheirTrianglesAndTheTransform) {
  std::string dir = outputDir("meshes");
  {
    std::ofstream obj(dir + "/quad.obj");
    obj << "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
    std::ofstream ply(dir + "/tri.ply");
    ply << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
           "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
           "end_header\n0 0 0\n2 0 0\n0 3 0\n3 0 1 2\n";
  }
  MeshDesc obj, ply;
  obj.file = dir + "/quad.obj";
  obj.translate = glm::dvec3(10, 0, 0);
  ply.file = dir + "/tri.ply";
  ply.scale = glm::dvec3(2);
  auto meshes = loadMeshes({obj, ply}, "test");
  ASSERT_EQ(meshes.size(), 2u);
  EXPECT_EQ(meshes[0].triangles.size(), 2u);
  EXPECT_EQ(meshes[1].triangles.size(), 1u);
  glm::vec3 lo(1e9f), hi(-1e9f);
  for (auto q : meshes[0].positionsWorld) lo = glm::min(lo, q), hi = glm::max(hi, q);
  EXPECT_EQ(lo, glm::vec3(10, 0, 0));
  EXPECT_EQ(hi, glm::vec3(11, 1, 0));
  float top = 0;
  for (auto q : meshes[1].positionsWorld) top = std::max(top, q.y);
  EXPECT_EQ(top, 6.0f);
}

TEST(MeshFiles, UnreadableMeshNamesTheFileAndField) {
  std::string dir = outputDir("meshes");
  const std::string header =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  // Assimp alone hangs on the first and aborts on the second.
  { std::ofstream(dir + "/garbage.ply") << "ply\nformat ascii 1.0\nelement vertex 3\ngarbage\n"; }
  { std::ofstream(dir + "/truncated.ply") << header << "0 0 0\n"; }
  { std::ofstream(dir + "/bad_index.ply") << header << "0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"; }
  {
    std::ofstream(dir + "/truncated_binary.ply")
        << "ply\nformat binary_little_endian 1.0\nelement vertex 3000000\nproperty float x\n"
           "property float y\nproperty float z\nend_header\nabc";
  }
  { std::ofstream(dir + "/empty.obj") << "# nothing\n"; }
  { std::ofstream(dir + "/bad_index.obj") << "v 0 0 0\nv 1 0 0\nf 1 2 9\n"; }
  for (const char* name : {"garbage.ply", "truncated.ply", "bad_index.ply", "truncated_binary.ply",
                           "empty.obj", "bad_index.obj"}) {
    MeshDesc m;
    m.file = dir + "/" + name;
    try {
      loadMeshes({m}, "test");
      ADD_FAILURE() << name << " loaded";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("meshes[0].file"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace vs::test
