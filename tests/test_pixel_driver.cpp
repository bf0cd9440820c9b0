// The one per-pixel driver (reference/frame/pixel_driver.h): rendering, the parity re-march and the
// trace run it, so an observer must see exactly the march the renderer composited, and a group
// of pixels marched side by side must equal each pixel driven alone.
#include <cstring>

#include "frame/pixel_driver.h"
#include "scene/camera.h"
#include "test_util.h"

namespace vs::test {
namespace {

// `mixed`: meshes (a hit ends the march, a mesh seen through empty space is the first sample)
// and a deep shadow map (the layers of the first shaded sample).
constexpr int kSize = 24;

PreparedScene mixedScene() {
  return prepareScene(loadScene("builtin:mixed", {{"render.width", std::to_string(kSize)},
                                                  {"render.height", std::to_string(kSize)},
                                                  {"technique.resolution", "64"}}));
}

// Every sample the march shows, and the begin/end state.
struct Recorder : NoMarchObserver {
  std::vector<MarchSample> samples;
  int begins = 0, ends = 0, endIndex = -1;
  void begin(const RayMarch&) { ++begins; }
  void sample(const MarchSample& m) { samples.push_back(m); }
  void end(const RayMarch& r) {
    ++ends;
    endIndex = r.i;
  }
};

TEST(PixelDriver, AnObservedPixelIsTheRenderedPixelBitwise) {
  PreparedScene p = mixedScene();
  RenderOptions opt;
  opt.threads = 1;
  RenderStats st;
  ShadowCache cache;
  opt.cache = &cache;
  const Image img = renderFrame(p, opt, st);
  const std::shared_ptr<const ShadowState> shadow = cache.state();
  ASSERT_TRUE(shadow);  // the data the frame rendered with, as the parity oracle reads it
  const RaycastSetup s = makeRaycastSetup(p);
  const Camera camera = makeCamera(p.scene.camera, p.volume.extentWorld(), kSize, kSize);
  size_t shaded = 0, meshPixels = 0;
  withShadowFunction(*shadow, s, [&](auto shadowFn) {
    for (int y = 0; y < kSize; ++y)
      for (int x = 0; x < kSize; ++x) {
        vec3 o, d;
        camera.generateRay(x, y, o, d);
        RayCounters c;
        Recorder rec;
        const PixelResult r = drivePixel(s, p.meshes.get(), o, d, c, shadowFn, rec);
        const float got[] = {float(r.rgba.r), float(r.rgba.g),  float(r.rgba.b), float(r.rgba.a),
                             float(r.depth),  float(r.samples), float(r.opacity)};
        for (int ch = 0; ch < 7; ++ch) {
          const float want = img.at(x, y, ch);
          ASSERT_EQ(std::memcmp(&got[ch], &want, sizeof(float)), 0)
              << img.channels[size_t(ch)] << " at " << x << "," << y;
        }
        EXPECT_EQ(float(r.meshTriangle), img.at(x, y, img.channelIndex("mesh_triangle")));
        meshPixels += r.meshTriangle >= 0;
        EXPECT_EQ(rec.begins, 1);
        EXPECT_EQ(rec.ends, 1);
        EXPECT_EQ(rec.endIndex, int(r.samples));
        EXPECT_EQ(rec.samples.size(), size_t(c.evaluated));
        // Each observed sample's alpha is the one composited: the opacity recurrence
        // a' = a + (1 - a) alpha, replayed from the records, reaches the pixel's opacity.
        Real a = 0;
        for (const MarchSample& m : rec.samples) {
          if (m.shadow >= 0) {
            a += (Real(1) - a) * m.alpha;
            ++shaded;
          }
          ASSERT_EQ(a, m.dst.a) << "sample " << m.i << " at " << x << "," << y;
        }
        EXPECT_EQ(a, r.opacity);
        // The first shaded sample carries the pixel's first-sample channels.
        for (const MarchSample& m : rec.samples)
          if (m.shadow >= 0) {
            EXPECT_EQ(float(m.shadow), img.at(x, y, img.channelIndex("shadow")));
            EXPECT_EQ(float(m.layers), img.at(x, y, img.channelIndex("layers")));
            EXPECT_EQ(float(m.t), img.at(x, y, img.channelIndex("depth")));
            break;
          }
      }
  });
  EXPECT_GT(shaded, 0u);      // not vacuous: the volume was shaded
  EXPECT_GT(meshPixels, 0u);  // and meshes ended rays
}

TEST(PixelDriver, PixelsMarchedSideBySideEqualPixelsDrivenAlone) {
  PreparedScene p = mixedScene();
  const RaycastSetup s = makeRaycastSetup(p);
  auto shadow = buildShadowState(p, s, ShadowMode::Discrete);
  const Camera camera = makeCamera(p.scene.camera, p.volume.extentWorld(), kSize, kSize);
  withShadowFunction(*shadow, s, [&](auto shadowFn) {
    RayCounters grouped, alone;
    for (int first = 0; first < kSize * kSize; first += 4) {
      vec3 o[4], d[4];
      for (int k = 0; k < 4; ++k)
        camera.generateRay((first + k) % kSize, (first + k) / kSize, o[k], d[k]);
      PixelResult g[4];
      drivePixels<4>(s, p.meshes.get(), o, d, g, grouped, shadowFn);
      for (int k = 0; k < 4; ++k) {
        PixelResult a = drivePixel(s, p.meshes.get(), o[k], d[k], alone, shadowFn);
        ASSERT_EQ(std::memcmp(&a, &g[k], sizeof(PixelResult)), 0) << first + k;
      }
    }
    EXPECT_EQ(grouped.evaluated, alone.evaluated);
    EXPECT_EQ(grouped.skipped, alone.skipped);
    EXPECT_EQ(grouped.shaded, alone.shaded);
    EXPECT_EQ(grouped.meshHits, alone.meshHits);
    EXPECT_GT(grouped.meshHits, 0u);
  });
}

TEST(PixelDriver, AnObserverThatIsDoneEndsTheMarch) {
  // The parity re-march stops at the first query it needs; the stop must really end the march
  // (the full march of the same pixel evaluates more samples).
  PreparedScene p = mixedScene();
  const RaycastSetup s = makeRaycastSetup(p);
  auto noShadow = [](vec3, int*) { return Real(1); };
  const Camera camera = makeCamera(p.scene.camera, p.volume.extentWorld(), kSize, kSize);
  struct StopAfterOne : Recorder {
    bool done() const { return !samples.empty(); }
  };
  int stopped = 0;
  for (int x = 0; x < kSize; ++x) {
    vec3 o, d;
    camera.generateRay(x, kSize / 2, o, d);
    RayCounters cFull, cStop;
    Recorder full;
    StopAfterOne stop;
    drivePixel(s, p.meshes.get(), o, d, cFull, noShadow, full);
    drivePixel(s, p.meshes.get(), o, d, cStop, noShadow, stop);
    EXPECT_EQ(stop.samples.size(), std::min<size_t>(full.samples.size(), 1));
    stopped += full.samples.size() > 1;
  }
  EXPECT_GT(stopped, 0);
}

}  // namespace
}  // namespace vs::test
