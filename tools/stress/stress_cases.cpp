// The cases of `volshadow stress`, in families: opacity, geometry and parameters at the edges,
// and the closed forms they are held to.
#include "stress_cases.h"

#include <algorithm>
#include <cmath>

#include "kernels/common.h"
#include "scene/camera.h"

namespace vs::stress {
namespace {

using nlohmann::json;

constexpr int kSlabSide = 8;           // voxels: small enough for exact mode in a second
constexpr int kImageSide = 8;          // pixels of the head-on cases
constexpr int kShadowSide = 16;        // voxels of the ball-over-floor shadow scene
constexpr int kShadowImageSide = 12;   // its pixels
constexpr int kMapResolution = 64;     // maps of every case: cheap, still many texels a voxel
constexpr int kTileSide = 2;           // small tiles: the run budget is checked after each
constexpr double kCameraMargin = 10;   // world units between the head-on camera and the box
constexpr int kStepTableSize = 65536;  // the step TF's table: a ramp 1/65536 wide in intensity
constexpr double kSlabHalfSide = 0.5 * kSlabSide;  // world units (spacing 1): the box's faces
// The cheap case every opacity and geometry case's cost is compared with.
constexpr const char* kMildCase = "slab-alpha-0.5";

RawGrid makeGrid(ivec3 dims, glm::dvec3 spacing, const std::function<float(int, int, int)>& f) {
  RawGrid g;
  g.dims = dims;
  g.spacing = spacing;
  g.type = VoxelType::Float32;
  g.values.resize(size_t(dims.x) * dims.y * dims.z);
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y)
      for (int x = 0; x < dims.x; ++x)
        g.values[size_t(x) + size_t(dims.x) * (size_t(y) + size_t(dims.y) * z)] = f(x, y, z);
  return g;
}

json vec(glm::dvec3 v) { return json::array({v.x, v.y, v.z}); }

json constantTf(double alpha) {
  return {{"keys", json::array({{0.0, 1, 1, 1, alpha}, {1.0, 1, 1, 1, alpha}})}};
}

// Head-on: an orthographic camera looking down -z, narrower than the box, so every ray crosses
// the full depth; shading on with the default oblique light; no early termination.
json headOnScene(glm::dvec3 extent, double alpha) {
  return {{"volume", {{"builtin", "synthetic"}, {"window", {0.0, 1.0}}}},
          {"transfer_function", constantTf(alpha)},
          {"camera",
           {{"type", "orthographic"},
            {"position", vec({0, 0, 0.5 * extent.z + kCameraMargin})},
            {"width", 0.5 * std::min(extent.x, extent.y)}}},
          {"render",
           {{"width", kImageSide},
            {"height", kImageSide},
            {"termination_opacity", 1.0},
            {"background", {0.0, 0.0, 0.0, 0.0}},
            {"tile_size", kTileSide}}},
          {"technique", {{"resolution", kMapResolution}}}};
}

// Exact mode's own error estimate for a pixel's colour and alpha (the `exact_error` channel),
// else the requested error where a frame has no such channel.
double reportedError(const PreparedScene& p, const Image& img, int x, int y) {
  const int c = img.channelIndex("exact_error");
  return c >= 0 ? double(img.at(x, y, c)) : p.scene.render.exactError;
}

// Where the ray o + t d, t >= 0, runs inside the volume's box, by a slab test in double:
// [t0, t1], empty (t1 <= t0) when it misses.
void rayIntervalInBox(const Volume& v, glm::dvec3 o, glm::dvec3 d, double& t0, double& t1) {
  t0 = 0, t1 = INFINITY;
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0) {
      if (o[a] < v.boxMinWorld()[a] || o[a] > v.boxMaxWorld()[a]) t1 = 0;
      continue;
    }
    double ta = (v.boxMinWorld()[a] - o[a]) / d[a], tb = (v.boxMaxWorld()[a] - o[a]) / d[a];
    t0 = std::max(t0, std::min(ta, tb));
    t1 = std::min(t1, std::max(ta, tb));
  }
}

