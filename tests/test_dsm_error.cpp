// The deep shadow map's own error (dsm-error): the compressions against the sampled function
// they stand for, the optimal floor against brute force and the greedy build, opacity slices
// against a homogeneous slab's closed form, and the command's refusals.
#include <tbb/global_control.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "analysis/dsm_error.h"
#include "analysis/polyline_error.h"
#include "frame/memory_budget.h"
#include "frame/shadow_technique.h"
#include "techniques/deep_shadow_compression.h"
#include "test_util.h"

namespace vs::test {
namespace {

// Float storage of a vertex's alpha: a polyline through the samples is off by at most half an
// ulp of alpha in [0, 1].
constexpr double kFloatStorage = 1e-7;
// The floor is found in double; the renderer reads a polyline in float, a few ulps of alpha off.
constexpr double kFloatEvaluation = 1e-6;
// The dynamic programme and the brute force differ only in double rounding.
constexpr double kDoubleRounding = 1e-12;

// A texel function of n samples at t = k / 2 (exact in float), alpha rising by random steps
// from 0, the first hit at sample `firstHit` with alpha 0 before it.
TexelSamples randomFunction(std::mt19937& rng, int n, int firstHit = 0) {
  std::uniform_real_distribution<double> step(0.0, 0.2);
  TexelSamples s;
  s.firstHit = firstHit;
  double alpha = 0;
  for (int k = 0; k < n; ++k) {
    s.t.push_back(Real(0.5 * k));
    s.alpha.push_back(Real(alpha));
    if (k >= firstHit) alpha += (1 - alpha) * step(rng);
  }
  return s;
}

std::vector<double> alphas(const TexelSamples& s) { return {s.alpha.begin(), s.alpha.end()}; }

double sampledLinf(const std::vector<glm::vec2>& v, int count, const TexelSamples& s) {
  return polylineError(v.data(), count, s.t, alphas(s), 1.0).linf;
}

double greedyLinf(const TexelSamples& s, int layers, double epsilon) {
  DeepShadowParams p;
  p.layers = layers;
  p.epsilon = Real(epsilon);
  std::vector<glm::vec2> v(static_cast<size_t>(layers));
  int count = compressGreedy(s, p, v.data());
  return sampledLinf(v, count, s);
}

// A ball of intensity 1 (ramp 4 voxels wide across its surface) in an n^3 volume, alpha 0 up
// to intensity 0.55 (so the first hit at tau 0.5 has nothing in front of it) and rising above.
struct BallBuild {
  double epsilon = 0.01;
  int layers = 8;
  std::string compression = "greedy";
};
PreparedScene ballScene(int n, const BallBuild& b = {}) {
  Scene s;
  s.transfer.keys = {
      {0.0, {1, 1, 1, 0}}, {0.55, {1, 1, 1, 0}}, {0.8, {1, 1, 1, 0.05}}, {1.0, {1, 1, 1, 0.2}}};
  s.light.direction = glm::normalize(glm::dvec3(0.3, 0.5, 0.8));
  s.volume.window = glm::dvec2(0, 1);
  s.technique.name = "deep-shadow-map";
  s.technique.mapResolution = 8;
  s.technique.feelerStepVoxels = 1.0;
  s.technique.epsilon = b.epsilon;
  s.technique.layers = b.layers;
  s.technique.compression = b.compression;
  const double r = 0.35 * n;
  return prepareScene(s, makeGrid({n, n, n}, [&](int x, int y, int z) {
                        glm::dvec3 p = glm::dvec3(x, y, z) + 0.5 - 0.5 * n;
                        return float(std::clamp(0.5 - (glm::length(p) - r) / 4.0, 0.0, 1.0));
                      }));
}

DsmErrorOptions quickOptions(int kMax = 4) {
  DsmErrorOptions o;
  o.kMax = kMax;
  o.floorStride = 3;
  return o;
}

const DsmMethodRow& rowOf(const DsmErrorReport& r, const std::string& method, int k) {
  for (const auto& row : r.rows)
    if (row.method == method && row.k == k) return row;
  throw std::runtime_error("no row " + method + " " + std::to_string(k));
}

TEST(DsmError, EpsilonZeroWithEnoughLayersHasNoErrorAgainstTheSampledFunction) {
  DsmErrorReport exact = analyseDeepShadowError(ballScene(16, {0.0, 4096}), quickOptions());
  ASSERT_GT(exact.texelsMeasured, 10);
  EXPECT_EQ(exact.layerCutTexels, 0);
  EXPECT_LE(exact.own.linfMax, kFloatStorage);
  // The same measure sees a build that does compress.
  DsmErrorReport coarse = analyseDeepShadowError(ballScene(16, {0.05, 2}), quickOptions());
  EXPECT_GT(coarse.own.linfMax, 100 * kFloatStorage);
}

TEST(DsmError, TheReportIsBitwiseTheSameWhateverTheThreadCount) {
  auto run = [](size_t threads) {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, threads);
    return analyseDeepShadowError(ballScene(16), quickOptions());
  };
  DsmErrorReport one = run(1), many = run(4);
  EXPECT_TRUE(imagesIdentical(many.maps, one.maps, "dsm_error_threads"));
  ASSERT_EQ(one.rows.size(), many.rows.size());
  for (size_t k = 0; k < one.rows.size(); ++k) {
    EXPECT_EQ(one.rows[k].linfMean, many.rows[k].linfMean) << one.rows[k].method;
    EXPECT_EQ(one.rows[k].l1ExactMean, many.rows[k].l1ExactMean) << one.rows[k].method;
  }
}

TEST(DsmFloor, DynamicProgrammeMatchesBruteForceOnTinyInputs) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 40; ++trial) {
    const int n = 1 + trial % 12;
    TexelSamples s = randomFunction(rng, n, trial % 3);
    std::vector<double> dp = optimalLinfFloor(s, 5), brute = bruteForceLinfFloor(s, 5);
    for (int k = 1; k <= 5; ++k)
      EXPECT_NEAR(dp[size_t(k - 1)], brute[size_t(k - 1)], kDoubleRounding)
          << "trial " << trial << " K " << k;
  }
}

