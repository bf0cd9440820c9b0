// The formulations that keep float answers at the extremes, on the CPU (the GLSL twins run the
// same arithmetic and are held to it by parity): opacity correction and optical depth for tiny
// alphas, a far point light's distances and map coordinates, a point light on a sample, and the
// renderer's refusal to write a non-finite value. Each test also shows that the naive formula
// it replaces fails the same check.
#include <cmath>
#include <limits>

#include "base/error.h"
#include "march/light_space.h"
#include "techniques/shadow_rays.h"
#include "test_util.h"

namespace vs::test {
namespace {

// 1 - (1 - a)^r in long double: -expm1(r log1p(-a)).
long double exactCorrection(float a, float r) {
  if (a >= 1.0f) return 1.0L;
  return -std::expm1(static_cast<long double>(r) * std::log1p(-static_cast<long double>(a)));
}

// The formula the project used before: 1 - exp2(r log2(1 - a)) in float.
float naiveCorrection(float a, float r) { return 1.0f - std::exp2(r * std::log2(1.0f - a)); }

// The documented bound of correctOpacity in float (common.h): the exp2 branch's rounding near 1
// (2^-24) over its smallest result (1 - 2^-1/16 = 0.042), with margin for log2's own ulp.
constexpr double kCorrectionRelativeBound = 4e-6;

TEST(OpacityCorrection, KeepsEveryAlphaAndStepRatioToItsBound) {
  const float alphas[] = {1e-30f,  1e-12f,  1e-9f, 1e-7f, 6e-8f, 1e-5f,  1e-3f,
                          0.0624f, 0.0626f, 0.2f,  0.5f,  0.9f,  0.999f, 1.0f - 1e-6f};
  const float ratios[] = {1e-3f, 0.02f, 0.5f, 1.0f, 2.0f, 8.0f, 1000.0f};
  for (float a : alphas)
    for (float r : ratios) {
      long double want = exactCorrection(a, r);
      double got = double(correctOpacity(Real(a), Real(r)));
      ASSERT_GT(got, 0.0) << "a " << a << " r " << r;
      EXPECT_LE(std::abs(double((got - want) / want)), kCorrectionRelativeBound)
          << "a " << a << " r " << r << " got " << got << " want " << double(want);
    }
  // Opaque stays exactly opaque.
  for (float r : ratios) EXPECT_EQ(correctOpacity(Real(1), Real(r)), Real(1));
  EXPECT_EQ(correctOpacity(Real(0), Real(0.5)), Real(0));
}

TEST(OpacityCorrection, TheNaiveFormulaFailsTheSameBound) {
  // render.step 0.01 voxel with alpha 1e-7 per reference step: the measured all-zero opacity.
  EXPECT_EQ(naiveCorrection(1e-7f, 0.01f), 0.0f);
  long double want = exactCorrection(1e-3f, 1e-3f);
  EXPECT_GT(std::abs(double((naiveCorrection(1e-3f, 1e-3f) - want) / want)),
            kCorrectionRelativeBound);
}

TEST(OpticalDepth, SumsAbsorptionThatAProductOfFactorsNearOneLoses) {
  // 10^4 feeler samples of alpha 1e-8 at step ratio 0.5: T = (1 - a)^(5000).
  const float a = 1e-8f, r = 0.5f;
  const int n = 10000;
  Real depth = 0, product = 1;
  for (int k = 0; k < n; ++k) {
    depth = depth + opticalDepthLog2(Real(a), Real(r));
    product *= Real(1) - correctOpacity(Real(a), Real(r));
  }
  long double want = std::exp(static_cast<long double>(n) * r * std::log1p(-(long double)a));
  EXPECT_NEAR(double(transmittanceOfDepth(depth)), double(want), 1e-7);
  EXPECT_LT(transmittanceOfDepth(depth), Real(1));
  // The product form stays at exactly 1: each factor rounds to 1.
  EXPECT_EQ(product, Real(1));
  // Depth past the floor is exactly no light.
  EXPECT_EQ(transmittanceOfDepth(kOpaqueDepthLog2), Real(0));
}

// A 16^3 ramp volume seen head-on (test_util.h headOnScene), alpha per reference step `alpha`.
RawGrid ramp16() {
  return makeGrid(ivec3(16), [](int x, int, int) { return float(x) / 15.0f; });
}

TEST(StableFormulations, TinyAlphaAtATinyStepAccumulatesTheClosedFormOpacity) {
  const double alpha = 1e-7;
  Scene s = headOnScene(alpha, 4);
  s.render.stepVoxels = 0.01;
  Image img = render(s, ramp16());
  // Every ray crosses 16 voxels: n = 1600 samples of ratio 0.01, so 1 - (1 - a)^16.
  const int c = img.channelIndex("opacity");
  const int samples = img.channelIndex("samples");
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      ASSERT_EQ(img.at(x, y, samples), 1600.0f);
      long double want = -std::expm1(16.0L * std::log1p(-(long double)float(alpha)));
      EXPECT_NEAR(double(img.at(x, y, c)) / double(want), 1.0, 1e-4) << x << "," << y;
    }
}

TEST(StableFormulations, FeelerThroughTinyAlphaIsDimmedNotLeftAtOne) {
  Scene s = headOnScene(1e-8, 4);
  s.light.direction = glm::dvec3(0, 0, -1);  // light behind the slab: feelers cross all of it
  PreparedScene p = prepareScene(s, ramp16());
  RaycastSetup setup = makeRaycastSetup(p);
  LightSpace ls = makeLightSpace(setup.light, setup.boxMinWorld, setup.boxMaxWorld, false);
  FeelerSetup f;
  f.offsetWorld = 2, f.stepWorld = 0.5, f.stepRatio = 0.5;
  // From z = 7 towards -z the path inside the box (z in [-8, 8]) is 15 long: samples at
  // 2, 2.5, ..., 15, so n = 27 of ratio 0.5: T = (1 - a)^13.5.
  Real T = shadowRayTransmittance(setup, ls, f, vec3(0, 0, 7));
  long double want = std::exp(13.5L * std::log1p(-(long double)1e-8f));
  EXPECT_NEAR(double(T), double(want), 6e-8);
  EXPECT_LT(T, Real(1));
}

// The directional light of `direction`, or a point light `distance` away along it.
Scene lightAlong(Scene s, glm::dvec3 direction, double distance) {
  if (distance > 0) {
    s.light.type = "point";
    s.light.position = glm::normalize(direction) * distance;
  } else {
    s.light.type = "directional";
    s.light.direction = direction;
  }
  return s;
}

// Share of pixels whose colour or shadow differs by more than `tol`.
double shareDiffering(const Image& a, const Image& b, float tol) {
  const int shadow = a.channelIndex("shadow");
  size_t differ = 0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) {
      bool d = std::abs(a.at(x, y, shadow) - b.at(x, y, shadow)) > tol;
      for (int c = 0; c < 4; ++c) d |= std::abs(a.at(x, y, c) - b.at(x, y, c)) > tol;
      differ += d;
    }
  return double(differ) / double(a.width * a.height);
}