double rayLengthInBox(const Volume& v, glm::dvec3 o, glm::dvec3 d) {
  double t0, t1;
  rayIntervalInBox(v, o, d, t0, t1);
  return std::max(t1 - t0, 0.0);
}

// The homogeneous slab's opacity along each pixel's ray: 1 - (1 - a)^(L / dt_ref) for the
// continuous model, L the ray's length inside the box from the camera or the entry face; the
// discrete march's n samples of dt give exactly 1 - (1 - a)^(n dt / dt_ref). The ray comes from
// the renderer's camera; n from its float box test, as the march counts; L from a double one.
ClosedForm slabOpacity() {
  return [](const PreparedScene& p, const Image& img, ShadowMode mode, double perturb) {
    const Scene& sc = p.scene;
    const double a = double(p.table.entries.front().a);  // the table's float alpha
    const double ref = sc.render.referenceStepVoxels * p.volume.minSpacing();
    const Real dt = Real(sc.render.stepVoxels * p.volume.minSpacing());
    const double sigma = a >= 1 ? INFINITY : -std::log1p(-a) / ref;
    const Camera cam = makeCamera(sc.camera, p.volume.extentWorld(), img.width, img.height);
    const int iOp = img.channelIndex("opacity");
    double worst = 0, tolAtWorst = 0, worstRatio = -1;  // the pixel closest to its limit
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x) {
        vec3 o, d;
        cam.generateRay(x, y, o, d);
        Real tNear, tFar;
        if (!intersectBox(o, d, vec3(p.volume.boxMinWorld()), vec3(p.volume.boxMaxWorld()), tNear,
                          tFar))
          continue;
        const Real tEntry = std::max(tNear, Real(0));
        const int n = std::max(sampleCount(tEntry, tFar, dt), 0);
        // The continuous ideal's length: the same ray against the box in double.
        const double L = rayLengthInBox(p.volume, glm::dvec3(o), glm::dvec3(d));
        // Only exact mode integrates the primary ray; every other mode marches it.
        const double pathLen = mode == ShadowMode::Exact ? L : n * double(dt);
        const double expected = (a >= 1 ? 1.0 : -std::expm1(-sigma * pathLen)) * (1 + perturb);
        // Discrete: float compositing loses about one ulp of the opacity a step (relative),
        // and the per-sample alpha is as good as its formula (1e-4 relative allows a correct
        // one); exact: the estimate it reports for the pixel, and one float rounding.
        const double tol = mode == ShadowMode::Exact
                               ? reportedError(p, img, x, y) + expected * 0x1p-22
                               : expected * std::max(1e-4, 4.0 * n * 0x1p-24);
        const double e = std::abs(double(img.at(x, y, iOp)) - expected);
        const double ratio = std::isnan(e) ? INFINITY : e / tol;
        if (ratio > worstRatio) worstRatio = ratio, worst = e, tolAtWorst = tol;
      }
    return std::vector<Check>{{"slab closed form", worstRatio <= 1, worst, tolAtWorst,
                               "max |opacity - (1 - (1-a)^(L/dt_ref))| over the pixels"}};
  };
}