TEST(DsmFloor, IsNeverAboveTheGreedyBuildAtTheSameK) {
  std::mt19937 rng(11);
  int greedyAboveFloor = 0;  // the floor is no copy of the greedy build: it is often lower
  for (int trial = 0; trial < 12; ++trial) {
    TexelSamples s = randomFunction(rng, 30 + trial, trial % 5);
    std::vector<double> floor = optimalLinfFloor(s, 8);
    for (int k = 1; k <= 8; ++k) {
      greedyAboveFloor += greedyLinf(s, k, 0.01) > floor[size_t(k - 1)] + 1e-3;
      for (double eps : {0.0, 0.01, 0.1})
        EXPECT_LE(floor[size_t(k - 1)], greedyLinf(s, k, eps) + kFloatEvaluation)
            << "trial " << trial << " K " << k;
      if (k > 1) {
        EXPECT_LE(floor[size_t(k - 1)], floor[size_t(k - 2)]);
      }
    }
  }
  EXPECT_GT(greedyAboveFloor, 12);
  // On a scene's texels, through the command's report.
  DsmErrorReport r = analyseDeepShadowError(ballScene(16), quickOptions(8));
  ASSERT_GT(rowOf(r, "optimal", 1).texels, 0);
  for (int k = 1; k <= 8; ++k)
    EXPECT_LE(rowOf(r, "optimal", k).linfMax,
              rowOf(r, "greedy", k).floorTexelsLinfMax + kFloatEvaluation);
}

TEST(DsmCompression, AvsmAndGreedyEqualTheUncompressedFunctionWhenKCoversTheSamples) {
  std::mt19937 rng(3);
  TexelSamples s = randomFunction(rng, 25);
  const int n = s.size();
  const size_t un = static_cast<size_t>(n);
  std::vector<glm::vec2> full(un), avsm(un), greedy(un);
  ASSERT_EQ(compressUncompressed(s, full.data()), n);
  ASSERT_EQ(compressAvsm(s, n, avsm.data()), n);
  DeepShadowParams p;
  p.layers = n;
  p.epsilon = 0;
  ASSERT_EQ(compressGreedy(s, p, greedy.data()), n);
  EXPECT_EQ(avsm, full);
  EXPECT_EQ(greedy, full);
  EXPECT_EQ(sampledLinf(full, n, s), sampledLinf(avsm, n, s));
  EXPECT_LE(sampledLinf(full, n, s), kFloatStorage);
  // One node fewer and both must drop a sample.
  EXPECT_GT(sampledLinf(avsm, compressAvsm(s, n - 2, avsm.data()), s), 100 * kFloatStorage);
  p.layers = n - 2;
  EXPECT_GT(sampledLinf(greedy, compressGreedy(s, p, greedy.data()), s), 100 * kFloatStorage);
}

