// @brief The project's own exp2, log2 and pow: polynomials of adds and multiplies on exact range
// reductions, written operation for operation as their GLSL twins (shaders/common.glsl), so the
// CPU, a SIMD lane and any GPU compute the same bits where libm and each driver would differ.
//
// Bounds, measured against libm in double (tests/test_transcendental.cpp), for normal results:
// exp2 within 2 ulp relative on [-126, 128); log2 within 2 ulp on every positive normal float
// (an exact 0 at 1). Below 2^-126 exp2 returns 0: GPUs flush denormals, and every caller treats
// such a transmittance as 0. The double build (VOLSHADOW_DOUBLE) uses libm instead: it exists to
// separate float error from algorithm error, and a float polynomial would put float error back.
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

#include "kernels/real.h"

namespace vs {

// 2^f - 1 = f (c1 + f (c2 + ... + f c6)) on [0, 1): a near-minimax fit (Lawson's reweighted
// least squares, relative weight), approximation error 2.0e-9 relative, a thirtieth of an ulp.
constexpr float kExp2Coeffs[] = {0.693147063f,   0.240229309f,   0.0554852821f,
                                 0.00967545155f, 0.00124678458f, 0.000216129163f};
constexpr int kExp2Terms = 6;
// log2(1 + t) = t (d1 + t (d2 + ... + t d10)) on [sqrt(1/2) - 1, sqrt(2) - 1]: the same kind of
// fit, approximation error 4.1e-9 relative, a fifteenth of an ulp.
constexpr float kLog2Coeffs[] = {1.44269502f,  -0.721347332f, 0.480898231f, -0.360696644f,
                                 0.288567394f, -0.239617407f, 0.204600632f, -0.191062778f,
                                 0.186174899f, -0.109949425f};
constexpr int kLog2Terms = 10;

// exp2's range: from here on down the result would be denormal (returned as 0); from
// kExp2Overflow on it is inf.
constexpr float kExp2Min = -126.0f;
constexpr float kExp2Overflow = 128.0f;
// IEEE single layout: exponent bias and field position, mantissa mask, the bits of 1.0.
constexpr int kFloatExponentBias = 127;
constexpr int kFloatMantissaBits = 23;
constexpr int32_t kFloatMantissaMask = 0x007fffff;
constexpr int32_t kFloatOneBits = 0x3f800000;
// A denormal log2 argument is scaled by 2^24 (exact) into the normal range first.
constexpr float kDenormalScale = 16777216.0f;
constexpr int kDenormalScaleLog2 = 24;
// float(sqrt(2)): mantissas above it are halved, so t = m - 1 stays within the fit's interval.
constexpr float kSqrt2 = 1.41421354f;

// Horner's rule over the first `Terms` coefficients, innermost (highest) first, no FMA (the
// build passes -ffp-contract=off). Terms is a parameter so the test can show a truncated
// polynomial failing the bound.
template <int Terms>
inline __attribute__((always_inline)) float hornerPoly(const float* c, float x) {
  float p = c[Terms - 1];
  for (int k = Terms - 2; k >= 0; --k) p = c[k] + x * p;
  return p;
}

// 2^x: x = n + f with n = floor(x) and f = x - n in [0, 1) (exact: f keeps x's low bits), 2^f by
// the polynomial, 2^n put into the exponent bits. NaN stays NaN.
template <int Terms = kExp2Terms>
inline __attribute__((always_inline)) float exp2Poly(float x) {
  if (!(x >= kExp2Min)) return x < kExp2Min ? 0.0f : x;
  if (x >= kExp2Overflow) return std::numeric_limits<float>::infinity();
  float n = std::floor(x);
  float f = x - n;
  float p = 1.0f + f * hornerPoly<Terms>(kExp2Coeffs, f);
  float scale = std::bit_cast<float>((int32_t(n) + kFloatExponentBias) << kFloatMantissaBits);
  return p * scale;
}

// log2(x): x = m 2^e with m in [sqrt(1/2), sqrt(2)) read off the bits, t = m - 1 (exact), then
// e + t Q(t). -inf at 0, NaN below 0 or for NaN, inf at inf.
template <int Terms = kLog2Terms>
inline __attribute__((always_inline)) float log2Poly(float x) {
  if (!(x > 0.0f))
    return x == 0.0f ? -std::numeric_limits<float>::infinity()
                     : std::numeric_limits<float>::quiet_NaN();
  if (x == std::numeric_limits<float>::infinity()) return x;
  int32_t bits = std::bit_cast<int32_t>(x);
  int e = (bits >> kFloatMantissaBits) - kFloatExponentBias;
  if ((bits >> kFloatMantissaBits) == 0) {  // denormal (only without DAZ; GPUs flush them)
    bits = std::bit_cast<int32_t>(x * kDenormalScale);
    e = (bits >> kFloatMantissaBits) - kFloatExponentBias - kDenormalScaleLog2;
  }
  float m = std::bit_cast<float>((bits & kFloatMantissaMask) | kFloatOneBits);
  if (m > kSqrt2) {
    m = m * 0.5f;
    e = e + 1;
  }
  float t = m - 1.0f;
  return float(e) + t * hornerPoly<Terms>(kLog2Coeffs, t);
}

// x^s = 2^(s log2 x) for x >= 0; 1 for s = 0 (also at x = 0, as std::pow). Relative error within
// (2 + 2 |s log2 x|) ulp: log2's error is scaled by s, and 2^y turns an absolute error of y into
// a relative one (times ln 2).
inline __attribute__((always_inline)) float powPoly(float x, float s) {
  if (s == 0.0f) return 1.0f;
  return exp2Poly(s * log2Poly(x));
}

// The kernels' exp2/log2/pow for Real: the polynomials in float, libm in double (see above).
inline __attribute__((always_inline)) Real kernelExp2(Real x) {
#ifdef VOLSHADOW_DOUBLE
  return std::exp2(x);
#else
  return exp2Poly(x);
#endif
}
inline __attribute__((always_inline)) Real kernelLog2(Real x) {
#ifdef VOLSHADOW_DOUBLE
  return std::log2(x);
#else
  return log2Poly(x);
#endif
}
inline __attribute__((always_inline)) Real kernelPow(Real x, Real s) {
#ifdef VOLSHADOW_DOUBLE
  return std::pow(x, s);
#else
  return powPoly(x, s);
#endif
}

}  // namespace vs