// A field linear in z, (k + 0.5) / N at voxel k, and a transfer function that steps from 0 to
// `a` at intensity k0 / N: the jump lies on the face between voxels k0 - 1 and k0. The table's
// linear filtering turns it into a ramp w = L / (M - 1) wide in z (M entries), over which alpha
// goes linearly from 0 to a, so the optical depth from the top face is
//   sigma (L - z_jump - w/2) + (w / dt_ref) I(a),  I(a) = ((1-a) ln(1-a) + a) / a,
// the mean of -ln(1 - lambda a) over lambda in [0,1].
ClosedForm stepTfOpacity(int k0) {
  return [k0](const PreparedScene& p, const Image& img, ShadowMode mode, double perturb) {
    const double a = double(p.table.entries.back().a);
    const double ref = p.scene.render.referenceStepVoxels * p.volume.minSpacing();
    const double L = p.volume.extentWorld().z;
    const double zJump = L * k0 / p.volume.dims.z;
    const double w = L / (p.table.size() - 1);  // entries j / (N - 1) apart
    const double sigma = -std::log1p(-a) / ref;
    const double meanRamp = ((1 - a) * std::log1p(-a) + a) / a;
    const double tau = sigma * (L - zJump - 0.5 * w) + w / ref * meanRamp;
    const double expected = -std::expm1(-tau) * (1 + perturb);
    // Discrete: one sample may fall on either side of the jump, sigma * dt of optical depth.
    const double dt = p.scene.render.stepVoxels * p.volume.minSpacing();
    // Exact: the estimate it reports for the pixel, and one float rounding.
    const double discreteTol = std::exp(-(tau - sigma * dt)) * sigma * dt + 1e-6;
    const int iOp = img.channelIndex("opacity");
    double worst = 0, tolAtWorst = 0, worstRatio = -1;  // the pixel closest to its limit
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x) {
        const double tol = mode == ShadowMode::Exact
                               ? reportedError(p, img, x, y) + expected * 0x1p-22
                               : discreteTol;
        const double e = std::abs(double(img.at(x, y, iOp)) - expected);
        const double ratio = std::isnan(e) ? INFINITY : e / tol;
        if (ratio > worstRatio) worstRatio = ratio, worst = e, tolAtWorst = tol;
      }
    return std::vector<Check>{{"step TF closed form", worstRatio <= 1, worst, tolAtWorst,
                               "max |opacity - closed form of the filtered step|"}};
  };
}

// An independent quadrature of the model's optical depth along a ray: trilinear texels
// (clamp-to-edge) and the table's linear filtering written out again in double, integrated by
// the composite midpoint rule. The field is a cubic inside each texel cell and alpha(f) is
// piecewise linear, so the rule converges as h^2; the error is estimated from h and h/2.
struct ModelQuadrature {
  const PreparedScene& p;
  double field(glm::dvec3 pWorld) const {
    const Volume& v = p.volume;
    glm::dvec3 u = (pWorld - v.boxMinWorld()) / v.extentWorld() * glm::dvec3(v.dims) - 0.5;
    glm::dvec3 b = glm::floor(u), f = u - b;
    auto at = [&](int x, int y, int z) {
      return double(v.at(std::clamp(x, 0, v.dims.x - 1), std::clamp(y, 0, v.dims.y - 1),
                         std::clamp(z, 0, v.dims.z - 1)));
    };
    const int x = int(b.x), y = int(b.y), z = int(b.z);
    double c = 0;
    for (int k = 0; k < 2; ++k)
      for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 2; ++i)
          c += (i ? f.x : 1 - f.x) * (j ? f.y : 1 - f.y) * (k ? f.z : 1 - f.z) *
               at(x + i, y + j, z + k);
    return c;
  }
  double sigma(glm::dvec3 pWorld) const {
    const auto& t = p.table.entries;
    const int n = int(t.size());
    double u = field(pWorld) * (n - 1), b = std::floor(u), w = u - b;  // entries at j / (n - 1)
    const int j0 = std::clamp(int(b), 0, n - 1), j1 = std::clamp(int(b) + 1, 0, n - 1);
    const double a = double(t[j0].a) + w * (double(t[j1].a) - double(t[j0].a));
    const double ref = p.scene.render.referenceStepVoxels * p.volume.minSpacing();
    return -std::log1p(-std::min(a, 1.0 - 1e-9)) / ref;
  }
  double opticalDepth(glm::dvec3 o, glm::dvec3 d, double t0, double t1, int pieces) const {
    const double h = (t1 - t0) / pieces;
    double tau = 0;
    for (int i = 0; i < pieces; ++i) tau += sigma(o + (t0 + (i + 0.5) * h) * d);
    return tau * h;
  }
};