TEST(DsmCompression, TheRenderersMapHoldsTheAnalysedPolylineForEveryCompression) {
  for (const char* c : {"greedy", "avsm", "opacity-slices", "uncompressed"}) {
    PreparedScene p = ballScene(12, {0.01, 3, c});
    RaycastSetup s = makeRaycastSetup(p);
    auto st = buildShadowState(p, s, ShadowMode::Discrete);
    const DeepShadowMap& map = st->deepMap;
    CompressionSetup cs =
        compressionSetup(s, st->lightSpace, st->feeler, st->deep, map.res, nullptr);
    ASSERT_EQ(compressionCapacity(cs), map.layers) << c;
    TexelSamples samples;
    std::vector<glm::vec2> v(size_t(map.layers));
    for (int j = 0; j < map.res.y; ++j)
      for (int i = 0; i < map.res.x; ++i) {
        collectTexelSamples(s, st->lightSpace, st->feeler, map.res, i, j, kNoStop, samples);
        int count = compressTexel(samples, cs, v.data()).count;
        ASSERT_EQ(count, map.countAt(i, j)) << c << " texel " << i << "," << j;
        for (int k = 0; k < count; ++k) ASSERT_EQ(v[size_t(k)], map.texel(i, j)[k]) << c;
      }
  }
}

TEST(DsmCompression, TheMemoryCheckCountsEachCompressionsVertices) {
  Scene s;
  s.technique.name = "deep-shadow-map";
  s.technique.mapResolution = 100;
  s.technique.layers = 5;
  auto bytes = [&](const std::string& compression, const std::string& key) {
    s.technique.compression = compression;
    for (const MemoryItem& i : estimateRenderMemory(s, {64, 64, 64}, false))
      if (i.key == key) return i.bytes;
    return uint64_t(0);
  };
  // Per texel: the vertices, the uint16 count and the count's 32-bit word.
  const uint64_t texels = 100 * 100, vertex = 8, count = 2 + 4;
  EXPECT_EQ(bytes("avsm", "technique.layers"), texels * (5 * vertex + count));
  EXPECT_EQ(bytes("opacity-slices", "technique.layers"), texels * (10 * vertex + count));
  // The 64^3 box's diagonal, 110.9 voxels, at the feeler step 0.5: 222 steps, 223 samples.
  EXPECT_EQ(bytes("uncompressed", "technique.compression"), texels * (223 * vertex + count));
}

// A homogeneous cube lit straight down z: every texel ray crosses the same slab, and the
// sampled function is the closed form 1 - exp(-sigma t) at the samples.
PreparedScene slabScene() {
  Scene s;
  s.transfer.keys = {{0.0, {1, 1, 1, 0.06}}, {1.0, {1, 1, 1, 0.06}}};
  s.light.direction = glm::dvec3(0, 0, 1);
  s.volume.window = glm::dvec2(0, 1);
  s.technique.name = "deep-shadow-map";
  s.technique.mapResolution = 4;
  s.technique.feelerStepVoxels = 0.25;
  return prepareScene(s, makeGrid({64, 64, 32}, [](int, int, int) { return 1.0f; }));
}

TEST(DsmCompression, OpacitySlicesConvergeAtSecondOrderOnAHomogeneousSlab) {
  DsmErrorOptions o = quickOptions(16);
  o.floorStride = 4096;  // the floor is not under test here
  DsmErrorReport r = analyseDeepShadowError(slabScene(), o);
  ASSERT_EQ(r.texelsMeasured, 4);
  // The sampled function is the closed form (to the exact reference's error).
  EXPECT_LE(rowOf(r, "uncompressed", r.samplesMax).linfExactMax, 1e-5);
  // Linear interpolation between slices: error ~ (slice spacing)^2, a quarter per doubling.
  for (int k : {2, 4, 8}) {
    double e = rowOf(r, "opacity-slices", k).linfMax,
           e2 = rowOf(r, "opacity-slices", 2 * k).linfMax;
    EXPECT_GT(e, 0) << k;
    EXPECT_LT(e2 / e, 0.35) << k;
    EXPECT_GT(e2 / e, 0.15) << k;
  }
}

