// The shading models (shading.model) against closed forms on a homogeneous slab: single
// scattering under a directional light (isotropic and Henyey-Greenstein), emission-absorption
// as the compositing closed form, and the discrete march converging to the exact integral.
#include <cmath>

#include "test_util.h"

namespace vs::test {
namespace {

constexpr double kPi = 3.14159265358979323846;
// The float image's rounding of a value near 1 (2^-23 is above half an ulp of 1).
constexpr double kFloatRounding = 1.2e-7;
// The discrete march in float: a 16-sample sum of values up to 2, a few ulp each.
constexpr double kDiscreteTolerance = 1e-5;
constexpr int kDepth = 16;  // the slab's voxels along the view

RawGrid slab() {
  return makeGrid({kDepth, kDepth, kDepth}, [](int, int, int) { return 0.5f; });
}

// The table holds float: the closed forms take the alpha it stores.
double stored(double a) { return double(float(a)); }

// Henyey-Greenstein, written from its formula: (1 - g^2) / (4 pi (1 + g^2 - 2 g cos)^1.5).
double hg(double g, double cosTheta) {
  return (1 - g * g) / (4 * kPi * std::pow(1 + g * g - 2 * g * cosTheta, 1.5));
}

// The slab head-on from +z (headOnScene), single-scattering with anisotropy g, a grey albedo and
// a directional light of radiance `radiance` travelling along -toLight.
Scene scatteringSlab(double a, double g, glm::dvec3 toLight, double radiance = 3.0) {
  Scene s = headOnScene(a);
  s.shading.enabled = true;
  s.shading.model = "single-scattering";
  s.shading.anisotropy = g;
  s.transfer.keys = {{0.0, {0.8, 0.8, 0.8, a}}, {1.0, {0.8, 0.8, 0.8, a}}};
  s.light.direction = toLight;
  s.light.intensity = radiance;
  return s;
}

// Unshadowed (technique none), the colour is constant along the ray, so the discrete march gives
// the compositing closed form exactly: C = albedo (ambient + E p(theta)) (1 - (1 - a)^16), with
// cos theta = -toLight . toEye (toEye = +z). Lit from behind (theta = 0) and from the side.
TEST(ShadingModelClosedForm, UnshadowedSingleScatteringIsAlbedoTimesAmbientPlusRadianceTimesPhase) {
  const double a = 0.1, E = 3.0, albedo = double(0.8f);
  struct Case {
    double g;
    glm::dvec3 toLight;
    double cosTheta;
  };
  for (const Case& c :
       {Case{0.0, {0, 0, -1}, 1.0}, Case{0.0, {1, 0, 0}, 0.0}, Case{0.6, {0, 0, -1}, 1.0},
        Case{-0.4, {1, 0, 0}, 0.0}, Case{0.3, {0, 0, 1}, -1.0}}) {
    Scene s = scatteringSlab(a, c.g, c.toLight, E);
    Image img = render(s, slab());
    const double opacity = 1 - std::pow(1 - stored(a), kDepth);
    const double phase = hg(c.g, c.cosTheta);
    const double expected = albedo * (s.shading.ambient + E * phase) * opacity;
    EXPECT_NEAR(img.at(4, 4, 0), expected, kDiscreteTolerance) << "g " << c.g;
    // The check can fail: a phase normalised to 1 (no 1/(4 pi)) is far off.
    const double wrong = albedo * (s.shading.ambient + E * phase * 4 * kPi) * opacity;
    EXPECT_GT(std::abs(img.at(4, 4, 0) - wrong), 100 * kDiscreteTolerance) << "g " << c.g;
  }
}

// Lit from behind (-z) with `rays`, exact: a point at depth s has S = exp(-sigma (16 - s)), so
//   C = albedo (ambient (1 - e^{-16 sigma}) + E p(0) 16 sigma e^{-16 sigma}).
TEST(ShadingModelClosedForm, BacklitSlabSingleScatteringIsTheClosedFormInExactMode) {
  const double E = 3.0, albedo = double(0.8f);
  for (double g : {0.0, 0.5, -0.3}) {
    for (double a : {0.05, 0.2}) {
      Scene s = scatteringSlab(a, g, {0, 0, -1}, E);
      s.technique.name = "rays";
      const double sigma = -std::log1p(-stored(a)), T = std::exp(-kDepth * sigma);
      const double phase = hg(g, 1.0);
      const double expected =
          albedo * (s.shading.ambient * (1 - T) + E * phase * kDepth * sigma * T);
      Image exact = renderPrepared(prepareScene(s, slab()), ShadowMode::Exact);
      const double err = exact.at(4, 4, exact.channelIndex("exact_error"));
      EXPECT_LE(err, kDefaultExactError) << g << " " << a;
      EXPECT_NEAR(exact.at(4, 4, 0), expected, err + kFloatRounding) << g << " " << a;
      const double wrong =
          albedo * (s.shading.ambient * (1 - T) + E * phase * 4 * kPi * kDepth * sigma * T);
      EXPECT_GT(std::abs(exact.at(4, 4, 0) - wrong), 100 * kDefaultExactError) << g << " " << a;
    }
  }
}

// Lit from the side (+x) with `rays`, exact: the light crosses 8 - x of the slab to a point at
// x, the same for every depth, and cos theta = 0, so
//   C = albedo (ambient + E p(90 deg) e^{-sigma (8 - x)}) (1 - e^{-16 sigma}).
TEST(ShadingModelClosedForm, SideLitSlabSingleScatteringFollowsTheLightsPathInExactMode) {
  const double E = 3.0, albedo = double(0.8f), a = 0.1, g = 0.7;
  Scene s = scatteringSlab(a, g, {1, 0, 0}, E);
  s.technique.name = "rays";
  Image exact = renderPrepared(prepareScene(s, slab()), ShadowMode::Exact);
  const double sigma = -std::log1p(-stored(a)), T = std::exp(-kDepth * sigma);
  const double halfSlab = kDepth / 2.0, pixelWidth = *s.camera.orthoWidth / s.render.width;
  for (int px = 0; px < s.render.width; ++px) {
    const double x = -*s.camera.orthoWidth / 2 + (px + 0.5) * pixelWidth;
    const double expected =
        albedo * (s.shading.ambient + E * hg(g, 0.0) * std::exp(-sigma * (halfSlab - x))) * (1 - T);
    const double err = exact.at(px, 4, exact.channelIndex("exact_error"));
    EXPECT_NEAR(exact.at(px, 4, 0), expected, err + kFloatRounding) << px;
  }
}

// Emission-absorption: the transfer-function colour, unlit and unshadowed, whatever the light
// and technique: C = colour (1 - (1 - a)^16) discretely and colour (1 - e^{-16 sigma}) exactly.
TEST(ShadingModelClosedForm, EmissionAbsorptionIsTheCompositingClosedFormUnshadowed) {
  const double a = 0.2;
  const glm::dvec3 colour(0.9, 0.5, 0.25);
  Scene s = headOnScene(a);
  s.shading.enabled = true;
  s.shading.model = "emission-absorption";
  s.transfer.keys = {{0.0, {colour.r, colour.g, colour.b, a}},
                     {1.0, {colour.r, colour.g, colour.b, a}}};
  s.technique.name = "rays";
  s.light.direction = glm::dvec3(0, 0, -1);  // from behind: any shadow would darken the slab
  const double opacity = 1 - std::pow(1 - stored(a), kDepth);
  Image img = render(s, slab());
  Image exact = renderPrepared(prepareScene(s, slab()), ShadowMode::Exact);
  for (int c = 0; c < 3; ++c) {
    const double expected = double(float(colour[c])) * opacity;
    EXPECT_NEAR(img.at(4, 4, c), expected, kDiscreteTolerance) << c;
    const double err = exact.at(4, 4, exact.channelIndex("exact_error"));
    EXPECT_NEAR(exact.at(4, 4, c), expected, err + kFloatRounding) << c;
  }
  // S multiplies nothing here, so the plan leaves the shadow out (the shadow channel holds 1);
  // with every stage run the channel reports the technique's factor (the slab does shadow
  // itself) and the colour is the same.
  EXPECT_EQ(img.at(4, 4, img.channelIndex("shadow")), 1.0f);
  s.render.leaveOut = false;
  Image everyStage = render(s, slab());
  EXPECT_LT(everyStage.at(4, 4, everyStage.channelIndex("shadow")), 0.5f);
  for (int c = 0; c < 3; ++c) EXPECT_EQ(everyStage.at(4, 4, c), img.at(4, 4, c)) << c;
}

// A smooth field in perspective with a point light: the discrete march's single scattering
// (HG, g = 0.5, no shadow) converges to the exact integral as the step shrinks.
TEST(ShadingModelExactMode, DiscreteSingleScatteringConvergesToTheExactIntegral) {
  RawGrid grid = makeGrid({24, 24, 24}, [](int x, int y, int z) {
    glm::dvec3 p = (glm::dvec3(x, y, z) + 0.5) / 24.0 - 0.5;
    return float(std::exp(-glm::dot(p, p) / 0.06));
  });
  Scene s;
  s.transfer.keys = {{0.0, {0.9, 0.6, 0.3, 0.0}}, {1.0, {0.3, 0.6, 0.9, 0.4}}};
  s.render.width = s.render.height = 16;
  s.render.terminationOpacity = 1.0;
  s.volume.window = glm::dvec2(0, 1);
  s.shading.model = "single-scattering";
  s.shading.anisotropy = 0.5;
  s.light.type = "point";
  s.light.position = glm::dvec3(30, 10, -20);
  s.light.intensity = 4.0;
  Image exact = renderPrepared(prepareScene(s, grid), ShadowMode::Exact);
  auto meanAbsDifference = [](const Image& a, const Image& b) {
    double sum = 0;
    for (int y = 0; y < a.height; ++y)
      for (int x = 0; x < a.width; ++x)
        for (int c = 0; c < 3; ++c) sum += std::abs(double(a.at(x, y, c)) - double(b.at(x, y, c)));
    return sum / (3.0 * a.width * a.height);
  };
  std::vector<double> errors;
  for (double step : {1.0, 0.5, 0.25}) {
    s.render.stepVoxels = step;
    errors.push_back(meanAbsDifference(render(s, grid), exact));
  }
  for (size_t k = 1; k < errors.size(); ++k) EXPECT_LT(errors[k], 0.75 * errors[k - 1]) << k;
  EXPECT_LT(errors.back(), 2e-3);
  EXPECT_GT(errors.front(), 1e-5);  // the comparison sees the step (float noise is ~1e-7)
}

}  // namespace
}  // namespace vs::test