// Through a ball (the smooth blob, head-on): opacity 1 - exp(-tau) of the model along each
// pixel's ray, by the quadrature above; exact mode must be within its estimate plus the
// quadrature's own error. Discrete mode has no closed form here (its invariants still run).
ClosedForm ballOpacity() {
  constexpr int kPieces = 4096;  // midpoint pieces per ray: error ~1e-8 on these blobs
  return [](const PreparedScene& p, const Image& img, ShadowMode mode, double perturb) {
    if (mode != ShadowMode::Exact) return std::vector<Check>{};
    const Scene& sc = p.scene;
    Camera cam = makeCamera(sc.camera, p.volume.extentWorld(), sc.render.width, sc.render.height);
    ModelQuadrature q{p};
    const int iOp = img.channelIndex("opacity");
    double worst = 0, tolAtWorst = 0, worstRatio = -1;  // the pixel closest to its limit
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x) {
        vec3 o, d;
        cam.generateRay(x, y, o, d);
        double t0, t1;
        rayIntervalInBox(p.volume, glm::dvec3(o), glm::dvec3(d), t0, t1);
        if (!(t1 > t0)) continue;
        const double fine = q.opticalDepth(glm::dvec3(o), glm::dvec3(d), t0, t1, 2 * kPieces);
        const double coarse = q.opticalDepth(glm::dvec3(o), glm::dvec3(d), t0, t1, kPieces);
        const double expected = -std::expm1(-fine) * (1 + perturb);
        // Exact mode's estimate, the quadrature's (Richardson: (coarse - fine) / 3, doubled),
        // and one float rounding of the channel.
        const double tol =
            reportedError(p, img, x, y) + std::abs(coarse - fine) + expected * 0x1p-23;
        const double e = std::abs(double(img.at(x, y, iOp)) - expected);
        const double ratio = std::isnan(e) ? INFINITY : e / tol;
        if (ratio > worstRatio) worstRatio = ratio, worst = e, tolAtWorst = tol;
      }
    return std::vector<Check>{{"ball closed form", worstRatio <= 1, worst, tolAtWorst,
                               "max |opacity - quadrature of the model| (exact mode)"}};
  };
}

Case slabCase(const std::string& name, double alpha, bool quick, const std::string& mild = "") {
  Case c;
  c.name = name;
  c.group = "opacity";
  c.grid = constantGrid(ivec3(kSlabSide), 1.0f);
  c.scene = headOnScene(glm::dvec3(kSlabSide), alpha);
  c.quick = quick;
  c.mild = mild;
  c.closedForm = slabOpacity();
  return c;
}

Case geometryCase(const std::string& name, ivec3 dims, glm::dvec3 spacing, bool quick) {
  Case c;
  c.name = name;
  c.group = "geometry";
  c.grid = constantGrid(dims, 1.0f);
  c.grid.spacing = spacing;
  glm::dvec3 extent = glm::dvec3(dims) * spacing;
  c.scene = headOnScene(extent, 0.5);
  c.scene["volume"]["spacing"] = vec(spacing);
  c.quick = quick;
  c.mild = kMildCase;
  c.closedForm = slabOpacity();
  return c;
}

// A ball resting above a floor, lit from above: every technique casts a visible shadow.
json shadowScene() {
  return {{"volume", {{"builtin", "synthetic"}, {"window", {0.0, 1.0}}}},
          {"transfer_function",
           {{"keys",
             json::array(
                 {{0.0, 1, 1, 1, 0.0}, {0.2, 0.9, 0.8, 0.7, 0.0}, {1.0, 0.9, 0.8, 0.7, 0.8}})}}},
          {"light", {{"direction", {0.3, 1.0, 0.2}}}},
          {"render",
           {{"width", kShadowImageSide},
            {"height", kShadowImageSide},
            {"background", {0.1, 0.1, 0.1, 1.0}},
            {"tile_size", kTileSide}}},
          {"technique", {{"resolution", kMapResolution}}}};
}

RawGrid ballOverFloorGrid() {
  const double n = kShadowSide, r = 0.25 * n;
  return makeGrid(ivec3(kShadowSide), glm::dvec3(1), [=](int x, int y, int z) {
    glm::dvec3 p = glm::dvec3(x, y, z) + 0.5;
    double ball =
        std::clamp(r + 0.5 - glm::length(p - glm::dvec3(0.5 * n, 0.7 * n, 0.5 * n)), 0.0, 1.0);
    double floor = y < 2 ? 1.0 : 0.0;
    return float(std::max(ball, floor));
  });
}