// The command's refusals leave an existing folder as it was and create none.
class DsmErrorCommand : public ::testing::Test {
 protected:
  // One folder a test: ctest may run them at once.
  std::string dir = outputDir(std::string("dsm_error_cli_") +
                              ::testing::UnitTest::GetInstance()->current_test_info()->name());
  std::string stale = dir + "/summary.json";
  void SetUp() override { std::ofstream(stale) << "stale"; }
  void expectUntouched() {
    std::ifstream in(stale);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_EQ(text, "stale");
    size_t files = 0;
    for (auto& e : std::filesystem::directory_iterator(dir)) files += e.is_regular_file();
    EXPECT_EQ(files, 1u);
  }
};

const char* kTinyScene = "builtin:balls --set technique.resolution=4 --no-plots";

TEST(DsmErrorCommandOutputs, AGridWritesEveryOutputAndItsSummary) {
  const std::string dir = outputDir("dsm_error_outputs") + "/run";
  std::filesystem::remove_all(dir);
  CliRun r = runCli(
      "dsm-error builtin:cloud --set technique.resolution=4 --k-max 2 "
      "--vary technique.epsilon=0,0.1 --out " +
      dir + " --json");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  for (const char* f : {"summary.json", "summary.csv", "histogram.csv", "error_vs_k.png",
                        "histogram.png", "error_vs_setting.png", "s000_maps.exr",
                        "s001_linf_sampled.png", "s001_linf_exact.png", "s001_vertices.png"})
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + f)) << f;
  nlohmann::json j = nlohmann::json::parse(r.output);
  ASSERT_EQ(j["settings"].size(), 2u);
  EXPECT_EQ(j["settings"][1]["vary"]["technique.epsilon"], "0.1");
  // greedy, avsm, opacity-slices and optimal at K = 1, 2, and uncompressed.
  EXPECT_EQ(j["settings"][0]["rows"].size(), 9u);
  Image maps = readImage(dir + "/s000_maps.exr");
  EXPECT_EQ(maps.width, 4);
  EXPECT_GE(maps.channelIndex("segment_cut"), 0);
}

TEST_F(DsmErrorCommand, AnUnknownVaryKeyIsBadInputNamingTheKey) {
  CliRun r = runCli(std::string("dsm-error ") + kTinyScene +
                    " --vary technique.nonsense=1,2 --out " + dir);
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_NE(r.output.find("--vary technique.nonsense"), std::string::npos) << r.output;
  expectUntouched();
}

TEST_F(DsmErrorCommand, AnEmptyGridIsBadInput) {
  for (const char* vary : {"technique.epsilon=", "technique.epsilon=0.1,,0.2"}) {
    CliRun r = runCli(std::string("dsm-error ") + kTinyScene + " --vary " + vary + " --out " + dir);
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_NE(r.output.find("empty grid"), std::string::npos) << r.output;
  }
  expectUntouched();
}

TEST_F(DsmErrorCommand, AnUnwritableFolderIsBadInputAndCreatesNothing) {
  // A folder below a regular file cannot exist (root ignores permission bits).
  const std::string blocked = stale + "/sub";
  CliRun r = runCli(std::string("dsm-error ") + kTinyScene + " --out " + blocked);
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_NE(r.output.find("--out"), std::string::npos) << r.output;
  expectUntouched();
}

TEST_F(DsmErrorCommand, AGpuRenderOfANonGreedyCompressionIsRefused) {
  CliRun r = runCli("render builtin:balls --backend gpu --set technique.compression=avsm -o " +
                    dir + "/gpu.png");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_NE(r.output.find("technique.compression"), std::string::npos) << r.output;
  expectUntouched();
}

}  // namespace
}  // namespace vs::test
