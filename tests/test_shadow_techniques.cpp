// The shadow techniques against closed forms, against each other where they must agree, and
// their caches.
#include <random>

#include "base/error.h"
#include "frame/shadow_technique.h"
#include "test_util.h"

namespace vs::test {
namespace {

// A prepared scene around an in-memory grid, with a directional light towards `toLight`.
PreparedScene prepare(const RawGrid& grid, std::vector<TransferKey> keys, glm::dvec3 toLight,
                      int tableSize = 256) {
  Scene s;
  s.transfer.keys = std::move(keys);
  s.transfer.tableSize = tableSize;
  s.light.direction = glm::normalize(toLight);
  s.volume.window = glm::dvec2(0, 1);
  s.render.emptySpaceSkipping = false;
  return prepareScene(s, grid);
}

LightSpace lightSpaceOf(const RaycastSetup& s, bool forMaps = true) {
  return makeLightSpace(s.light, s.boxMinWorld, s.boxMaxWorld, forMaps);
}

// A homogeneous ball of radius R (voxels) centred in an N^3 volume: intensity 1 inside, 0
// outside, a linear ramp of width 4 voxels across the surface whose 0.5 level is the sphere.
// The trilinear 0.5-isosurface lies within 1/(4R) voxel of the sphere.
RawGrid ball(int n, double radius) {
  return makeGrid({n, n, n}, [&](int x, int y, int z) {
    glm::dvec3 p = glm::dvec3(x, y, z) + 0.5 - 0.5 * n;
    return float(std::clamp(0.5 - (glm::length(p) - radius) / 4.0, 0.0, 1.0));
  });
}

// Alpha a0 above intensity 0.5, 0 below; the table's ramp between is 1/4096 wide.
std::vector<TransferKey> stepAlpha(double a0) {
  return {{0.0, {1, 1, 1, 0}}, {0.4999, {1, 1, 1, 0}}, {0.5, {1, 1, 1, a0}}, {1.0, {1, 1, 1, a0}}};
}

constexpr int kBallN = 160;
constexpr double kBallR = 70.0, kBallAlpha = 0.001;

TEST(ShadowRays, ExactTransmittanceThroughAHomogeneousBallIsTheChordLaw) {
  PreparedScene p = prepare(ball(kBallN, kBallR), stepAlpha(kBallAlpha), {0, 0, 1}, 4096);
  RaycastSetup s = makeRaycastSetup(p);
  LightSpace ls = lightSpaceOf(s, false);
  ExactSetup e;
  e.referenceStepWorld = 1.0;
  e.kinks = findTransferKinks(s.transfer);
  const double sigma = -std::log1p(-kBallAlpha);  // per world unit (spacing 1)
  // Chords well inside the rim: near grazing, the chord's sensitivity to the model surface's
  // 1/(4R) offset (dchord/dR = 2R / sqrt(R^2 - b^2)) exceeds the tolerance.
  for (double b : {0.0, 20.0, 40.0}) {
    vec3 pWorld(Real(b), Real(0.3), Real(-75));
    double chord = 2 * std::sqrt(kBallR * kBallR - b * b);
    Estimate T = exactShadowTransmittance(s, ls, e, glm::dvec3(pWorld), 1e-7);
    EXPECT_NEAR(T.value, std::exp(-sigma * chord), 1e-5) << "offset " << b;
    EXPECT_LE(T.error, 1e-7) << "offset " << b;
  }
  // Beside the ball the light path is empty.
  EXPECT_NEAR(exactShadowTransmittance(s, ls, e, glm::dvec3(75, 0, -75), 1e-7).value, 1.0, 1e-12);
}

TEST(ShadowRays, DiscreteTransmittanceConvergesToExactAtFirstOrder) {
  PreparedScene p = prepare(ball(kBallN, kBallR), stepAlpha(0.02), {0, 0, 1}, 4096);
  RaycastSetup s = makeRaycastSetup(p);
  LightSpace ls = lightSpaceOf(s, false);
  ExactSetup e;
  e.kinks = findTransferKinks(s.transfer);
  std::vector<vec3> points;
  for (int k = 0; k < 40; ++k) points.emplace_back(Real(1.37 * k), Real(0.61 * k - 9), Real(-76));
  auto rmsError = [&](Real h, bool correct) {
    FeelerSetup f;
    f.stepWorld = f.offsetWorld = h;
    f.stepRatio = correct ? h : Real(1);  // reference step = 1 world unit
    double sum = 0;
    for (vec3 q : points) {
      double d = shadowRayTransmittance(s, ls, f, q) -
                 exactShadowTransmittance(s, ls, e, glm::dvec3(q), 1e-7).value;
      sum += d * d;
    }
    return std::sqrt(sum / double(points.size()));
  };
  // The integrand jumps at the ball's surface, so a sample sum converges at first order.
  double e1 = rmsError(1.0, true), e8 = rmsError(0.125, true);
  EXPECT_LT(e8, e1 / 4) << e1 << " " << e8;
  EXPECT_GT(e8, e1 / 24) << "faster than first order: the test would not see a slower bug";
  EXPECT_LT(e8, 2e-3);
  // Without opacity correction the sum does not converge: the test can fail.
  EXPECT_GT(rmsError(0.125, false), 10 * e8);
}

// A ball of alpha 0.2 per world unit, radius 20 (world = voxels), lit along +z; feelers of step
// 0.5 from inside it, so each sample's opacity-corrected alpha is 1 - 0.8^0.5.
struct CutoffFixture {
  static constexpr double kAlpha = 0.2, kStep = 0.5;
  PreparedScene p = prepare(ball(48, 20), stepAlpha(kAlpha), {0, 0, 1}, 4096);
  RaycastSetup s = makeRaycastSetup(p);
  LightSpace ls = lightSpaceOf(s, false);
  FeelerSetup feeler(double cutoff) const {
    FeelerSetup f;
    f.stepWorld = f.offsetWorld = Real(kStep);
    f.stepRatio = Real(kStep);  // reference step = 1 world unit
    f.stopDepthLog2 = feelerStopDepthLog2(cutoff);
    return f;
  }
};

TEST(ShadowRays, ACutoffStopsTheFeelerAtTheFirstSampleAtOrBelowIt) {
  CutoffFixture fx;
  const vec3 centre(Real(0.3), Real(0.2), Real(0));
  // Each sample keeps 0.8^0.5 of the light: the first at or below c is sample
  // k = ceil(ln c / (0.5 ln 0.8)); 16 world units of ball lie beyond the centre, 32 samples.
  for (double c : {0.04, 0.2, 0.5}) {
    const double k = std::ceil(std::log(c) / (CutoffFixture::kStep * std::log(0.8)));
    ASSERT_LT(k, 32) << c;
    const double expected = std::pow(0.8, CutoffFixture::kStep * k);
    EXPECT_NEAR(shadowRayTransmittance(fx.s, fx.ls, fx.feeler(c), centre), expected,
                1e-5 * expected)
        << "cutoff " << c;
  }
  // Without a cutoff the feeler crosses the whole ball: far darker (the test can fail).
  EXPECT_LT(shadowRayTransmittance(fx.s, fx.ls, fx.feeler(0), centre), 0.02);
}

TEST(ShadowRays, ACutoffChangesOnlyShadowsAtOrBelowItAndByAtMostIt) {
  CutoffFixture fx;
  constexpr double kCutoff = 0.05;
  constexpr double kExp2Slack = 1e-5;  // exp2's relative error is 2 ulp: far below this
  const FeelerSetup whole = fx.feeler(0), cut = fx.feeler(kCutoff);
  int changed = 0, kept = 0;
  for (int i = -22; i <= 22; i += 2)
    for (int k = -22; k <= 22; k += 1) {
      const vec3 q(Real(i) + Real(0.25), Real(0.5), Real(k) + Real(0.125));
      const Real sWhole = shadowRayTransmittance(fx.s, fx.ls, whole, q);
      const Real sCut = shadowRayTransmittance(fx.s, fx.ls, cut, q);
      if (sWhole > kCutoff * (1 + kExp2Slack)) {
        EXPECT_EQ(sCut, sWhole) << i << " " << k;  // never stopped: every bit the same
        ++kept;
      } else {
        EXPECT_GE(sCut, sWhole) << i << " " << k;
        EXPECT_LE(sCut, kCutoff * (1 + kExp2Slack)) << i << " " << k;
        changed += sCut != sWhole;
      }
    }
  EXPECT_GT(changed, 100);  // both cases are exercised
  EXPECT_GT(kept, 100);
}

// An opaque box x, y in [-10, 10], z in [0, 10] (world) in a 64^3 volume, anti-aliased so
// that its 0.5 level is the geometric surface.
RawGrid opaqueBox() {
  return makeGrid({64, 64, 64}, [](int x, int y, int z) {
    glm::dvec3 p = glm::dvec3(x, y, z) + 0.5 - 32.0;
    glm::dvec3 q = glm::abs(p - glm::dvec3(0, 0, 5)) - glm::dvec3(10, 10, 5);
    double sd = glm::length(glm::max(q, 0.0)) + std::min(std::max(q.x, std::max(q.y, q.z)), 0.0);
    return float(std::clamp(0.5 - sd, 0.0, 1.0));
  });
}

TEST(ShadowRays, ExactOpaqueShadowEdgeIsWhereTheGeometrySays) {
  PreparedScene p = prepare(opaqueBox(), {{0.0, {1, 1, 1, 0}}, {1.0, {1, 1, 1, 1}}}, {0.5, 0, 1});
  RaycastSetup s = makeRaycastSetup(p);
  LightSpace ls = lightSpaceOf(s, false);
  ExactSetup e;
  e.tau = 0.5;
  FeelerSetup f;
  f.tau = 0.5;
  f.stepWorld = f.offsetWorld = 0.25;
  // On the receiver line z = -20, y = 0 the box's shadow spans x in [-25, 0].
  std::vector<double> exactEdges, discreteEdges;
  double prevExact = -1, prevDiscrete = -1;
  for (double x = -31; x <= 10; x += 0.05) {
    vec3 q(Real(x), 0, -20);
    double ve = exactShadowOpaque(s, ls, e, q), vd = shadowRayOpaque(s, ls, f, q);
    if (prevExact >= 0 && ve != prevExact) exactEdges.push_back(x - 0.025);
    if (prevDiscrete >= 0 && vd != prevDiscrete) discreteEdges.push_back(x - 0.025);
    prevExact = ve, prevDiscrete = vd;
  }
  ASSERT_EQ(exactEdges.size(), 2u);
  EXPECT_NEAR(exactEdges[0], -25.0, 0.5);
  EXPECT_NEAR(exactEdges[1], 0.0, 0.5);
  ASSERT_EQ(discreteEdges.size(), 2u);
  EXPECT_NEAR(discreteEdges[0], -25.0, 1.0);
  EXPECT_NEAR(discreteEdges[1], 0.0, 1.0);
}

// A smooth random semi-transparent field (sum of a few blobs), for agreement tests.
RawGrid blobs(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.2, 0.8), r(0.08, 0.25);
  std::vector<glm::dvec4> b;
  for (int i = 0; i < 6; ++i) b.emplace_back(u(rng), u(rng), u(rng), r(rng));
  return makeGrid({n, n, n}, [&](int x, int y, int z) {
    glm::dvec3 p = (glm::dvec3(x, y, z) + 0.5) / double(n);
    double v = 0;
    for (auto& c : b) v += std::exp(-glm::dot(p - glm::dvec3(c), p - glm::dvec3(c)) / (c.w * c.w));
    return float(std::min(v, 1.0));
  });
}

std::vector<TransferKey> rampAlpha() { return {{0.0, {1, 1, 1, 0}}, {1.0, {1, 1, 1, 0.3}}}; }

struct MapFixture {
  PreparedScene prepared;
  RaycastSetup setup;
  LightSpace ls;
  FeelerSetup feeler;
  ivec3 res{48, 48, 1};
  MapFixture(glm::dvec3 toLight, double tau)
      : prepared(prepare(blobs(32, 5), rampAlpha(), toLight)), setup(makeRaycastSetup(prepared)) {
    ls = lightSpaceOf(setup);
    feeler.tau = Real(tau);
    feeler.stepWorld = feeler.offsetWorld = Real(0.5);
    feeler.stepRatio = Real(0.5);
  }
  // Sample positions of the map's texel rays: (point, texel) pairs.
  template <class Fn>
  void forTexelSamples(Fn&& fn) const {
    for (int j = 1; j < res.y; j += 5)
      for (int i = 2; i < res.x; i += 5) {
        vec3 o, d;
        ls.texelRay(i, j, res, o, d);
        Real tNear, tFar;
        if (!intersectBox(o, d, setup.boxMinWorld, setup.boxMaxWorld, tNear, tFar)) continue;
        int n = int(std::ceil((tFar - tNear) / feeler.stepWorld - kSampleCountEpsilon));
        for (int m = 0; m < n; m += 3) fn(o + (tNear + Real(m) * feeler.stepWorld) * d, i, j);
      }
  }
};

TEST(DeepShadowMap, WithZeroErrorAndEnoughLayersItEqualsShadowRays) {
  for (glm::dvec3 toLight : {glm::dvec3(0.2, 0.9, 0.4), glm::dvec3(-1, 0.1, 0)}) {
    MapFixture fx(toLight, 0.0);
    DeepShadowParams dp;
    dp.epsilon = 0;
    dp.layers = 4096;
    dp.maxSegmentSamples = 1 << 20;
    DeepShadowMap map = buildDeepShadowMap(fx.setup, fx.ls, fx.feeler, dp, fx.res);
    int compared = 0;
    fx.forTexelSamples([&](vec3 q, int, int) {
      Real dsm = deepShadowLookup(map, fx.ls, 0, q);
      Real rays = shadowRayTransmittance(fx.setup, fx.ls, fx.feeler, q);
      EXPECT_NEAR(dsm, rays, 1e-6);
      ++compared;
    });
    EXPECT_GT(compared, 500);
  }
}

TEST(DeepShadowMap, ErrorGrowsAsLayersRunOut) {
  MapFixture fx({0.2, 0.9, 0.4}, 0.0);
  std::vector<double> errors;
  for (int layers : {64, 8, 4, 2}) {
    DeepShadowParams dp;
    dp.epsilon = 0.002;
    dp.layers = layers;
    DeepShadowMap map = buildDeepShadowMap(fx.setup, fx.ls, fx.feeler, dp, fx.res);
    double sum = 0;
    int n = 0;
    fx.forTexelSamples([&](vec3 q, int, int) {
      sum += std::abs(deepShadowLookup(map, fx.ls, 0, q) -
                      shadowRayTransmittance(fx.setup, fx.ls, fx.feeler, q));
      ++n;
    });
    errors.push_back(sum / n);
  }
  // With room for every vertex the error is the chord tolerance; it then grows as layers go.
  EXPECT_LT(errors[0], 0.002 + 1e-5);
  for (size_t k = 1; k < errors.size(); ++k) EXPECT_GT(errors[k], errors[k - 1]) << k;
  EXPECT_GT(errors.back(), 10 * errors.front());
}

TEST(DeepShadowMap, ChordNeverLeavesTheErrorBandInsideASegment) {
  // Property test: random alpha functions along z (light along +z), every sample between two
  // consecutive vertices lies within epsilon of their chord, and no segment is too long.
  std::mt19937 rng(11);
  int checked = 0, segments = 0;
  for (int trial = 0; trial < 24; ++trial) {
    std::vector<float> slice(64);
    std::uniform_real_distribution<float> u(0, 1);
    for (auto& v : slice) v = u(rng) < 0.3f ? 0.0f : u(rng);
    RawGrid g = makeGrid({4, 4, 64}, [&](int, int, int z) { return slice[size_t(z)]; });
    PreparedScene p = prepare(g, rampAlpha(), {0, 0, 1});
    RaycastSetup s = makeRaycastSetup(p);
    LightSpace ls = lightSpaceOf(s);
    FeelerSetup f;
    f.tau = 0;
    f.stepWorld = Real(0.5 + 0.25 * (trial % 3));
    f.stepRatio = f.stepWorld;
    DeepShadowParams dp;
    dp.epsilon = Real(std::vector<double>{0.001, 0.01, 0.05}[size_t(trial % 3)]);
    dp.layers = 4096;
    dp.maxSegmentSamples = 5 + trial;
    const ivec3 res(9, 9, 1);
    std::vector<glm::vec2> v(size_t(dp.layers));
    int count = buildDeepShadowTexel(s, ls, f, dp, res, 4, 4, v.data());
    ASSERT_GE(count, 2);
    segments += count - 1;
    // An independent walk of the same texel ray: opacity in front of each sample.
    vec3 o, d;
    ls.texelRay(4, 4, res, o, d);
    Real tNear, tFar;
    ASSERT_TRUE(intersectBox(o, d, s.boxMinWorld, s.boxMaxWorld, tNear, tFar));
    int n = int(std::ceil((tFar - tNear) / f.stepWorld - kSampleCountEpsilon));
    double transmitted = 1;
    int seg = 1, inSegment = 0;
    for (int k = 0; k < n; ++k) {
      Real t = tNear + Real(k) * f.stepWorld;
      double alpha = 1 - transmitted;
      while (seg < count && t > Real(v[size_t(seg)].x) + Real(1e-4)) ++seg, inSegment = 0;
      if (seg < count && t >= Real(v[size_t(seg - 1)].x)) {
        double w = (t - v[size_t(seg - 1)].x) / (v[size_t(seg)].x - v[size_t(seg - 1)].x);
        double chord = v[size_t(seg - 1)].y + w * (v[size_t(seg)].y - v[size_t(seg - 1)].y);
        EXPECT_LE(std::abs(chord - alpha), dp.epsilon + 1e-5) << "trial " << trial << " k " << k;
        ++checked;
        EXPECT_LE(++inSegment, dp.maxSegmentSamples + 1);
      }
      Real a = sampleTransfer(s.transfer, sampleVolume(s.volume, s.texFromWorld(o + t * d))).a;
      transmitted *= 1 - double(correctOpacity(a, f.stepRatio));
    }
  }
  EXPECT_GT(checked, 24 * 40);
  EXPECT_GT(segments, 24 * 3);
}

TEST(ShadowMap, HardShadowMapEqualsOpaqueShadowRaysAtTexelCentres) {
  for (glm::dvec3 toLight : {glm::dvec3(0.2, 0.9, 0.4), glm::dvec3(0.7, -0.3, 0.6)}) {
    MapFixture fx(toLight, 0.45);
    ShadowMap map = buildShadowMap(fx.setup, fx.ls, fx.feeler, fx.res);
    int compared = 0, differ = 0, shadowed = 0;
    fx.forTexelSamples([&](vec3 q, int, int) {
      Real sm = shadowMapLookup(map, fx.ls, 1, Real(0.1), q);
      Real rays = shadowRayOpaque(fx.setup, fx.ls, fx.feeler, q);
      differ += sm != rays;
      shadowed += rays == 0;
      ++compared;
    });
    EXPECT_EQ(differ, 0) << "of " << compared;
    EXPECT_GT(shadowed, compared / 10);  // both outcomes occur
    EXPECT_LT(shadowed, compared * 9 / 10);
  }
}

TEST(ShadowMap, PercentageCloserFilteringAveragesNeighbouringTests) {
  MapFixture fx({0.2, 0.9, 0.4}, 0.45);
  ShadowMap map = buildShadowMap(fx.setup, fx.ls, fx.feeler, fx.res);
  int soft = 0;
  fx.forTexelSamples([&](vec3 q, int, int) {
    Real s3 = shadowMapLookup(map, fx.ls, 3, Real(0.1), q);
    EXPECT_GE(s3, 0);
    EXPECT_LE(s3, 1);
    EXPECT_NEAR(s3 * 9, std::round(s3 * 9), 1e-5);  // a count of 9 binary tests
    soft += s3 > 0 && s3 < 1;
  });
  EXPECT_GT(soft, 0);
}

TEST(ShadowVolume, CachedTechniquesEqualTheirUncachedTwinsAtCellCentres) {
  PreparedScene p = prepare(blobs(32, 9), rampAlpha(), {0.3, 0.8, 0.5});
  p.scene.technique.shadowVolumeResolution = ivec3(16, 16, 16);
  p.scene.technique.mapResolution = 64;
  // Every cell: a sparse build leaves out those no sample reads (test_sparse_shadow_volume.cpp).
  p.scene.render.leaveOut = false;
  RaycastSetup s = makeRaycastSetup(p);
  for (const char* name : {"rays-opaque-cached", "rays-cached", "deep-shadow-map-cached"}) {
    p.scene.technique.name = name;
    auto st = buildShadowState(p, s, ShadowMode::Discrete);
    ASSERT_EQ(st->volume.res, ivec3(16));
    VolumeTexture tex = st->volume.texture();
    int varied = 0;
    for (int z = 0; z < 16; ++z)
      for (int y = 0; y < 16; ++y)
        for (int x = 0; x < 16; ++x) {
          vec3 q = shadowCellWorld(s, ivec3(16), x, y, z);
          Real cached = shadowVolumeLookup(tex, s, q), direct = uncachedShadow(*st, s, q);
          EXPECT_NEAR(cached, direct, 1e-6) << name;
          varied += direct < Real(0.99);
        }
    EXPECT_GT(varied, 100) << name << ": the volume should hold shadow, or the test is vacuous";
  }
}

TEST(ShadowCacheTest, ReusedAcrossAnOrbitRebuiltWhenLightOrTransferChanges) {
  Scene scene = loadScene("builtin:synthetic", {{"render.width", "24"},
                                                {"render.height", "24"},
                                                {"technique.name", "shadow-map"},
                                                {"technique.resolution", "64"}});
  PreparedScene p = prepareScene(scene);
  ShadowCache cache;
  RenderOptions opt;
  opt.cache = &cache;
  RenderStats st;
  std::vector<bool> built;
  for (int f = 0; f < 3; ++f) {
    opt.azimuthOffsetDeg = 120.0 * f;
    renderFrame(p, opt, st);
    built.push_back(st.shadowBuilt);
  }
  EXPECT_EQ(built, (std::vector<bool>{true, false, false}));
  p.scene.light.direction = glm::normalize(glm::dvec3(0.1, 1, 0.2));
  renderFrame(p, opt, st);
  EXPECT_TRUE(st.shadowBuilt) << "light changed";
  renderFrame(p, opt, st);
  EXPECT_FALSE(st.shadowBuilt);
  p.scene.transfer.keys.back().rgba.a = 0.5;
  p.table.entries = p.scene.transfer.buildTable();
  renderFrame(p, opt, st);
  EXPECT_TRUE(st.shadowBuilt) << "transfer function changed";
  p.scene.technique.tau = 0.7;
  renderFrame(p, opt, st);
  EXPECT_TRUE(st.shadowBuilt) << "threshold changed";
  opt.recomputeShadows = true;
  renderFrame(p, opt, st);
  EXPECT_TRUE(st.shadowBuilt) << "recompute every frame";
}

// The table against the paper's taxonomy, written out here by hand (README, Shadow techniques):
// a row that drifts (a cached twin caching the wrong lookup, a map technique without its map)
// fails by name.
TEST(TechniqueTable, EachRowIsThePapersTechnique) {
  struct Expected {
    const char* name;
    MapData map;
    bool cached;
    ShadowLookup lookup;
    ExactForm exact;
  };
  const Expected expected[] = {
      {"none", MapData::None, false, ShadowLookup::One, ExactForm::None},
      {"rays-opaque", MapData::None, false, ShadowLookup::FeelerOpaque, ExactForm::Opaque},
      {"rays", MapData::None, false, ShadowLookup::FeelerTransmittance, ExactForm::Transmittance},
      {"rays-opaque-cached", MapData::None, true, ShadowLookup::FeelerOpaque, ExactForm::Opaque},
      {"rays-cached", MapData::None, true, ShadowLookup::FeelerTransmittance,
       ExactForm::Transmittance},
      {"shadow-map", MapData::ShadowMap, false, ShadowLookup::ShadowMap, ExactForm::Opaque},
      {"deep-shadow-map", MapData::DeepShadowMap, false, ShadowLookup::DeepShadowMap,
       ExactForm::Transmittance},
      {"deep-shadow-map-cached", MapData::DeepShadowMap, true, ShadowLookup::DeepShadowMap,
       ExactForm::Transmittance},
  };
  ASSERT_EQ(std::size(expected), knownTechniques().size());
  for (const Expected& e : expected) {
    const TechniqueInfo& row = techniqueInfo(parseTechniqueName(e.name));
    EXPECT_EQ(row.name, e.name);
    EXPECT_EQ(row.map, e.map) << e.name;
    EXPECT_EQ(row.cached, e.cached) << e.name;
    EXPECT_EQ(row.lookup, e.lookup) << e.name;
    EXPECT_EQ(row.exact, e.exact) << e.name;
    EXPECT_EQ(hasStepShadow(row.technique), e.exact == ExactForm::Opaque) << e.name;
  }
}

// The scene parser takes a technique's keys from its row and refuses every other technique
// key, naming it.
TEST(TechniqueTable, TheSceneAcceptsExactlyTheRowsKeys) {
  const std::vector<std::pair<std::string, std::string>> values = {
      {"tau", "0.5"},
      {"feeler_step", "1"},
      {"offset", "1"},
      {"bias", "1"},
      {"pcf", "3"},
      {"epsilon", "0.01"},
      {"layers", "4"},
      {"max_segment_samples", "16"},
      {"resolution", "64"},
      {"shadow_volume_resolution", "8,8,8"},
      {"compression", "avsm"},
      {"build", "sweep"}};
  for (const TechniqueInfo& row : kTechniques) {
    const std::string name(row.name);
    const std::string keys = " " + std::string(row.keys) + " ";
    for (const auto& [key, value] : values) {
      const bool takes = keys.find(" " + key + " ") != std::string::npos;
      EXPECT_EQ(techniqueTakes(name, key), takes) << name << " " << key;
      try {
        loadScene("builtin:synthetic", {{"technique.name", name}, {"technique." + key, value}});
        EXPECT_TRUE(takes) << name << " accepted " << key;
      } catch (const InputError& e) {
        EXPECT_FALSE(takes) << name << " refused " << key << ": " << e.what();
        EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
      }
    }
  }
}

TEST(ShadowTechniques, EveryTechniqueRendersBothModesWithinBounds) {
  for (const auto& name : knownTechniques()) {
    for (ShadowMode mode : {ShadowMode::Discrete, ShadowMode::ExactShadows, ShadowMode::Exact}) {
      // The exact modes integrate every shadow continuously: keep their images tiny.
      const std::string size = usesExactShadows(mode) ? "6" : "20";
      Scene scene =
          loadScene("builtin:synthetic",
                    {{"render.width", size}, {"render.height", size}, {"technique.name", name}});
      if (usesExactShadows(mode)) scene.render.exactError = 1e-3;
      if (name != "none" && name != "rays" && name != "rays-opaque")
        scene.technique.shadowVolumeResolution = ivec3(16);
      if (name.find("map") != std::string::npos) scene.technique.mapResolution = 64;
      PreparedScene p = prepareScene(scene);
      RenderOptions opt;
      opt.mode = mode;
      RenderStats st;
      Image img = renderFrame(p, opt, st);
      const int sc = img.channelIndex("shadow");
      for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
          EXPECT_GE(img.at(x, y, sc), 0.0f) << name;
          EXPECT_LE(img.at(x, y, sc), 1.0f) << name;
        }
    }
  }
}

}  // namespace
}  // namespace vs::test
