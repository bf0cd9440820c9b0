// The texture-sampling convention: texel centres, trilinear interpolation, clamp-to-edge, the
// transfer-function table, and the central-difference gradient.
#include <random>

#include "kernels/common.h"
#include "test_util.h"

namespace vs::test {
namespace {

struct TextureFixture {
  RawGrid grid;
  VolumeTexture tex;
  explicit TextureFixture(ivec3 dims, const std::function<float(int, int, int)>& f)
      : grid(makeGrid(dims, f)), tex(makeVolumeTexture(grid.values.data(), dims)) {}
};

float ramp(int x, int y, int z) { return 0.01f * float(x) + 0.02f * float(y) + 0.03f * float(z); }

TEST(SamplingConvention, TexelCentresReturnVoxelValuesExactly) {
  for (ivec3 dims : {ivec3(8, 16, 4), ivec3(7, 5, 3)}) {
    TextureFixture t(dims, [](int x, int y, int z) { return float(x * 100 + y * 10 + z); });
    const bool powerOfTwo = dims == ivec3(8, 16, 4);
    for (int z = 0; z < dims.z; ++z)
      for (int y = 0; y < dims.y; ++y)
        for (int x = 0; x < dims.x; ++x) {
          vec3 tc = (vec3(x, y, z) + Real(0.5)) / vec3(dims);
          Real v = sampleVolume(t.tex, tc);
          Real expected = Real(x * 100 + y * 10 + z);
          if (powerOfTwo)
            EXPECT_EQ(v, expected);  // (i + 0.5) / n * n is exact: the weights are exactly 0
          else
            EXPECT_NEAR(v, expected, 1e-4 * std::max(Real(1), expected));
        }
  }
}

TEST(SamplingConvention, LinearRampInterpolatesExactly) {
  const ivec3 dims(9, 7, 5);
  TextureFixture t(dims, ramp);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  for (int i = 0; i < 2000; ++i) {
    // Anywhere between the outermost texel centres (no clamping there).
    glm::dvec3 u(uni(rng) * (dims.x - 1), uni(rng) * (dims.y - 1), uni(rng) * (dims.z - 1));
    vec3 tc = vec3((u + 0.5) / glm::dvec3(dims));
    double expected = 0.01 * u.x + 0.02 * u.y + 0.03 * u.z;
    EXPECT_NEAR(sampleVolume(t.tex, tc), expected, 2e-6);
  }
}

TEST(SamplingConvention, OutsideTheTexelCentresTheEdgeRepeats) {
  TextureFixture t({4, 4, 4}, ramp);
  // Half a texel beyond the last centre and far outside: clamped to the edge texel.
  EXPECT_FLOAT_EQ(sampleVolume(t.tex, vec3(0.0)), ramp(0, 0, 0));
  EXPECT_FLOAT_EQ(sampleVolume(t.tex, vec3(1.0)), ramp(3, 3, 3));
  EXPECT_FLOAT_EQ(sampleVolume(t.tex, vec3(-3.0, 0.375, 2.0)), ramp(0, 1, 3));
}

TEST(SamplingConvention, AKeysValueHoldsAtItsIntensity) {
  // Entries at j / (N - 1): with 5 entries they sit at 0, 0.25, 0.5, 0.75 and 1, so keys there
  // come back exactly, and between entries the lookup is the linear interpolation.
  TransferFunction tf;
  tf.keys = {{0.0, {0, 0, 0, 0}}, {0.25, {1, 0.5, 0.25, 0.5}}, {1.0, {0, 1, 0, 1}}};
  tf.tableSize = 5;
  std::vector<glm::vec4> table = tf.buildTable();
  ASSERT_EQ(table.size(), 5u);
  EXPECT_EQ(table[0].a, 0.0f);
  EXPECT_EQ(table[1].a, 0.5f);
  EXPECT_EQ(table[4].a, 1.0f);
  TransferTexture tt{table.data(), 5};
  EXPECT_EQ(sampleTransfer(tt, 0.0).a, Real(0));  // alpha 0 at intensity 0 is exactly 0
  EXPECT_EQ(sampleTransfer(tt, 0.25).a, Real(0.5));
  EXPECT_EQ(sampleTransfer(tt, 0.25).r, Real(1));
  EXPECT_EQ(sampleTransfer(tt, 1.0).a, Real(1));
  EXPECT_EQ(sampleTransfer(tt, 1.0).g, Real(1));
  EXPECT_FLOAT_EQ(sampleTransfer(tt, 0.125).a, 0.25f);  // halfway between entries 0 and 1
  EXPECT_FLOAT_EQ(sampleTransfer(tt, 0.625).a, 0.75f);  // halfway along the second key segment
  // Clamp-to-edge outside [0, 1].
  EXPECT_EQ(sampleTransfer(tt, -0.5).a, Real(0));
  EXPECT_EQ(sampleTransfer(tt, 1.5).a, Real(1));
}

TEST(SamplingConvention, TheDefaultTableReturnsTheEndKeysAtTheEnds) {
  // The common ramp on the default 256 entries: intensity 0 has alpha exactly 0 (the old
  // entry-centre table gave it 0.5 / 256 of the ramp), intensity 1 the last key.
  TransferFunction tf;
  tf.keys = {{0.0, {0.2, 0.4, 0.6, 0.0}}, {1.0, {1, 1, 1, 0.9}}};
  std::vector<glm::vec4> table = tf.buildTable();
  TransferTexture tt{table.data(), int(table.size())};
  EXPECT_EQ(sampleTransfer(tt, 0.0).a, Real(0));
  EXPECT_EQ(sampleTransfer(tt, 0.0).r, Real(0.2f));
  EXPECT_EQ(sampleTransfer(tt, 1.0).a, Real(0.9f));
  // A key on the entry grid, j / 255, holds there too.
  tf.keys = {{0.0, {1, 1, 1, 0.0}}, {51.0 / 255.0, {1, 1, 1, 0.0}}, {1.0, {1, 1, 1, 1.0}}};
  table = tf.buildTable();
  tt = {table.data(), int(table.size())};
  EXPECT_EQ(sampleTransfer(tt, Real(51.0 / 255.0)).a, Real(0));
  EXPECT_GT(sampleTransfer(tt, Real(52.0 / 255.0)).a, Real(0));
}

TEST(SamplingConvention, KeysBetweenTableEntriesAreInterpolatedPiecewiseLinearly) {
  TransferFunction tf;
  tf.keys = {{0.2, {1, 0, 0, 0}}, {0.4, {0, 1, 0, 1}}, {0.8, {0, 0, 1, 0.5}}};
  EXPECT_DOUBLE_EQ(tf.evaluateKeys(0.0).r, 1.0);  // clamped below the first key
  EXPECT_DOUBLE_EQ(tf.evaluateKeys(0.3).a, 0.5);
  EXPECT_DOUBLE_EQ(tf.evaluateKeys(0.6).a, 0.75);
  EXPECT_DOUBLE_EQ(tf.evaluateKeys(0.9).b, 1.0);
}

TEST(SamplingConvention, GradientIsTheCentralDifferenceOfTheInterpolatedField) {
  const ivec3 dims(12, 10, 8);
  TextureFixture t(dims, [](int x, int y, int z) {
    return std::sin(0.5f * float(x)) * std::cos(0.3f * float(y)) + 0.1f * float(z * z);
  });
  const vec3 spacing(1.0, 2.0, 0.5);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> uni(0.1, 0.9);
  for (int i = 0; i < 500; ++i) {
    vec3 tc(uni(rng), uni(rng), uni(rng));
    vec3 g = gradientWorld(t.tex, tc, spacing);
    vec3 h = Real(1) / vec3(dims);
    for (int a = 0; a < 3; ++a) {
      vec3 e(0);
      e[a] = h[a];
      Real fd = (sampleVolume(t.tex, tc + e) - sampleVolume(t.tex, tc - e)) / (2 * spacing[a]);
      EXPECT_NEAR(g[a], fd, 2e-5) << "axis " << a;
    }
  }
  // On a linear ramp the gradient is exact, clamped border texels aside.
  TextureFixture r(dims, ramp);
  vec3 g = gradientWorld(r.tex, vec3(0.5), spacing);
  EXPECT_NEAR(g.x, 0.01 / 1.0, 1e-6);
  EXPECT_NEAR(g.y, 0.02 / 2.0, 1e-6);
  EXPECT_NEAR(g.z, 0.03 / 0.5, 1e-6);
}

TEST(SamplingConvention, OpacityCorrectionMatchesThePowerLaw) {
  for (Real a : {Real(0), Real(0.01), Real(0.5), Real(0.999), Real(1)})
    for (Real r : {Real(0.25), Real(0.5), Real(1), Real(2)})
      EXPECT_NEAR(correctOpacity(a, r), 1 - std::pow(1 - double(a), double(r)), 2e-7);
}

}  // namespace
}  // namespace vs::test