Case shadowCase(const std::string& name, const json& params, bool quick, double costScale = 1) {
  Case c;
  c.name = name;
  c.group = "parameters";
  c.grid = ballOverFloorGrid();
  c.scene = shadowScene();
  for (auto it = params.begin(); it != params.end(); ++it) c.scene["technique"][it.key()] = *it;
  c.quick = quick;
  c.mild = name == "shadow-defaults" ? "" : "shadow-defaults";
  c.costScale = costScale;
  return c;
}

// The mild slab among the geometry cases, for a light or camera at an edge.
Case geometrySlabCase(const std::string& name, bool quick) {
  Case c = slabCase(name, 0.5, quick, kMildCase);
  c.group = "geometry";
  return c;
}

Case pointLightCase(const std::string& name, glm::dvec3 position, bool quick) {
  Case c = geometrySlabCase(name, quick);
  // A ramp along x under a constant-alpha transfer function: the slab's closed form still
  // holds, and the gradient is non-zero, so shading really uses the direction to the light.
  c.grid = makeGrid(ivec3(kSlabSide), glm::dvec3(1),
                    [](int x, int, int) { return float((x + 0.5) / kSlabSide); });
  c.scene["light"] = {{"type", "point"}, {"position", vec(position)}};
  c.mapsReject = "bounding sphere";
  return c;
}

// A point light placed bitwise on sample 2 of pixel (4, 3)'s ray, from the camera and box the
// renderer builds (float arithmetic and all).
glm::dvec3 samplePosition(const Case& c) {
  Scene sc = caseScene(c, "none");
  Camera cam = makeCamera(sc.camera, glm::dvec3(c.grid.dims) * c.grid.spacing, sc.render.width,
                          sc.render.height);
  vec3 o, d;
  cam.generateRay(kImageSide / 2, kImageSide / 2 - 1, o, d);
  vec3 half = vec3(glm::dvec3(c.grid.dims) * c.grid.spacing * 0.5);
  Real tNear, tFar;
  intersectBox(o, d, -half, half, tNear, tFar);
  const Real dt =
      Real(sc.render.stepVoxels * std::min({c.grid.spacing.x, c.grid.spacing.y, c.grid.spacing.z}));
  return glm::dvec3(o + (std::max(tNear, Real(0)) + Real(2) * dt) * d);
}

// Opacity at the edges: alpha per reference step, from the mild 0.5 to 1 and to nearly 0.
void addSlabAlphaCases(std::vector<Case>& cases) {
  cases.push_back(slabCase(kMildCase, 0.5, true));
  cases.push_back(slabCase("slab-alpha-1", 1.0, true, kMildCase));
  cases.push_back(slabCase("slab-alpha-1-1e-6", 1.0 - 1e-6, false, kMildCase));
  Case tiny = slabCase("slab-alpha-1e-7-step-0.01", 1e-7, true, kMildCase);
  tiny.scene["render"]["step"] = 0.01;
  tiny.costScale = 0.5 / 0.01;  // 50x the samples of the mild step
  cases.push_back(tiny);
  cases.push_back(slabCase("slab-alpha-1e-12", 1e-12, false, kMildCase));
}

// Opacity at the edges: optical depth per step, far below and far above 1.
void addSlabDepthCases(std::vector<Case>& cases) {
  // Optical depth 1e-9 per step: alpha 1e-6 per reference step of 100 voxels, step 0.1.
  Case thin = slabCase("slab-depth-1e-9-per-step", 1e-6, false, kMildCase);
  thin.scene["render"]["step"] = 0.1;
  thin.scene["render"]["reference_step"] = 100.0;
  thin.costScale = 5;
  cases.push_back(thin);
  // Optical depth 1e3 per step: alpha 1 - 1/e per reference step of 1e-3 voxel, step 1.
  Case thick = slabCase("slab-depth-1e3-per-step", -std::expm1(-1.0), true, kMildCase);
  thick.scene["render"]["step"] = 1.0;
  thick.scene["render"]["reference_step"] = 1e-3;
  cases.push_back(thick);
}

