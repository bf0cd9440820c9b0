// Exact mode: the continuous primary-ray integral against the closed form, and the discrete
// march converging to it as the step shrinks.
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

TEST(ExactMode, HomogeneousSlabGivesTheContinuousAbsorptionLaw) {
  // 16 voxels of alpha a per reference step: opacity 1 - (1 - a)^16, continuously.
  RawGrid g = makeGrid({16, 16, 16}, [](int, int, int) { return 0.5f; });
  for (double a : {0.01, 0.1, 0.4}) {
    Image img = renderMode(headOnScene(a), g, ShadowMode::Exact);
    const double expected = 1 - std::pow(1 - a, 16);
    EXPECT_NEAR(img.at(4, 4, img.channelIndex("opacity")), expected, 1e-6) << a;
    EXPECT_NEAR(img.at(4, 4, 0), expected, 1e-6) << a;  // white emission: C = opacity
  }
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
  Image exact = renderMode(s, g, ShadowMode::Exact);
  std::vector<double> errors;
  for (double step : {1.0, 0.5, 0.25, 0.125}) {
    s.render.stepVoxels = step;
    errors.push_back(meanAbsDifference(renderMode(s, g, ShadowMode::Discrete), exact));
  }
  for (size_t k = 1; k < errors.size(); ++k) EXPECT_LT(errors[k], 0.75 * errors[k - 1]) << k;
  EXPECT_LT(errors.back(), 2e-3);
  EXPECT_GT(errors.front(), 1e-4);  // the comparison sees the step
}

}  // namespace
}  // namespace vs::test
