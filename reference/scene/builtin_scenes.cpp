#include "scene/builtin_scenes.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <functional>

#include "base/error.h"

namespace vs {
namespace {

using glm::dvec3;
using nlohmann::json;

// Anti-aliased occupancy from a signed distance in voxels: 1 inside, 0 outside, a one-voxel
// linear ramp across the surface (a band-limited edge, as a scanner would give).
double coverage(double sd) { return std::clamp(0.5 - sd, 0.0, 1.0); }

double sdBox(dvec3 p, dvec3 centre, dvec3 half) {
  dvec3 q = glm::abs(p - centre) - half;
  return glm::length(glm::max(q, dvec3(0.0))) + std::min(std::max(q.x, std::max(q.y, q.z)), 0.0);
}
double sdSphere(dvec3 p, dvec3 centre, double r) { return glm::length(p - centre) - r; }
// Infinite cylinder along z through (cx, cy).
double sdCylinderZ(dvec3 p, double cx, double cy, double r) {
  return std::sqrt((p.x - cx) * (p.x - cx) + (p.y - cy) * (p.y - cy)) - r;
}
double sdCylinderX(dvec3 p, double cy, double cz, double r) {
  return std::sqrt((p.y - cy) * (p.y - cy) + (p.z - cz) * (p.z - cz)) - r;
}

// Integer hash to [0,1): a lattice of reproducible random values.
double hash3(int x, int y, int z) {
  uint32_t h = uint32_t(x) * 0x8da6b343u ^ uint32_t(y) * 0xd8163841u ^ uint32_t(z) * 0xcb1ab31fu;
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  h ^= h >> 15;
  return double(h & 0xffffffu) / double(0x1000000);
}

double valueNoise(dvec3 p) {
  dvec3 b = glm::floor(p);
  dvec3 f = p - b;
  dvec3 w = f * f * (3.0 - 2.0 * f);  // smoothstep fade keeps the field C1 across cells
  int x = int(b.x), y = int(b.y), z = int(b.z);
  double c[2][2][2];
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 2; ++i) c[k][j][i] = hash3(x + i, y + j, z + k);
  auto l = [](double a, double b, double t) { return a + t * (b - a); };
  return l(l(l(c[0][0][0], c[0][0][1], w.x), l(c[0][1][0], c[0][1][1], w.x), w.y),
           l(l(c[1][0][0], c[1][0][1], w.x), l(c[1][1][0], c[1][1][1], w.x), w.y), w.z);
}

double fbm(dvec3 p) {
  double sum = 0, amp = 0.5;
  for (int o = 0; o < 5; ++o) {
    sum += amp * valueNoise(p);
    p *= 2.03;
    amp *= 0.5;
  }
  return sum;  // in [0, ~0.97)
}

RawGrid fill(ivec3 dims, const std::function<double(dvec3)>& f) {
  RawGrid g;
  g.dims = dims;
  g.type = VoxelType::Float32;
  g.values.resize(size_t(dims.x) * dims.y * dims.z);
  tbb::parallel_for(0, dims.z, [&](int z) {
    for (int y = 0; y < dims.y; ++y)
      for (int x = 0; x < dims.x; ++x)
        g.values[size_t(x) + size_t(dims.x) * (size_t(y) + size_t(dims.y) * z)] =
            float(std::clamp(f(dvec3(x, y, z) + 0.5), 0.0, 1.0));
  });
  return g;
}

// Intensity bands shared by the synthetic scenes: semi-transparent 0.35, wall 0.8, opaque 1.
RawGrid synthetic() {
  return fill({128, 128, 128}, [](dvec3 p) {
    double wall = 0.8 * coverage(sdBox(p, {64, 64, 12}, {60, 60, 5}));
    double box = 1.0 * coverage(sdBox(p, {42, 52, 72}, {14, 14, 14}));
    double ball = 0.35 * coverage(sdSphere(p, {86, 70, 70}, 20));
    return std::max(wall, std::max(box, ball));
  });
}

RawGrid balls() {
  return fill({256, 256, 256}, [](dvec3 p) {
    double floor = 0.8 * coverage(sdBox(p, {128, 16, 128}, {120, 8, 120}));
    double wall = 0.8 * coverage(sdBox(p, {128, 128, 16}, {120, 120, 8}));
    double big = 0.35 * coverage(sdSphere(p, {128, 88, 120}, 60));
    double left = 1.0 * coverage(sdSphere(p, {60, 56, 190}, 32));
    double right = 1.0 * coverage(sdSphere(p, {196, 64, 180}, 40));
    return std::max({floor, wall, big, left, right});
  });
}

// A machined two-cylinder block: aluminium body (0.5) with bores, bolt holes and cooling fins,
// steel liners and a shaft (1.0).
RawGrid engine() {
  return fill({256, 256, 128}, [](dvec3 p) {
    double body = sdBox(p, {128, 122, 64}, {96, 82, 40}) - 4.0;  // rounded by 4 voxels
    double fins = 1e9;
    if (p.y > 200 && p.y < 236)
      for (int i = 0; i < 12; ++i)
        fins = std::min(fins, sdBox(p, {46.0 + 15.0 * i, 218, 64}, {3, 18, 34}));
    body = std::min(body, fins);
    double bores = std::min(sdCylinderZ(p, 90, 130, 34), sdCylinderZ(p, 166, 130, 34));
    double bolts = 1e9;
    for (double bx : {44.0, 212.0})
      for (double by : {52.0, 192.0}) bolts = std::min(bolts, sdCylinderZ(p, bx, by, 6));
    double shaftBore = sdCylinderX(p, 60, 64, 16);
    double aluminium = std::max(body, -std::min({bores, bolts, shaftBore}));
    double liners =
        std::max(std::min(sdCylinderZ(p, 90, 130, 40), sdCylinderZ(p, 166, 130, 40)), -bores);
    liners = std::max(liners, std::abs(p.z - 64) - 44);
    double shaft = std::max(sdCylinderX(p, 60, 64, 10), std::abs(p.x - 128) - 118);
    double steel = std::min(liners, shaft);
    return std::max(0.5 * coverage(aluminium), 1.0 * coverage(steel));
  });
}

// Semi-transparent cloud: fBm noise in a squashed ellipsoid with a sharp flat base.
RawGrid cloud() {
  return fill({160, 128, 128}, [](dvec3 p) {
    dvec3 c(80, 60, 64);
    dvec3 q = (p - c) / dvec3(72, 44, 56);
    double shape = 1.0 - glm::length(q);
    double n = fbm(p / 14.0);
    double d = 2.2 * (shape + 0.9 * n - 0.55);
    if (p.y < 34) d = 0;  // the flat base: a discontinuity the renderer must resolve
    return std::clamp(d, 0.0, 1.0);
  });
}

json key(double x, double r, double g, double b, double a) { return json::array({x, r, g, b, a}); }

json baseScene(const std::string& volume, json keys, double azimuth, double elevation) {
  return {
      {"volume", {{"builtin", volume}, {"window", {0.0, 1.0}}}},
      {"transfer_function", {{"table_size", 256}, {"keys", keys}}},
      {"camera",
       {{"type", "perspective"},
        {"fov", 30.0},
        {"orbit", {{"azimuth", azimuth}, {"elevation", elevation}}}}},
      {"light", {{"type", "directional"}, {"direction", {0.5, 0.8, 0.6}}}},
      {"render",
       {{"width", 512}, {"height", 512}, {"step", 0.5}, {"background", {0.08, 0.08, 0.1, 1.0}}}},
  };
}

json syntheticKeys() {
  // Semi-transparent blue ball around 0.35; opaque from 0.72, grey at the wall's 0.8 turning
  // purple towards the box's 1.0. The colour ramps continuously so that the box's edge, whose
  // values pass through the wall's band, shades smoothly instead of banding by sample phase.
  return json::array(
      {key(0.0, 0, 0, 0, 0), key(0.2, 0.3, 0.5, 1.0, 0.0), key(0.3, 0.3, 0.5, 1.0, 0.06),
       key(0.45, 0.3, 0.5, 1.0, 0.06), key(0.55, 0.3, 0.5, 1.0, 0.0), key(0.65, 0.8, 0.8, 0.8, 0.0),
       key(0.72, 0.8, 0.8, 0.8, 1.0), key(0.82, 0.8, 0.8, 0.8, 1.0), key(1.0, 0.6, 0.2, 0.7, 1.0)});
}

}  // namespace