// Opacity at the edges: steps much finer and much coarser than a voxel.
void addSlabStepCases(std::vector<Case>& cases) {
  Case fine = slabCase("slab-step-1e-3", 0.5, false, kMildCase);
  fine.scene["render"]["step"] = 1e-3;
  fine.costScale = 0.5 / 1e-3;
  cases.push_back(fine);
  Case coarse = slabCase("slab-step-8", 0.5, true, kMildCase);
  coarse.scene["render"]["step"] = 8.0;
  cases.push_back(coarse);
}

// A transfer function that jumps from 0 to 0.5 on the face between two voxel layers.
Case stepTfCase() {
  Case c = slabCase("step-tf-at-voxel-face", 0.5, true, kMildCase);
  const int k0 = kSlabSide / 2;
  c.grid = makeGrid(ivec3(kSlabSide), glm::dvec3(1),
                    [](int, int, int z) { return float((z + 0.5) / kSlabSide); });
  const double t0 = double(k0) / kSlabSide;
  c.scene["transfer_function"] = {
      {"keys",
       json::array(
           {{0.0, 1, 1, 1, 0.0}, {t0, 1, 1, 1, 0.0}, {t0, 1, 1, 1, 0.5}, {1.0, 1, 1, 1, 0.5}})},
      {"table_size", kStepTableSize}};
  c.closedForm = stepTfOpacity(k0);
  return c;
}

// A Gaussian blob, head-on; alpha linear in intensity up to 0.5 per reference step.
Case ballCase() {
  Case c = slabCase("ball", 0.5, true, kMildCase);
  c.group = "closed forms";
  c.grid = smoothBallGrid(kSlabSide);
  c.scene["transfer_function"] = {
      {"keys", json::array({{0.0, 1, 1, 1, 0.0}, {1.0, 1, 1, 1, 0.5}})}};
  c.closedForm = ballOpacity();
  return c;
}

// Geometry at the edges: volumes one or two voxels wide, and extreme spacings.
void addVolumeShapeCases(std::vector<Case>& cases) {
  cases.push_back(geometryCase("volume-1^3", ivec3(1), glm::dvec3(1), true));
  cases.push_back(geometryCase("volume-1x1x16", ivec3(1, 1, 16), glm::dvec3(1), false));
  cases.push_back(geometryCase("volume-2^3", ivec3(2), glm::dvec3(1), true));
  cases.push_back(
      geometryCase("spacing-1:1e3:1e-3", ivec3(kSlabSide), glm::dvec3(1, 1e3, 1e-3), false));
}

// Geometry at the edges: a directional light along an axis and along a face of the material.
void addLightDirectionCases(std::vector<Case>& cases) {
  Case axis = geometrySlabCase("light-along-axis", true);
  axis.scene["light"] = {{"direction", {0.0, 1.0, 0.0}}};
  cases.push_back(axis);
  // Material in the top half; the light runs exactly along the face y = 0 between them.
  Case grazing = geometrySlabCase("light-grazing-slab-face", false);
  grazing.grid = makeGrid(ivec3(kSlabSide), glm::dvec3(1),
                          [](int, int y, int) { return y >= kSlabSide / 2 ? 1.0f : 0.0f; });
  grazing.scene["transfer_function"] = {
      {"keys", json::array({{0.0, 1, 1, 1, 0.0}, {0.5, 1, 1, 1, 0.5}, {1.0, 1, 1, 1, 0.5}})}};
  grazing.scene["light"] = {{"direction", {1.0, 0.0, 0.0}}};
  grazing.closedForm = nullptr;
  cases.push_back(grazing);
}