TEST(StableFormulations, AFarPointLightConvergesToTheDirectionalLight) {
  const glm::dvec3 dir(0.5, 0.8, 0.6);
  for (const std::string technique : {"none", "rays", "shadow-map", "deep-shadow-map"}) {
    std::vector<Override> o = {
        {"render.width", "32"}, {"render.height", "32"}, {"technique.name", technique}};
    if (techniqueTakes(technique, "resolution")) o.push_back({"technique.resolution", "64"});
    Scene base = loadScene("builtin:synthetic", o);
    Image directional = renderPrepared(prepareScene(lightAlong(base, dir, 0)));
    for (double distance : {1e9, 1e15, 1e20, 1e30}) {
      Image point = renderPrepared(prepareScene(lightAlong(base, dir, distance)));
      const int ld = point.channelIndex("light_distance");
      // Light distances run from the near surface, so they match the directional frame's.
      float worstDistance = 0;
      for (int y = 0; y < point.height; ++y)
        for (int x = 0; x < point.width; ++x)
          worstDistance =
              std::max(worstDistance, std::abs(point.at(x, y, ld) - directional.at(x, y, ld)));
      EXPECT_LT(worstDistance, 1e-2f) << technique << " at " << distance;
      // A map texel's edge may fall on the other side of a sample: a few pixels at most.
      EXPECT_LE(shareDiffering(point, directional, 1e-3f), 0.01) << technique << " at " << distance;
    }
  }
}

TEST(StableFormulations, APointLightOnASampleLightsIt) {
  // A 1-pixel orthographic ray down -z from z = 1000 meets the box at z = 8 and samples every
  // voxel: sample 8 is the box centre exactly, where the light is.
  for (const std::string technique : {"none", "rays", "rays-opaque"}) {
    Scene s = headOnScene(0.05, 1);
    s.shading.enabled = true;
    s.light.type = "point";
    s.light.position = glm::dvec3(0.0);
    s.technique.name = technique;
    Image img = render(s, ramp16());
    for (float v : img.pixels) ASSERT_TRUE(std::isfinite(v)) << technique;
    EXPECT_GT(img.at(0, 0, 0), 0.0f);
  }
  // The degenerate direction is the zero vector, and Phong lights such a sample as if facing it.
  EXPECT_EQ(stableNormalize(vec3(0)), vec3(0));
  PhongParams phong{Real(0.25), Real(0.75), Real(0.35), Real(32), true};
  vec3 c = shadePhong(phong, vec3(1), vec3(1, 0, 0), vec3(0), vec3(0, 0, 1), vec3(1), Real(1));
  EXPECT_EQ(c, vec3(Real(0.25) + Real(0.75)));
}

TEST(StableFormulations, StableLengthDoesNotOverflowFloat) {
  vec3 far(Real(3e30), Real(4e30), Real(0));
  EXPECT_FLOAT_EQ(float(stableLength(far)), 5e30f);
  EXPECT_FLOAT_EQ(float(stableNormalize(far).y), 0.8f);
}

TEST(NonFiniteGuard, ARenderWithANanFailsNamingTheChannelAndPixel) {
  Image img;
  img.width = 3, img.height = 2;
  img.channels = {"R", "G"};
  img.pixels.assign(12, 0.5f);
  EXPECT_NO_THROW(requireFinite(img, "test"));
  img.at(2, 1, 1) = std::numeric_limits<float>::quiet_NaN();
  img.at(0, 0, 0) = std::numeric_limits<float>::infinity();
  try {
    requireFinite(img, "test");
    FAIL() << "no error";
  } catch (const NonFiniteError& e) {
    std::string m = e.what();
    EXPECT_NE(m.find("2 non-finite"), std::string::npos) << m;
    EXPECT_NE(m.find("channel R of pixel (0, 0)"), std::string::npos) << m;
  }
}

}  // namespace
}  // namespace vs::test
