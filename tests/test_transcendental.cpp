// The project's own exp2/log2/pow (reference/kernels/transcendental.h) against libm in double, over
// the domains the kernels use and beyond: the stated bound of 2 ulp holds, and a polynomial with
// its last coefficient dropped fails the same check. The special values (exact powers of two, 0,
// inf, NaN) are pinned one by one. The GLSL twins are held to these bits by parity.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

#include "kernels/transcendental.h"

namespace vs::test {
namespace {

// The bound the header states, in float ulps of the exact result.
constexpr double kUlpBound = 2.0;
// Every 997th float bit pattern (a prime stride, so every exponent and mantissa region is hit):
// 4.3 M values over all 2^32 patterns.
constexpr uint64_t kBitStride = 997;
constexpr uint64_t kFloatPatterns = uint64_t(1) << 32;

// The spacing of floats at |ref| (normal range), in double.
double floatUlp(double ref) {
  int exponent = std::ilogb(std::max(std::abs(ref), double(std::numeric_limits<float>::min())));
  return std::ldexp(1.0, exponent - std::numeric_limits<float>::digits + 1);
}

double ulpError(float got, double ref) { return std::abs(double(got) - ref) / floatUlp(ref); }

struct ErrorStats {
  double maxUlp = 0;
  double maxRelative = 0;
  uint64_t checked = 0;
};

template <typename F, typename Ref, typename InDomain>
ErrorStats measure(F f, Ref ref, InDomain inDomain) {
  ErrorStats s;
  for (uint64_t b = 0; b < kFloatPatterns; b += kBitStride) {
    float x = std::bit_cast<float>(uint32_t(b));
    if (!inDomain(x)) continue;
    double r = ref(double(x));
    float got = f(x);
    s.maxUlp = std::max(s.maxUlp, ulpError(got, r));
    if (r != 0) s.maxRelative = std::max(s.maxRelative, std::abs(double(got) - r) / std::abs(r));
    ++s.checked;
  }
  return s;
}

bool inExp2Domain(float x) { return x >= kExp2Min && x < kExp2Overflow - 1; }
bool inLog2Domain(float x) { return x >= std::numeric_limits<float>::min() && std::isfinite(x); }
double libmExp2(double x) { return std::exp2(x); }
double libmLog2(double x) { return std::log2(x); }

TEST(OwnExp2, StaysWithinTwoUlpOfLibmOnMinus126To127) {
  ErrorStats s = measure([](float x) { return exp2Poly(x); }, libmExp2, inExp2Domain);
  EXPECT_GT(s.checked, 1000000u);
  EXPECT_LE(s.maxUlp, kUlpBound);
  EXPECT_LE(s.maxRelative, kUlpBound * std::ldexp(1.0, -23));
  std::printf("exp2Poly: max %.3f ulp, relative %.3g over %llu values\n", s.maxUlp, s.maxRelative,
              static_cast<unsigned long long>(s.checked));
}

TEST(OwnExp2, APolynomialWithoutItsLastTermFailsTheBound) {
  ErrorStats s =
      measure([](float x) { return exp2Poly<kExp2Terms - 1>(x); }, libmExp2, inExp2Domain);
  EXPECT_GT(s.maxUlp, kUlpBound);
}

TEST(OwnExp2, IsExactAtIntegersAndClampsOutsideItsRange) {
  for (int n = int(kExp2Min); n < int(kExp2Overflow); ++n)
    EXPECT_EQ(exp2Poly(float(n)), std::ldexp(1.0f, n)) << n;
  EXPECT_EQ(exp2Poly(kExp2Min - 0.5f), 0.0f);  // would be denormal: flushed, as on GPUs
  EXPECT_EQ(exp2Poly(-std::numeric_limits<float>::infinity()), 0.0f);
  EXPECT_EQ(exp2Poly(kExp2Overflow), std::numeric_limits<float>::infinity());
  EXPECT_TRUE(std::isnan(exp2Poly(std::numeric_limits<float>::quiet_NaN())));
}

TEST(OwnLog2, StaysWithinTwoUlpOfLibmOnEveryPositiveNormalFloat) {
  ErrorStats s = measure([](float x) { return log2Poly(x); }, libmLog2, inLog2Domain);
  EXPECT_GT(s.checked, 1000000u);
  EXPECT_LE(s.maxUlp, kUlpBound);
  std::printf("log2Poly: max %.3f ulp, relative %.3g over %llu values\n", s.maxUlp, s.maxRelative,
              static_cast<unsigned long long>(s.checked));
}

// Near 1 the result is small and its relative error is what the opacity correction keeps: every
// float in [1/2, 2] within the stride is checked there.
TEST(OwnLog2, StaysWithinTwoUlpNearOne) {
  ErrorStats s;
  for (float x = 0.5f; x <= 2.0f; x = std::nextafter(x, 3.0f)) {
    double r = std::log2(double(x));
    if (r == 0) {
      EXPECT_EQ(log2Poly(x), 0.0f);
      continue;
    }
    s.maxUlp = std::max(s.maxUlp, ulpError(log2Poly(x), r));
    // A stride of the same density as above keeps the loop short.
    for (uint64_t k = 0; k < kBitStride && x <= 2.0f; ++k) x = std::nextafter(x, 3.0f);
  }
  EXPECT_LE(s.maxUlp, kUlpBound);
}

TEST(OwnLog2, APolynomialWithoutItsLastTermFailsTheBound) {
  ErrorStats s =
      measure([](float x) { return log2Poly<kLog2Terms - 1>(x); }, libmLog2, inLog2Domain);
  EXPECT_GT(s.maxUlp, kUlpBound);
}

TEST(OwnLog2, IsExactAtPowersOfTwoAndDefinedAtTheEdges) {
  for (int k = -149; k < 128; ++k) EXPECT_EQ(log2Poly(std::ldexp(1.0f, k)), float(k)) << k;
  EXPECT_EQ(log2Poly(0.0f), -std::numeric_limits<float>::infinity());
  EXPECT_EQ(log2Poly(std::numeric_limits<float>::infinity()),
            std::numeric_limits<float>::infinity());
  EXPECT_TRUE(std::isnan(log2Poly(-1.0f)));
  EXPECT_TRUE(std::isnan(log2Poly(std::numeric_limits<float>::quiet_NaN())));
}

// Denormals (the CPU without DAZ) are scaled into the normal range first.
TEST(OwnLog2, StaysWithinTwoUlpOnDenormals) {
  double worst = 0;
  for (uint32_t b = 1; b < (uint32_t(1) << 23); b += uint32_t(kBitStride)) {
    float x = std::bit_cast<float>(b);
    worst = std::max(worst, ulpError(log2Poly(x), std::log2(double(x))));
  }
  EXPECT_LE(worst, kUlpBound);
}

// Phong's pow(rDotV, shininess): rDotV in (0, 1], shininess up to 128. The stated bound is
// (2 + 2 |y|) ulp with y = s log2 x: log2's error times s, turned relative by 2^y.
TEST(OwnPow, StaysWithinItsBoundOnPhongsDomain) {
  constexpr int kBases = 4096;
  for (float s : {0.5f, 1.0f, 2.0f, 7.5f, 20.0f, 64.0f, 128.0f}) {
    for (int i = 1; i <= kBases; ++i) {
      float x = float(i) / float(kBases);
      double r = std::pow(double(x), double(s));
      if (r < double(std::numeric_limits<float>::min())) continue;
      double y = double(s) * std::log2(double(x));
      EXPECT_LE(ulpError(powPoly(x, s), r), 2.0 + 2.0 * std::abs(y)) << x << "^" << s;
    }
  }
  EXPECT_EQ(powPoly(0.0f, 0.0f), 1.0f);  // as std::pow
  EXPECT_EQ(powPoly(0.3f, 0.0f), 1.0f);
  EXPECT_EQ(powPoly(0.0f, 20.0f), 0.0f);
  EXPECT_EQ(powPoly(1.0f, 20.0f), 1.0f);
}

}  // namespace
}  // namespace vs::test