// Geometry at the edges: a point light on a sample, a voxel corner, the box, inside it, and
// far away.
void addPointLightCases(std::vector<Case>& cases) {
  Case onSample = pointLightCase("point-light-on-sample", glm::dvec3(0), true);
  onSample.scene["light"]["position"] = vec(samplePosition(onSample));
  cases.push_back(onSample);
  cases.push_back(pointLightCase("point-light-on-voxel-corner", glm::dvec3(1, 1, 1), false));
  cases.push_back(
      pointLightCase("point-light-on-box-face", glm::dvec3(0.3, kSlabHalfSide, 0.2), false));
  cases.push_back(pointLightCase("point-light-inside", glm::dvec3(0.3, 0.2, 0.1), true));
  const glm::dvec3 farDir = glm::normalize(glm::dvec3(0.5, 0.8, 0.6));
  for (double d : {1e6, 1e9, 1e20, 1e30}) {
    char name[48];
    std::snprintf(name, sizeof name, "point-light-at-%.0e", d);
    cases.push_back(pointLightCase(name, d * farDir, d == 1e20));
  }
}

// Geometry at the edges: a perspective camera inside the box and on its face.
void addCameraCases(std::vector<Case>& cases) {
  Case inside = geometrySlabCase("camera-inside", true);
  inside.scene["camera"] = {
      {"position", {0.3, 0.2, 0.1}}, {"look_at", {0.3, 0.2, -1.0}}, {"fov", 60}};
  cases.push_back(inside);
  Case onFace = geometrySlabCase("camera-on-face", false);
  onFace.scene["camera"] = {
      {"position", {0.0, 0.0, kSlabHalfSide}}, {"look_at", {0.0, 0.0, 0.0}}, {"fov", 60}};
  cases.push_back(onFace);
}

// Parameters at the edges (a technique that does not take a key ignores it).
void addParameterCases(std::vector<Case>& cases) {
  cases.push_back(shadowCase("shadow-defaults", json::object(), true));
  cases.push_back(shadowCase("dsm-epsilon-0", {{"epsilon", 0.0}}, true));
  cases.push_back(shadowCase("dsm-epsilon-1", {{"epsilon", 1.0}}, false));
  cases.push_back(shadowCase("dsm-layers-1", {{"layers", 1}}, true));
  cases.push_back(shadowCase("dsm-max-segment-1", {{"max_segment_samples", 1}}, false));
  cases.push_back(shadowCase("pcf-1", {{"pcf", 1}}, false));
  cases.push_back(shadowCase("pcf-15", {{"pcf", 15}}, true));
  cases.push_back(shadowCase("shadow-volume-1^3", {{"shadow_volume_resolution", {1, 1, 1}}}, true));
  cases.push_back(
      shadowCase("shadow-volume-2^3", {{"shadow_volume_resolution", {2, 2, 2}}}, false));
  cases.push_back(shadowCase("map-resolution-1", {{"resolution", 1}}, true));
}

}  // namespace

RawGrid constantGrid(ivec3 dims, float value) {
  return makeGrid(dims, glm::dvec3(1), [=](int, int, int) { return value; });
}

RawGrid smoothBallGrid(int n) {
  const double sigma = 0.2 * n;
  return makeGrid(ivec3(n), glm::dvec3(1), [=](int x, int y, int z) {
    glm::dvec3 q = glm::dvec3(x, y, z) + 0.5 - 0.5 * n;
    return float(std::exp(-glm::dot(q, q) / (2 * sigma * sigma)));
  });
}

Scene caseScene(const Case& c, const std::string& technique) {
  json doc = c.scene;
  json params = doc.value("technique", json::object());
  json t = {{"name", technique}};
  for (auto it = params.begin(); it != params.end(); ++it)
    if (techniqueTakes(technique, it.key())) t[it.key()] = *it;
  doc["technique"] = t;
  return parseScene(doc, "stress:" + c.name);
}

std::vector<Case> buildCases() {
  std::vector<Case> cases;
  addSlabAlphaCases(cases);
  addSlabDepthCases(cases);
  addSlabStepCases(cases);
  cases.push_back(stepTfCase());
  cases.push_back(ballCase());
  addVolumeShapeCases(cases);
  addLightDirectionCases(cases);
  addPointLightCases(cases);
  addCameraCases(cases);
  addParameterCases(cases);
  return cases;
}

}  // namespace vs::stress
