// Bitwise determinism: thread count and empty-space skipping change no byte of the output.
#include "test_util.h"

namespace vs::test {
namespace {

Scene smallScene(const std::string& name, int size) {
  return loadScene("builtin:" + name, {{"render.width", std::to_string(size)},
                                       {"render.height", std::to_string(size + 8)},
                                       {"render.tile_size", "8"}});
}

Image renderWith(const PreparedScene& p, int threads) {
  RenderOptions opt;
  opt.threads = threads;
  RenderStats st;
  return renderFrame(p, opt, st);
}

TEST(Determinism, OneThreadAndAllThreadsGiveIdenticalBytes) {
  // `mixed` adds meshes (Embree hits, the mesh depth map) and a deep shadow map built in parallel.
  for (const char* name : {"synthetic", "cloud", "mixed"}) {
    PreparedScene p = prepareScene(smallScene(name, 96));
    Image one = renderWith(p, 1);
    EXPECT_TRUE(imagesIdentical(renderWith(p, 0), one, std::string(name) + "_all_threads"));
    EXPECT_TRUE(imagesIdentical(renderWith(p, 3), one, std::string(name) + "_3_threads"));
  }
}

TEST(Determinism, EmptySpaceSkippingChangesNoPixel) {
  for (const char* name : {"synthetic", "engine"}) {
    Scene s = smallScene(name, 80);
    PreparedScene skipping = prepareScene(s);
    ASSERT_GT(skipping.skip.emptyCount(), 0u) << name;  // the test would be vacuous otherwise
    s.render.emptySpaceSkipping = false;
    PreparedScene plain = prepareScene(s);
    RenderOptions opt;
    RenderStats a, b;
    Image withSkip = renderFrame(skipping, opt, a);
    Image without = renderFrame(plain, opt, b);
    EXPECT_GT(a.samplesSkipped, 0u);
    EXPECT_LT(a.samplesEvaluated, b.samplesEvaluated);
    EXPECT_EQ(a.samplesEvaluated + a.samplesSkipped, b.samplesEvaluated);
    EXPECT_TRUE(imagesIdentical(withSkip, without, std::string(name) + "_skipping"));
  }
}

TEST(Determinism, RaysMarchedSideBySideEqualRaysCastAlone) {
  PreparedScene p = prepareScene(smallScene("engine", 32));
  RaycastSetup setup = makeRaycastSetup(p);
  auto noShadow = [](vec3, int*) { return Real(1); };
  const vec3 eye(300, 200, 250);
  for (int g = 0; g < 64; ++g) {
    vec3 o[4], d[4];
    PixelResult grouped[4];
    for (int k = 0; k < 4; ++k) {
      o[k] = eye;
      d[k] = glm::normalize(-eye + vec3(Real(3 * g - 96), Real(7 * k - 10), Real(g % 5)));
    }
    RayCounters cg, ca;
    castRays<4>(setup, o, d, grouped, cg, noShadow);
    for (int k = 0; k < 4; ++k) {
      PixelResult alone = castRay(setup, o[k], d[k], ca, noShadow);
      EXPECT_EQ(std::memcmp(&alone, &grouped[k], sizeof(PixelResult)), 0) << g << " " << k;
    }
    EXPECT_EQ(cg.evaluated, ca.evaluated);
    EXPECT_EQ(cg.skipped, ca.skipped);
  }
}

TEST(Determinism, AWrongEmptyBlockIsCaught) {
  // Marking every block empty must change the image: the identity above is not vacuous.
  Scene s = smallScene("synthetic", 48);
  PreparedScene p = prepareScene(s);
  Image good = renderWith(p, 0);
  std::fill(p.skip.empty.begin(), p.skip.empty.end(), uint8_t(1));
  // and the flags' 32-bit copy, which the SIMD march reads (synthetic's pre-integrated march
  // runs in lanes)
  std::fill(p.skip.emptyWords.begin(), p.skip.emptyWords.end(), 1);
  Image bad = renderWith(p, 0);
  EXPECT_NE(std::memcmp(good.pixels.data(), bad.pixels.data(), good.pixels.size() * 4), 0);
}

}  // namespace
}  // namespace vs::test
