// The gradient from the shared 4x4x4 footprint (gradientWorld) gives the bits of the readable
// six-cell formula (gradientWorldReference, the GLSL twin's form) on random volumes, random
// points inside and outside the box (clamped borders) and cropped windows.
#include <bit>
#include <cstdint>
#include <vector>

#include "kernels/common.h"
#include "test_util.h"

namespace vs::test {
namespace {

constexpr int kVolumes = 40;           // random volumes (dims, window, values)
constexpr int kPointsPerVolume = 400;  // random points in each
// Points reach this far outside [0, 1]^3 in texture space, so every clamped border is read.
constexpr double kOutside = 0.4;

bool sameBits(vec3 a, vec3 b) {
  for (int c = 0; c < 3; ++c)
    if (std::bit_cast<uint32_t>(float(a[c])) != std::bit_cast<uint32_t>(float(b[c]))) return false;
  return true;
}

// Points where `candidate` differs from gradientWorldReference in any bit, over the random
// volumes (cropped or not) and points of a fixed seed.
template <class Gradient>
int bitDifferences(bool cropped, Gradient&& candidate) {
  std::mt19937 rng(cropped ? 29 : 17);
  std::uniform_real_distribution<double> coord(-kOutside, 1.0 + kOutside);
  std::uniform_real_distribution<double> spacing(0.25, 3.0);
  int differences = 0;
  for (int v = 0; v < kVolumes; ++v) {
    RandomTexture t(rng, cropped);
    const vec3 sp(spacing(rng), spacing(rng), spacing(rng));
    for (int p = 0; p < kPointsPerVolume; ++p) {
      const vec3 tc(coord(rng), coord(rng), coord(rng));
      if (!sameBits(candidate(t.tex, tc, sp), gradientWorldReference(t.tex, tc, sp))) ++differences;
    }
  }
  return differences;
}

// Mathematically the same gradient, but each cell lerped along y first: a different rounding.
vec3 gradientLerpingYFirst(const VolumeTexture& tex, vec3 texCoord, vec3 spacingWorld) {
  vec3 u = texCoord * tex.size - Real(0.5);
  vec3 base = glm::floor(u);
  vec3 f = u - base;
  auto texel = [&](int i, int j, int k) {
    return texelFetch(tex, std::clamp(int(base.x) - 1 + i, tex.lo.x, tex.hi.x),
                      std::clamp(int(base.y) - 1 + j, tex.lo.y, tex.hi.y),
                      std::clamp(int(base.z) - 1 + k, tex.lo.z, tex.hi.z));
  };
  auto cell = [&](int i, int j, int k) {
    Real c00 = lerp(texel(i, j, k), texel(i, j + 1, k), f.y);
    Real c10 = lerp(texel(i + 1, j, k), texel(i + 1, j + 1, k), f.y);
    Real c01 = lerp(texel(i, j, k + 1), texel(i, j + 1, k + 1), f.y);
    Real c11 = lerp(texel(i + 1, j, k + 1), texel(i + 1, j + 1, k + 1), f.y);
    return lerp(lerp(c00, c10, f.x), lerp(c01, c11, f.x), f.z);
  };
  vec3 g(cell(2, 1, 1) - cell(0, 1, 1), cell(1, 2, 1) - cell(1, 0, 1),
         cell(1, 1, 2) - cell(1, 1, 0));
  return g / (Real(2) * spacingWorld);
}

TEST(GradientFootprint, MatchesTheSixCellFormulaBitForBitOnRandomVolumes) {
  EXPECT_EQ(bitDifferences(false, [](const VolumeTexture& t, vec3 tc,
                                     vec3 sp) { return gradientWorld(t, tc, sp); }),
            0);
}

TEST(GradientFootprint, MatchesTheSixCellFormulaBitForBitInCroppedWindows) {
  EXPECT_EQ(bitDifferences(true, [](const VolumeTexture& t, vec3 tc,
                                    vec3 sp) { return gradientWorld(t, tc, sp); }),
            0);
}

// The comparison can fail: a gradient equal up to rounding (the lerp order changed) is caught.
TEST(GradientFootprint, ALerpOrderChangeIsCaughtByTheBitwiseComparison) {
  EXPECT_GT(bitDifferences(false, gradientLerpingYFirst), kVolumes * kPointsPerVolume / 10);
}

}  // namespace
}  // namespace vs::test