const std::vector<BuiltinSceneInfo>& builtinScenes() {
  static const std::vector<BuiltinSceneInfo> list = {
      {"synthetic",
       "128^3: an opaque box and a semi-transparent ball before a wall (paper Fig. 4)"},
      {"balls", "256^3: opaque and semi-transparent balls on a floor before a wall (paper Fig. 6)"},
      {"engine", "256x256x128: a machined block, aluminium and steel, bores, holes and fins"},
      {"cloud", "160x128x128: semi-transparent fBm cloud with soft edges and a sharp flat base"},
      {"mixed", "engine standing on a ground plane, a torus above casting its shadow into it"},
  };
  return list;
}

const std::vector<std::string>& builtinVolumeNames() {
  static const std::vector<std::string> names = {"synthetic", "balls", "engine", "cloud"};
  return names;
}

bool isBuiltinVolume(const std::string& name) {
  const auto& n = builtinVolumeNames();
  return std::find(n.begin(), n.end(), name) != n.end();
}

RawGrid generateBuiltinVolume(const std::string& name) {
  if (name == "synthetic") return synthetic();
  if (name == "balls") return balls();
  if (name == "engine") return engine();
  if (name == "cloud") return cloud();
  throw InputError("builtin:" + name, "volume.builtin", "unknown built-in volume");
}

