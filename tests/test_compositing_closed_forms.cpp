// Closed forms of front-to-back compositing through a homogeneous slab.
#include <cmath>

#include "test_util.h"

namespace vs::test {
namespace {

const ivec3 kSlabDims{16, 16, 16};

RawGrid homogeneous() {
  return makeGrid(kSlabDims, [](int, int, int) { return 0.5f; });
}

float centreOpacity(const Image& img) {
  return img.at(img.width / 2, img.height / 2, img.channelIndex("opacity"));
}

TEST(CompositingClosedForm, SlabHeadOnGivesOneMinusOneMinusAlphaToTheN) {
  for (double a : {0.01, 0.1, 0.5, 0.9}) {
    Image img = render(headOnScene(a), homogeneous());
    const int n = kSlabDims.z;  // one sample per voxel of depth at step = reference step
    const double expected = 1.0 - std::pow(1.0 - a, n);
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x) {
        EXPECT_NEAR(img.at(x, y, img.channelIndex("opacity")), expected, 1e-6) << "alpha " << a;
        EXPECT_NEAR(img.at(x, y, img.channelIndex("A")), expected, 1e-6);
        // White samples: premultiplied colour equals opacity.
        EXPECT_NEAR(img.at(x, y, 0), expected, 1e-6);
        // Past a = 0.5 the float opacity reaches exactly 1 before the last sample, which ends
        // the ray even with termination off (later samples could add nothing).
        if (a <= 0.5) {
          EXPECT_EQ(img.at(x, y, img.channelIndex("samples")), float(n));
        }
      }
  }
}

TEST(CompositingClosedForm, HalvingTheStepWithOpacityCorrectionLeavesTheSlabUnchanged) {
  for (double a : {0.05, 0.2, 0.6}) {
    Scene s = headOnScene(a);
    float full = centreOpacity(render(s, homogeneous()));
    s.render.stepVoxels = 0.5;
    Image half = render(s, homogeneous());
    EXPECT_EQ(half.at(half.width / 2, half.height / 2, half.channelIndex("samples")), 32.0f);
    EXPECT_NEAR(centreOpacity(half), full, 1e-5) << "alpha " << a;
    s.render.stepVoxels = 0.25;
    EXPECT_NEAR(centreOpacity(render(s, homogeneous())), full, 1e-5) << "alpha " << a;
  }
}

TEST(CompositingClosedForm, DroppingOpacityCorrectionFailsTheHalvingTest) {
  // A wrong implementation (no correction: the reference step follows the step) must be caught
  // by the tolerance above.
  Scene s = headOnScene(0.2);
  float full = centreOpacity(render(s, homogeneous()));
  s.render.stepVoxels = 0.5;
  s.render.referenceStepVoxels = 0.5;
  EXPECT_GT(std::abs(centreOpacity(render(s, homogeneous())) - full), 1e-2);
}

TEST(CompositingClosedForm, EarlyTerminationStopsAtTheConfiguredOpacity) {
  Scene s = headOnScene(0.5);
  s.render.terminationOpacity = 0.9;
  Image img = render(s, homogeneous());
  // 1 - 0.5^k >= 0.9 first at k = 4.
  EXPECT_EQ(img.at(4, 4, img.channelIndex("samples")), 4.0f);
  EXPECT_NEAR(img.at(4, 4, img.channelIndex("opacity")), 1.0 - std::pow(0.5, 4), 1e-6);
}

TEST(CompositingClosedForm, BackgroundIsCompositedUnderTheRay) {
  Scene s = headOnScene(0.1);
  s.render.background = glm::dvec4(0.2, 0.4, 0.6, 1.0);
  Image img = render(s, homogeneous());
  const double T = std::pow(0.9, 16);
  EXPECT_NEAR(img.at(3, 3, 0), (1 - T) + T * 0.2, 1e-6);
  EXPECT_NEAR(img.at(3, 3, 2), (1 - T) + T * 0.6, 1e-6);
  EXPECT_NEAR(img.at(3, 3, 3), 1.0, 1e-6);
}

TEST(CompositingClosedForm, DepthIsTheDistanceToTheFirstContributingSample) {
  // Empty in front (z >= 8 voxel is zero alpha), slab behind: the ray enters the box at
  // distance 1000 - 8 and meets the first non-zero sample 8 voxels later.
  Scene s = headOnScene(0.3);
  s.transfer.keys = {
      {0.0, {1, 1, 1, 0}}, {0.4, {1, 1, 1, 0}}, {0.6, {1, 1, 1, 0.3}}, {1.0, {1, 1, 1, 0.3}}};
  RawGrid g = makeGrid(kSlabDims, [](int, int, int z) { return z < 8 ? 1.0f : 0.0f; });
  Image img = render(s, g);
  // The field ramps from 0 at world z = +0.5 to 1 at z = -0.5; samples sit at z = 8 - i, so
  // the first with value above 0.4 is i = 8 at z = 0 (value 0.5), distance 1000.
  EXPECT_NEAR(img.at(4, 4, img.channelIndex("depth")), 1000.0, 1e-3);
  s.render.background = glm::dvec4(0.0);
  RawGrid empty = makeGrid(kSlabDims, [](int, int, int) { return 0.0f; });
  EXPECT_EQ(render(s, empty).at(4, 4, img.channelIndex("depth")), -1.0f);
}

}  // namespace
}  // namespace vs::test
