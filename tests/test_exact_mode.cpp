// Exact mode: the continuous primary-ray integral and the exact shadows against closed forms,
// their error estimates bounding the true error, the cost on stiff media, and the discrete
// march converging to the exact integral as the step shrinks.
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "analysis/decompose.h"
#include "exact/exact_raycast.h"
#include "exact/exact_walk.h"
#include "frame/shadow_technique.h"
#include "march/light_space.h"
#include "scene/camera.h"
#include "test_util.h"

namespace vs::test {
namespace {

Image renderMode(const Scene& scene, const RawGrid& grid, ShadowMode mode) {
  PreparedScene p = prepareScene(scene, grid);
  RenderOptions opt;
  opt.mode = mode;
  RenderStats st;
  return renderFrame(p, opt, st);
}

// The channels every mode writes (the exact modes add their error estimates after them).
Image frameChannelsOf(const Image& img) {
  Image out = img;
  out.channels = frameChannels();
  out.pixels.clear();
  for (size_t i = 0; i < img.pixels.size(); i += img.channels.size())
    out.pixels.insert(out.pixels.end(), img.pixels.begin() + long(i),
                      img.pixels.begin() + long(i + out.channels.size()));
  return out;
}

// The float image's rounding of a value in [0, 1] (2^-23 is above half an ulp of 1).
constexpr double kFloatRounding = 1.2e-7;
// The requested error of these tests (the default).
constexpr double kRequested = kDefaultExactError;
// The table holds float: the closed forms take the alpha it stores (1 - 1e-9 is 1 there).
double stored(double a) { return double(float(a)); }

TEST(ExactMode, HomogeneousSlabGivesTheContinuousAbsorptionLaw) {
  // 16 voxels of alpha a per reference step: opacity 1 - (1 - a)^16, continuously; white
  // emission, so C = opacity. The estimate bounds the error and meets the request.
  RawGrid g = makeGrid({16, 16, 16}, [](int, int, int) { return 0.5f; });
  for (double a : {0.01, 0.1, 0.4, 0.9, 0.999999, 1 - 1e-9, 1.0}) {
    Image img = renderMode(headOnScene(a), g, ShadowMode::Exact);
    const double expected = 1 - std::pow(1 - stored(a), 16);
    const double err = img.at(4, 4, img.channelIndex("exact_error"));
    EXPECT_LE(err, kRequested) << a;
    EXPECT_NEAR(img.at(4, 4, img.channelIndex("opacity")), expected, err + kFloatRounding) << a;
    EXPECT_NEAR(img.at(4, 4, 0), expected, err + kFloatRounding) << a;
  }
}

// A 16^3 homogeneous slab seen head-on from +z, shaded, lit from behind (-z) with `rays`: a point
// at depth s has S = exp(-sigma (16 - s)) and no gradient (n.L = 1, no highlight), so
//   C = ambient (1 - e^{-16 sigma}) + diffuse 16 sigma e^{-16 sigma}.
TEST(ExactMode, ShadowedSlabGivesItsClosedFormAndTheEstimateBoundsTheError) {
  RawGrid g = makeGrid({16, 16, 16}, [](int, int, int) { return 0.5f; });
  for (double a : {0.02, 0.1, 0.3}) {
    Scene s = headOnScene(a);
    s.shading.enabled = true;
    s.technique.name = "rays";
    s.light.direction = glm::dvec3(0, 0, -1);
    const double sigma = -std::log1p(-stored(a)), T = std::exp(-16 * sigma);
    const double expected = s.shading.ambient * (1 - T) + s.shading.diffuse * 16 * sigma * T;
    Image exact = renderMode(s, g, ShadowMode::Exact);
    const double err = exact.at(4, 4, exact.channelIndex("exact_error"));
    EXPECT_LE(err, kRequested) << a;
    EXPECT_NEAR(exact.at(4, 4, 0), expected, err + kFloatRounding) << a;
    // The check can fail: the discrete march at half a voxel is off by far more.
    s.render.stepVoxels = 0.5;
    Image discrete = renderMode(s, g, ShadowMode::ExactShadows);
    EXPECT_GT(std::abs(discrete.at(4, 4, 0) - expected), 10 * kRequested) << a;
  }
}

// An opaque wall behind a soft face, lit through that face from the camera's side. The field is
// 0 for texels x < 16 and 1 from 16 (linear in between), the table (5 entries at 0, 0.25, ..., 1)
// has alpha 0 up to 0.25, rising linearly to 1 at 0.75 and 1 above: along x, alpha rises from 0
// to 1 over u in [15.25, 15.75] (half a texel), whose optical depth is F = 0.5 G(1) = 0.5, and
// the wall's surface is at u = 15.75. The light is along -x; a ray of direction d (cos = d.x,
// k = 1 / cos) sees T = e^{-k F(xi)} and S = e^{-F(xi)} at depth xi into the face, the
// gradient along x (n.L = 1) and white colour, so with no specular
//   C = ambient + diffuse (k / (k + 1) (1 - e^{-(k + 1) F}) + e^{-(k + 1) F}),
// the last term the surface's, with S there the limit from outside, e^{-F}. The rays are
// oblique, so the surface point found on each lies on either side of the kink by rounding.
TEST(ExactMode, AnOpaqueSurfaceLitThroughItsFaceIsTheClosedFormOnEveryPixel) {
  constexpr int kPixels = 12;
  const RawGrid g = makeGrid({32, 16, 16}, [](int x, int, int) { return x < 16 ? 0.0f : 1.0f; });
  Scene s = headOnScene(0.0, kPixels);
  s.transfer.keys = {
      {0.0, {1, 1, 1, 0}}, {0.25, {1, 1, 1, 0}}, {0.75, {1, 1, 1, 1}}, {1.0, {1, 1, 1, 1}}};
  s.transfer.tableSize = 5;
  s.camera.position = glm::dvec3(-1000, 37, 23);
  s.camera.orthoWidth = 8;
  s.shading.enabled = true;
  s.shading.ambient = 0.25;
  s.shading.diffuse = 0.75;
  s.shading.specular = 0;
  s.technique.name = "rays";
  s.light.direction = glm::dvec3(-1, 0, 0);
  PreparedScene p = prepareScene(s, g);
  const Image img = renderPrepared(p, ShadowMode::Exact);
  const Camera cam = makeCamera(s.camera, p.volume.extentWorld(), kPixels, kPixels, 0);
  const double F = 0.5;
  const int ec = img.channelIndex("exact_error");
  int wrong = 0;
  for (int y = 0; y < kPixels; ++y)
    for (int x = 0; x < kPixels; ++x) {
      vec3 o, d;
      cam.generateRay(x, y, o, d);
      const double k = 1 / double(d.x),
                   expected = s.shading.ambient +
                              s.shading.diffuse * (k / (k + 1) * -std::expm1(-(k + 1) * F) +
                                                   std::exp(-(k + 1) * F));
      const double err = img.at(x, y, ec);
      EXPECT_LE(err, kRequested) << x << "," << y;
      EXPECT_NEAR(img.at(x, y, 0), expected, err + kFloatRounding) << x << "," << y;
      // The check can fail: a surface left in its own shadow (S = 0 there) is darker by
      // diffuse e^{-(k + 1) F}, about 0.28.
      const double selfShadowed = expected - s.shading.diffuse * std::exp(-(k + 1) * F);
      wrong += std::abs(img.at(x, y, 0) - selfShadowed) <= err + kFloatRounding;
    }
  EXPECT_EQ(wrong, 0);
}

// A ray along +x through a 32 x 4 x 4 volume (spacing 1, box x in [-16, 16]; texel i at
// x = i - 15.5), from x0 to x1, with the exact transmittance to `error`.
struct XPath {
  PreparedScene p;
  RaycastSetup s;
  ExactSetup e;
};
std::unique_ptr<XPath> xPath(const std::function<float(int)>& field, std::vector<TransferKey> keys,
                             int tableSize, ivec3 dims = {32, 4, 4}) {
  Scene sc;
  sc.transfer.keys = std::move(keys);
  sc.transfer.tableSize = tableSize;
  sc.volume.window = glm::dvec2(0, 1);
  auto x = std::make_unique<XPath>();
  x->p = prepareScene(sc, makeGrid(dims, [&](int i, int, int) { return field(i); }));
  x->s = makeRaycastSetup(x->p);
  x->e.kinks = findTransferKinks(x->s.transfer);
  return x;
}
Estimate along(const XPath& x, glm::dvec3 from, glm::dvec3 dir, double length, double error,
               ExactCounters* counters = nullptr) {
  return exactTransmittance(x.s, x.e, from, dir, length, error, counters);
}

// G(y) = (1 - y) ln(1 - y) + y: the integral of -ln(1 - y') dy' from 0 to y.
double G(double y) { return y < 1 ? (1 - y) * std::log1p(-y) + y : 1.0; }

// A step in the field between texels 15 and 16 (0 | 1) under a 5-entry table (entries at 0,
// 0.25, 0.5, 0.75, 1, so the keys' function is the table's) with alpha 0 up to intensity 0.25
// and a from 0.75: along x, alpha is 0 up to u = 15.25, rises linearly to a at
// 15.75 and stays there; the 0.5 crossing lies on the voxel boundary u = 15.5. From x = -10 to
// x = 1 (u = 16.5): tau = 0.5 G(a) / a + 0.75 (-ln(1 - a)).
std::unique_ptr<XPath> stepPath(double a) {
  return xPath(
      [](int i) { return i < 16 ? 0.0f : 1.0f; },
      {{0.0, {1, 1, 1, 0}}, {0.25, {1, 1, 1, 0}}, {0.75, {1, 1, 1, a}}, {1.0, {1, 1, 1, a}}}, 5);
}
double stepPathTransmittance(double a) {
  a = stored(a);
  if (a >= 1) return 0.0;
  return std::exp(-(0.5 * G(a) / a + 0.75 * -std::log1p(-a)));
}

TEST(ExactTransmittance, StepAtAVoxelBoundaryGivesTheClosedFormWithinTheEstimate) {
  for (double a : {0.3, 0.9, 0.999, 1.0}) {
    auto x = stepPath(a);
    for (double error : {1e-4, 1e-6, 1e-9}) {
      Estimate T = along(*x, {-10, 0.2, 0.1}, {1, 0, 0}, 11, error);
      EXPECT_LE(T.error, error) << a;
      EXPECT_NEAR(T.value, stepPathTransmittance(a), T.error + 1e-15) << a << " " << error;
    }
  }
}

// Alpha = amax * intensity (a 257-entry table of a linear ramp is linear over [0, 1], its
// entries at j / 256: for amax = 0.5 each entry is an exact float, so rounding of the entries
// does not bend the ramp the closed form assumes) on the field (i + 0.5) / 32: along a path whose x
// runs from xa to xb with direction cosine c, tau = 32 / (amax c) [G(amax f(xb)) - G(amax f(xa))],
// f = (x + 16) / 32.
TEST(ExactTransmittance, LinearRampGivesTheClosedFormWithinTheEstimate) {
  for (double amax : {0.5, 0.9, 0.99}) {
    auto x = xPath([](int i) { return float((i + 0.5) / 32); },
                   {{0.0, {1, 1, 1, 0}}, {1.0, {1, 1, 1, amax}}}, 257, {32, 32, 4});
    for (glm::dvec3 dir : {glm::dvec3(1, 0, 0), glm::dvec3(0.8, 0.6, 0)}) {
      const double length = 28 / dir.x * 0.95, xa = -14, xb = xa + length * dir.x;
      auto f = [](double xw) { return (xw + 16) / 32; };
      const double am = stored(amax);
      const double tau = 32 / (am * dir.x) * (G(am * f(xb)) - G(am * f(xa)));
      Estimate T = along(*x, {xa, -12 * dir.y, 0.3}, dir, length, kRequested);
      EXPECT_LE(T.error, kRequested) << amax;
      EXPECT_NEAR(T.value, std::exp(-tau), T.error + 1e-15) << amax << " dir.y " << dir.y;
    }
  }
}

// The check above catches an integrator that claims the same estimate with a lower order: one
// G3 rule per smooth run (no bisection) is off by more than the estimate on the steep ramp.
TEST(ExactTransmittance, ALowerOrderRuleWithTheSameEstimateIsCaught) {
  const double a = 0.999;
  auto x = stepPath(a);
  Estimate right = along(*x, {-10, 0.2, 0.1}, {1, 0, 0}, 11, 1e-6);
  const XPath& xp = *x;
  const glm::dvec3 dims(xp.s.volume.dims), boxMin(xp.s.boxMinWorld), boxMax(xp.s.boxMaxWorld);
  const glm::dvec3 uO = (glm::dvec3(-10, 0.2, 0.1) - boxMin) / (boxMax - boxMin) * dims - 0.5;
  const glm::dvec3 uD = glm::dvec3(1, 0, 0) / (boxMax - boxMin) * dims;
  double tau = 0;
  walkCells(xp.s, uO, uD, 0.0, 11.0, true, [&](const CellRun& run) {
    return forEachSmoothRun(run, xp.e.kinks.alpha, [&](double ta, double tb) {
      const double h = 0.5 * (tb - ta), m = 0.5 * (ta + tb);
      for (int i = 0; i < GaussKronrod7::kNodes; ++i)
        tau += h * GaussKronrod7::gauss[i] *
               extinction(alphaAt(xp.s.transfer, run.field(m + h * GaussKronrod7::node[i])), 1.0);
      return true;
    });
  });
  const double truth = stepPathTransmittance(a);
  EXPECT_NEAR(right.value, truth, right.error + 1e-15);
  EXPECT_GT(std::abs(std::exp(-tau) - truth), right.error + 1e-15) << "the wrong rule passes";
}

// Cost on stiff media: as alpha -> 1 the work stays within a few times alpha = 0.5's, for a
// light path (the step of the test above: ramp and plateau) and for a primary ray (the shaded,
// shadowed slab), and the error stays within the estimate. Measured: the light path's worst is
// 4.4 times the mild case at alpha 0.99 (the steepest ramp below the near-1 treatment), and 2.3
// at 1 - 1e-9.
constexpr double kFewTimes = 5;

TEST(ExactStiffness, LightPathCostIsBoundedAsAlphaGoesToOne) {
  uint64_t mild = 0;
  for (double a : {0.5, 0.9, 0.99, 0.999999, 1 - 1e-9, 1.0}) {
    auto x = stepPath(a);
    ExactCounters c;
    Estimate T = along(*x, {-10, 0.2, 0.1}, {1, 0, 0}, 11, kRequested, &c);
    if (a == 0.5) mild = c.evaluations;
    EXPECT_LE(double(c.evaluations), kFewTimes * double(mild)) << a;
    EXPECT_NEAR(T.value, stepPathTransmittance(a), T.error + 1e-15) << a;
    EXPECT_LE(T.error, kRequested) << a;
  }
  EXPECT_GT(mild, 0u);
}

// A light path that starts a distance d in front of an opaque wall (stepPath(1): alpha rises to
// 1 at u = 15.75, world x = 0.25) costs no more as d shrinks, whether it runs into the wall
// (T = 0) or away from it through the ramp (tau = 0.5 G(1 - 2d), alpha there is 1 - 2d). The
// primary ray's nodes approach its surface this way; without the bisection's rounding floor, the
// run of length d into the wall missed its length-proportional budget on rounding alone at
// every depth (about 4e6 evaluations at d = 1e-8, 2e8 at 1e-9).
TEST(ExactStiffness, ALightPathNextToASurfaceCostsNoMoreThanOneFarFromIt) {
  auto x = stepPath(1.0);
  auto outward = [&](double d, ExactCounters* c) {
    return along(*x, {0.25 - d, 0.2, 0.1}, {-1, 0, 0}, 10, kRequested, c);
  };
  ExactCounters farCounters;
  outward(0.1, &farCounters);
  const double far = double(farCounters.evaluations);
  EXPECT_GT(far, 0);
  for (double d : {1e-2, 1e-4, 1e-6, 1e-8, 1e-10}) {
    ExactCounters in, out;
    const Estimate intoWall = along(*x, {0.25 - d, 0.2, 0.1}, {1, 0, 0}, 5, kRequested, &in);
    EXPECT_EQ(intoWall.value, 0.0) << d;
    EXPECT_LE(double(in.evaluations), kFewTimes * far) << d;
    const Estimate away = outward(d, &out);
    EXPECT_NEAR(away.value, std::exp(-0.5 * G(1 - 2 * d)), away.error + 1e-15) << d;
    EXPECT_LE(away.error, kRequested) << d;
    EXPECT_LE(double(out.evaluations), kFewTimes * far) << d;
  }
}

TEST(ExactStiffness, PrimaryRayCostIsBoundedAsAlphaGoesToOne) {
  RawGrid g = makeGrid({16, 16, 16}, [](int, int, int) { return 0.5f; });
  uint64_t mild = 0;
  for (double a : {0.5, 0.9, 0.99, 0.999999, 1 - 1e-9, 1.0}) {
    Scene sc = headOnScene(a);
    sc.shading.enabled = true;
    sc.light.direction = glm::dvec3(0, 0, -1);
    PreparedScene p = prepareScene(sc, g);
    RaycastSetup s = makeRaycastSetup(p);
    LightSpace ls = makeLightSpace(s.light, s.boxMinWorld, s.boxMaxWorld, false);
    ExactSetup e;
    e.kinks = findTransferKinks(s.transfer);
    ExactRaycastSetup re;
    re.kinks = &e.kinks;
    ExactCounters c;
    auto shadow = [&](glm::dvec3 q, double err) {
      return exactShadowTransmittance(s, ls, e, q, err, &c);
    };
    ExactPixel px = castRayExact(s, re, vec3(0.3, 0.2, 1000), vec3(0, 0, -1), shadow, {}, &c);
    if (a == 0.5) mild = c.evaluations;
    EXPECT_LE(double(c.evaluations), kFewTimes * double(mild)) << a;
    const double as = stored(a);
    const double sigma = as < 1 ? -std::log1p(-as) : INFINITY;
    const double T = as < 1 ? std::exp(-16 * sigma) : 0.0;
    const double expected =
        sc.shading.ambient * (1 - T) + sc.shading.diffuse * (as < 1 ? 16 * sigma * T : 0.0);
    EXPECT_NEAR(px.result.rgba.r, expected, px.error + kFloatRounding) << a;
    EXPECT_LE(px.error, kRequested) << a;
  }
  EXPECT_GT(mild, 0u);
}

double meanAbsDifference(const Image& a, const Image& b) {
  double sum = 0;
  for (size_t i = 0; i < a.pixels.size(); i += a.channels.size())
    for (size_t c = 0; c < 3; ++c) sum += std::abs(a.pixels[i + c] - b.pixels[i + c]);
  return sum / double(a.pixels.size() / a.channels.size() * 3);
}

TEST(ExactMode, DiscreteMarchConvergesToTheExactIntegral) {
  // A smooth shaded field (a Gaussian blob) seen in perspective, no early termination.
  RawGrid g = makeGrid({32, 32, 32}, [](int x, int y, int z) {
    glm::dvec3 p = (glm::dvec3(x, y, z) + 0.5) / 32.0 - 0.5;
    return float(std::exp(-glm::dot(p, p) / 0.06));
  });
  Scene s;
  s.transfer.keys = {{0.0, {0.9, 0.6, 0.3, 0.0}}, {1.0, {0.3, 0.6, 0.9, 0.4}}};
  s.render.width = s.render.height = 24;
  s.render.terminationOpacity = 1.0;
  s.volume.window = glm::dvec2(0, 1);
  Image exact = frameChannelsOf(renderMode(s, g, ShadowMode::Exact));
  std::vector<double> errors;
  for (double step : {1.0, 0.5, 0.25, 0.125}) {
    s.render.stepVoxels = step;
    errors.push_back(meanAbsDifference(renderMode(s, g, ShadowMode::Discrete), exact));
  }
  for (size_t k = 1; k < errors.size(); ++k) EXPECT_LT(errors[k], 0.75 * errors[k - 1]) << k;
  EXPECT_LT(errors.back(), 2e-3);
  EXPECT_GT(errors.front(), 1e-4);  // the comparison sees the step
}

TEST(ExactShadowsMode, WithoutShadowsIsTheDiscreteMarchBitForBit) {
  // The same primary march: only the shadow factor differs, and `none` has none.
  RawGrid g = makeGrid({16, 16, 16}, [](int x, int y, int z) { return float(x + y + z) / 45; });
  Scene s;
  s.transfer.keys = {{0.0, {0.9, 0.6, 0.3, 0.0}}, {1.0, {0.3, 0.6, 0.9, 0.6}}};
  s.render.width = s.render.height = 16;
  s.volume.window = glm::dvec2(0, 1);
  Image exactShadows = renderMode(s, g, ShadowMode::ExactShadows);
  EXPECT_EQ(exactShadows.channels, exactChannels());
  EXPECT_TRUE(imagesIdentical(frameChannelsOf(exactShadows), renderMode(s, g, ShadowMode::Discrete),
                              "exact_shadows_none"));
}

// A homogeneous 16^3 slab lit from behind (-z) and seen head-on from +z: the first sample of
// every ray lies on the front face, 16 world units of medium before the light, so its exact
// shadow factor is exp(-sigma 16) = (1 - a)^16. Discrete feelers start `offset` out and miss
// part of the slab, so they do not reach it.
TEST(ExactShadowsMode, RaysShadowOnAHomogeneousSlabIsTheClosedForm) {
  RawGrid g = makeGrid({16, 16, 16}, [](int, int, int) { return 0.5f; });
  const double a = 0.1;
  Scene s = headOnScene(a);
  s.technique.name = "rays";
  s.light.direction = glm::dvec3(0, 0, -1);
  // Unlit, the plan would leave the shadow out (S 1); the test reads the shadow channel.
  s.render.leaveOut = false;
  const double expected = std::pow(1 - a, 16);
  Image exactShadows = renderMode(s, g, ShadowMode::ExactShadows);
  Image discrete = renderMode(s, g, ShadowMode::Discrete);
  const int sc = exactShadows.channelIndex("shadow");
  for (int y = 0; y < exactShadows.height; ++y)
    for (int x = 0; x < exactShadows.width; ++x) {
      EXPECT_NEAR(exactShadows.at(x, y, sc), expected, 1e-6) << x << "," << y;
      EXPECT_GT(std::abs(discrete.at(x, y, sc) - expected), 1e-2) << x << "," << y;
      // The primary march is the discrete one: same samples, same opacity.
      EXPECT_EQ(exactShadows.at(x, y, exactShadows.channelIndex("samples")),
                discrete.at(x, y, discrete.channelIndex("samples")));
    }
}

// An opaque slab casting an exact shadow edge onto a semi-transparent receiver. The 16 x 16 x 4
// volume holds intensity r everywhere but the texels x < 8, y >= 8 (intensity 1); the light is
// straight up (+y), the table a constant alpha a and white colour, tau = 0.5. Along a light path
// at texel x-coordinate 7 + w the field above row 8 is (1 - w) + w r, which reaches tau exactly
// for w <= (1 - tau) / (1 - r): S jumps from 0 to 1 at u* = 7 + (1 - tau) / (1 - r). A ray along
// +x through the rows y <= 6 sees the constant field r (no gradient: n.L = 1, no highlight), so
// with x_j the distance from the box entry to the jump and L = 16 the box length,
//   C = ambient (1 - e^{-sigma L}) + diffuse (e^{-sigma x_j} - e^{-sigma L}).
constexpr double kReceiver = 0.2, kTau = 0.5;
constexpr double kJumpTexel = 7 + (1 - kTau) / (1 - kReceiver);
RawGrid slabOverReceiver() {
  return makeGrid({16, 16, 4},
                  [](int x, int y, int) { return x < 8 && y >= 8 ? 1.0f : float(kReceiver); });
}
Scene receiverScene(double a) {
  Scene s = headOnScene(a, 16);
  s.camera.position = glm::dvec3(-1000, 0, 0);
  s.camera.orthoWidth = 20;
  s.shading.enabled = true;
  s.technique.name = "rays-opaque";
  s.technique.tau = kTau;
  s.light.direction = glm::dvec3(0, 1, 0);
  return s;
}
// The closed form of a ray along +x (box x in [-8, 8], texel i at x = i - 7.5).
double receiverColour(const Scene& s, double a, double jumpTexel = kJumpTexel) {
  const double sigma = -std::log1p(-stored(a)), L = 16, xj = jumpTexel - 7.5 + 8;
  return s.shading.ambient * (1 - std::exp(-sigma * L)) +
         s.shading.diffuse * (std::exp(-sigma * xj) - std::exp(-sigma * L));
}
// The pixels whose ray runs along +x through the receiver rows (y texel in [0.5, 6]), away from
// the z faces (where the ray would graze the box).
template <class Fn>
int forEachReceiverRay(const PreparedScene& p, Fn&& fn) {
  const RenderDesc& rd = p.scene.render;
  const Camera cam = makeCamera(p.scene.camera, p.volume.extentWorld(), rd.width, rd.height, 0);
  int n = 0;
  for (int y = 0; y < rd.height; ++y)
    for (int x = 0; x < rd.width; ++x) {
      vec3 o, d;
      cam.generateRay(x, y, o, d);
      if (d.x < 0.999f || o.y < -7.0f || o.y > -1.5f || std::abs(o.z) > 1.5f) continue;
      fn(x, y, o, d);
      ++n;
    }
  return n;
}

TEST(ExactOpaqueShadow, ShadowEdgeOnAReceiverIsTheClosedFormWithinTheBound) {
  for (double a : {0.02, 0.1, 0.3}) {
    const Scene s = receiverScene(a);
    PreparedScene p = prepareScene(s, slabOverReceiver());
    RenderStats st;
    Image img = renderPrepared(p, ShadowMode::Exact, 0, &st);
    const double expected = receiverColour(s, a);
    const int ec = img.channelIndex("exact_error");
    const int rays = forEachReceiverRay(p, [&](int x, int y, vec3, vec3) {
      const double err = img.at(x, y, ec);
      EXPECT_LE(err, kRequested) << a << " " << x << "," << y;
      EXPECT_NEAR(img.at(x, y, 0), expected, err + kFloatRounding) << a << " " << x << "," << y;
      // The check can fail: the edge a hundredth of a texel away is far outside the bound.
      EXPECT_GT(std::abs(img.at(x, y, 0) - receiverColour(s, a, kJumpTexel + 0.01)),
                10 * (err + kFloatRounding));
    });
    EXPECT_GE(rays, 4);
    EXPECT_EQ(st.exactBudgetPixels, 0u) << a;
  }
}

// The unresolved steps' bound is what makes the estimate a bound: with too small a refinement
// budget the estimate still holds the true error (and says the budget was spent), but the same
// estimate without the unresolved part (an integrator that took its node values as settled)
// does not.
TEST(ExactOpaqueShadow, AnEstimateWithoutTheUnresolvedBoundIsCaught) {
  const double a = 0.3;
  const Scene s = receiverScene(a);
  PreparedScene p = prepareScene(s, slabOverReceiver());
  const RaycastSetup setup = makeRaycastSetup(p);
  const auto st = buildShadowState(p, setup, ShadowMode::Exact);
  ExactRaycastSetup e;
  e.referenceStepWorld = 1;
  e.kinks = &st->exact.kinks;
  e.stepShadow = hasStepShadow(st->technique);
  ASSERT_TRUE(e.stepShadow);
  auto S = [&](glm::dvec3 q, double err) { return exactShadow(*st, setup, q, err); };
  const double expected = receiverColour(s, a);
  int caught = 0;
  for (int budget : {0, 1, 2, 4}) {
    e.refinementBudget = budget;
    forEachReceiverRay(p, [&](int, int, vec3 o, vec3 d) {
      const ExactPixel px = castRayExact(setup, e, o, d, S);
      const double trueError = std::abs(double(px.result.rgba.r) - expected);
      EXPECT_TRUE(px.budgetSpent) << budget;
      EXPECT_GT(px.unresolved, 0.0) << budget;
      EXPECT_LE(trueError, px.error + kFloatRounding) << budget;
      caught += trueError > px.error - px.unresolved;
    });
  }
  EXPECT_GT(caught, 0);
  // With the default budget the edge is resolved to the request.
  e.refinementBudget = kOpaqueRefinements;
  forEachReceiverRay(p, [&](int, int, vec3 o, vec3 d) {
    const ExactPixel px = castRayExact(setup, e, o, d, S);
    EXPECT_FALSE(px.budgetSpent);
    EXPECT_LE(px.error, kRequested);
    EXPECT_NEAR(double(px.result.rgba.r), expected, px.error + kFloatRounding);
  });
}

TEST(ExactMode, ImagesAreBitwiseIdenticalForAnyThreadCount) {
  // rays-opaque: the refinement of its unresolved steps is per pixel, in a fixed order.
  for (const char* technique : {"rays", "rays-opaque"})
    for (ShadowMode mode : {ShadowMode::ExactShadows, ShadowMode::Exact}) {
      Scene sc = loadScene("builtin:synthetic", {{"render.width", "8"},
                                                 {"render.height", "8"},
                                                 {"render.tile_size", "4"},
                                                 {"render.exact_error", "1e-3"},
                                                 {"technique.name", technique}});
      PreparedScene p = prepareScene(sc);
      EXPECT_TRUE(imagesIdentical(renderPrepared(p, mode, 1), renderPrepared(p, mode, 2),
                                  std::string("exact_threads_") + shadowModeName(mode)));
    }
}

TEST(ErrorDecomposition, ColourDifferenceIsOverRGBAOnly) {
  Image a, b;
  a.width = b.width = 2;
  a.height = b.height = 1;
  a.channels = b.channels = frameChannels();
  a.pixels.assign(2 * a.channels.size(), 0.0f);
  b.pixels = a.pixels;
  b.pixels[1] = 0.5f;                       // pixel 0, G
  b.pixels[a.channels.size() + 3] = 0.25f;  // pixel 1, A
  b.pixels[4] = 9.0f;                       // depth: not colour
  ImageDifference d = colourDifference(a, b);
  EXPECT_EQ(d.maxAbs, 0.5);
  EXPECT_DOUBLE_EQ(d.meanAbs, 0.75 / 8);
}

TEST(ErrorDecomposition, SeparatesTheShadowApproximationFromThePrimaryMarch) {
  RawGrid g = makeGrid({16, 16, 16}, [](int, int, int) { return 0.5f; });
  Scene s = headOnScene(0.1);
  s.shading.enabled = true;
  s.light.direction = glm::dvec3(0, 0, -1);
  s.render.stepVoxels = 0.7;  // 23 samples cover 16.1 voxels: the march's error shows
  // Without shadows there is no shadow approximation; the primary march's error remains.
  Decomposition none = decompose(prepareScene(s, g));
  EXPECT_EQ(none.shadowApproximation.difference.maxAbs, 0.0);
  EXPECT_GT(none.primaryMarch.difference.maxAbs, 10 * none.primaryMarch.errorBar);
  // Feelers start `offset` out and miss part of the slab: an error well above its error bar.
  s.technique.name = "rays";
  Decomposition rays = decompose(prepareScene(s, g));
  EXPECT_GT(rays.shadowApproximation.difference.maxAbs, 10 * rays.shadowApproximation.errorBar);
  EXPECT_LE(rays.primaryMarch.errorBar, 2 * kRequested);
}

// `volshadow decompose ... --json`, parsed (the float error needs the double twin).
nlohmann::json decomposeJson(const std::string& args) {
  const CliRun r = runCli("decompose " + args + " --json");
  EXPECT_EQ(r.exitCode, 0) << r.output;
  return nlohmann::json::parse(r.output, nullptr, false);
}
bool haveDoubleTwin() { return std::string(VOLSHADOW_DOUBLE_CLI).size() > 0; }

TEST(ErrorDecomposition, FloatErrorIsTinyButNonZeroOnAShadedScene) {
  if (!haveDoubleTwin()) GTEST_SKIP() << "built without VOLSHADOW_DOUBLE_TWIN";
  const nlohmann::json j = decomposeJson(
      "builtin:synthetic --technique rays --set render.width=12 --set render.height=12 "
      "--exact-error 1e-3 --double-binary " VOLSHADOW_DOUBLE_CLI);
  const nlohmann::json& f = j["float"];
  ASSERT_TRUE(f.is_object()) << j.dump();
  // Float rounding along a march of a few hundred samples: far below the shadow and march
  // errors, far above the double image's own rounding to float.
  EXPECT_GT(f["max_abs"].get<double>(), 10 * f["error_bar"].get<double>());
  EXPECT_LT(f["max_abs"].get<double>(), 1e-4);
  EXPECT_GT(f["error_bar"].get<double>(), 0.0);
  EXPECT_GT(j["shadow_approximation"]["max_abs"].get<double>(), 100 * f["max_abs"].get<double>());
}

// 16 samples of alpha 1/2, white, unshaded, one voxel apart in a homogeneous volume: every
// composited value is dyadic, so float and double compute the same image bit for bit.
TEST(ErrorDecomposition, FloatErrorIsZeroWhereTheMarchIsExactInFloat) {
  if (!haveDoubleTwin()) GTEST_SKIP() << "built without VOLSHADOW_DOUBLE_TWIN";
  const std::string dir = outputDir("float_error_exact");
  std::ofstream(dir + "/h_16x16x16_uint8.raw", std::ios::binary)
      << std::string(16 * 16 * 16, char(128));
  std::ofstream(dir + "/s.json") << R"({
    "volume": {"file": "h_16x16x16_uint8.raw"},
    "transfer_function": {"keys": [{"intensity": 0, "color": [1, 1, 1], "alpha": 0.5},
                                   {"intensity": 1, "color": [1, 1, 1], "alpha": 0.5}]},
    "camera": {"type": "orthographic", "position": [0, 0, 1000], "look_at": [0, 0, 0], "width": 4},
    "shading": {"enabled": false},
    "render": {"width": 4, "height": 4, "step": 1.0, "termination_opacity": 1.0,
               "background": [0, 0, 0, 0]}})";
  const nlohmann::json j =
      decomposeJson(dir + "/s.json --technique none --double-binary " VOLSHADOW_DOUBLE_CLI);
  ASSERT_TRUE(j["float"].is_object()) << j.dump();
  EXPECT_EQ(j["float"]["max_abs"].get<double>(), 0.0);
  // The frame is not empty (1 - 2^-16 of white): its bar, 2^-24 of the largest value, is not 0.
  EXPECT_GT(j["float"]["error_bar"].get<double>(), 0.0);
}

TEST(ErrorDecomposition, AMissingDoubleBinaryIsAnErrorNamingTheFlag) {
  const CliRun r = runCli(
      "decompose builtin:synthetic --technique none --set render.width=4 --set render.height=4 "
      "--double-binary /nonexistent/volshadow_double");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_NE(r.output.find("--double-binary"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace vs::test