namespace {

json engineKeys() {
  return json::array({key(0.0, 0, 0, 0, 0), key(0.3, 0.6, 0.7, 0.8, 0.0),
                      key(0.4, 0.6, 0.7, 0.8, 0.15), key(0.6, 0.6, 0.7, 0.8, 0.15),
                      key(0.75, 0.9, 0.6, 0.3, 0.0), key(0.85, 0.9, 0.6, 0.3, 1.0),
                      key(1.0, 0.9, 0.6, 0.3, 1.0)});
}

// `engine` on a ground plane under its base (world y = -92.5; the body's base is at voxel
// y = 36 of 256) with a torus above it (centre y = 150, radius 40, tube 10, tilted 20 degrees)
// whose shadow falls across the fins on top (y ~ 100). The light comes from the camera's left
// so the engine's own shadow lies on the plane in view.
json mixedScene() {
  json sc = baseScene("engine", engineKeys(), 35, 30);
  sc["meshes"] = json::array({{{"builtin", "plane"},
                               {"color", {0.55, 0.55, 0.5}},
                               {"translate", {0.0, -92.5, 0.0}},
                               {"scale", 180.0}},
                              {{"builtin", "torus"},
                               {"color", {0.8, 0.25, 0.2}},
                               {"translate", {-15.0, 150.0, 15.0}},
                               {"rotate", {20.0, 0.0, 0.0}},
                               {"scale", 40.0}}});
  sc["light"]["direction"] = {-0.6, 0.75, 0.45};
  // epsilon 0.1: at 0.01 a texel ray through the fins, bores and liners spends its 8 layers
  // before the ground plane, which then reads the last vertex's alpha, a different boundary's
  // from texel to texel (a dot pattern on the plane; README, Scenes).
  sc["technique"] = {{"name", "deep-shadow-map"}, {"epsilon", 0.1}};
  return sc;
}

// The paper's Figure 4: seen from the left, lit from the front right and above, so the box's
// and the ball's shadows fall on the wall beside and below them (about 58 voxels behind).
json syntheticScene() {
  json sc = baseScene("synthetic", syntheticKeys(), -20, 12);
  sc["camera"]["orbit"]["distance"] = 340.0;
  sc["light"]["direction"] = {0.35, 0.4, 0.85};
  // 256^2 texels over the light's view of the 128^3 volume: about a texel per voxel.
  sc["technique"] = {{"name", "deep-shadow-map"}, {"resolution", 256}};
  return sc;
}

// The paper's Figure 6: lit from the left, above and in front, so the opaque balls' shadows
// lie on the floor to their right and the semi-transparent ball's on the wall behind it.
json ballsScene() {
  json sc = baseScene("balls", syntheticKeys(), 20, 25);
  sc["light"]["direction"] = {-0.4, 0.6, 0.7};
  sc["technique"] = {{"name", "deep-shadow-map"}};
  return sc;
}

// Pre-integrated classification for a scene whose opaque material's boundary passes through
// another's band (synthetic's and balls' surfaces cross the ball's and the wall's): sampled
// point by point, whether a sample lands in the band depends on its phase (stripes, rings).
json preintegrated(json scene) {
  scene["transfer_function"]["preintegrated"] = true;
  return scene;
}

// Lit grazing along the fins' row (from +x, above): each fin shadows the next and the top between
// them, and the shaft's end shadows the body's end face.
json engineScene() {
  json sc = baseScene("engine", engineKeys(), 35, 30);
  sc["light"]["direction"] = {0.75, 0.55, 0.35};
  sc["technique"] = {{"name", "deep-shadow-map"}};
  return sc;
}

// Single scattering (HG, forward g) lit from above and behind: the top is bright, the base dark
// under the cloud's own depth. Light intensity: the phase function carries 1 / (4 pi).
json cloudScene() {
  json sc = baseScene("cloud",
                      json::array({key(0.0, 1, 1, 1, 0), key(0.05, 1, 1, 1, 0),
                                   key(0.6, 0.95, 0.95, 1.0, 0.12), key(1.0, 0.9, 0.9, 0.95, 0.3)}),
                      15, 10);
  sc["shading"] = {{"model", "single-scattering"}, {"anisotropy", 0.4}, {"ambient", 0.3}};
  sc["light"]["direction"] = {0.3, 0.9, -0.3};
  sc["light"]["intensity"] = 12.0;
  // tau at the cloud's first alpha (0.05): the map's first hit is where the cloud begins, not
  // inside it (see The deep shadow map's own error).
  sc["technique"] = {{"name", "deep-shadow-map"}, {"tau", 0.05}, {"resolution", 256}};
  return sc;
}

}  // namespace

json builtinSceneJson(const std::string& name) {
  if (name == "synthetic") return preintegrated(syntheticScene());
  if (name == "balls") return preintegrated(ballsScene());
  if (name == "engine") return engineScene();
  if (name == "mixed") return mixedScene();
  if (name == "cloud") return cloudScene();
  std::string list;
  for (const auto& s : builtinScenes()) list += (list.empty() ? "" : ", ") + s.name;
  throw InputError("builtin:" + name, "", "unknown built-in scene (known: " + list + ")");
}

}  // namespace vs
