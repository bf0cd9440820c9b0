// The Highway kernels shared by the SIMD march (simd_march.cpp) and the SIMD light sweep
// (simd_sweep.cpp): common.h's sampling, transfer, exp2/log2 and opacity kernels lane by lane,
// each lane computing the scalar kernel's bits (the rules at the top of simd_march.cpp: the
// same IEEE operations in the same order, no fused multiply-add, each branch as both sides and
// a select). Included by each foreach_target translation unit after <hwy/highway.h>, once per
// target (the toggle guard below is Highway's idiom for that).
#if defined(VOLSHADOW_SIMD_KERNELS_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef VOLSHADOW_SIMD_KERNELS_H_
#undef VOLSHADOW_SIMD_KERNELS_H_
#else
#define VOLSHADOW_SIMD_KERNELS_H_
#endif

#include <hwy/highway.h>

#include "common.h"

#ifndef VOLSHADOW_DOUBLE
HWY_BEFORE_NAMESPACE();
namespace vs {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using DF = hn::ScalableTag<float>;
using DI = hn::RebindToSigned<DF>;
using VF = hn::Vec<DF>;
using VI = hn::Vec<DI>;
using MF = hn::Mask<DF>;

// The widest lane count of any target (AVX-512: 16 floats): the size of the lane arrays.
constexpr int kMaxLanes = 16;

// lerp(a, b, t) = a + t * (b - a), as common.h spells it.
HWY_INLINE VF lerpV(VF a, VF b, VF t) { return hn::Add(a, hn::Mul(t, hn::Sub(b, a))); }

// std::clamp(v, lo, hi) for lo <= hi.
HWY_INLINE VI clampV(VI v, VI lo, VI hi) { return hn::Min(hn::Max(v, lo), hi); }

// hornerPoly: p = c[Terms - 1], then p = c[k] + x p down to k = 0.
template <int Terms>
HWY_INLINE VF hornerV(DF d, const float* c, VF x) {
  VF p = hn::Set(d, c[Terms - 1]);
  for (int k = Terms - 2; k >= 0; --k) p = hn::Add(hn::Set(d, c[k]), hn::Mul(x, p));
  return p;
}

// exp2Poly lane by lane: its range tests become selects.
HWY_INLINE VF exp2V(DF d, VF x) {
  const DI di;
  VF n = hn::Floor(x);
  VF f = hn::Sub(x, n);
  VF p = hn::Add(hn::Set(d, 1.0f), hn::Mul(f, hornerV<kExp2Terms>(d, kExp2Coeffs, f)));
  VI bits = hn::ShiftLeft<kFloatMantissaBits>(
      hn::Add(hn::ConvertTo(di, n), hn::Set(di, kFloatExponentBias)));
  VF r = hn::Mul(p, hn::BitCast(d, bits));
  r = hn::IfThenElse(x >= hn::Set(d, kExp2Overflow), hn::Inf(d), r);
  const VF lo = hn::Set(d, kExp2Min);
  VF outside = hn::IfThenElse(x < lo, hn::Zero(d), x);  // below the range 0, NaN stays NaN
  return hn::IfThenElse(x >= lo, r, outside);
}

// log2Poly lane by lane, denormal scaling and special values included.
HWY_INLINE VF log2V(DF d, VF x) {
  const DI di;
  VI bits = hn::BitCast(di, x);
  VI field = hn::ShiftRight<kFloatMantissaBits>(bits);
  VI e = hn::Sub(field, hn::Set(di, kFloatExponentBias));
  const auto denormal = field == hn::Zero(di);
  VI bitsScaled = hn::BitCast(di, hn::Mul(x, hn::Set(d, kDenormalScale)));
  VI eScaled = hn::Sub(
      hn::Sub(hn::ShiftRight<kFloatMantissaBits>(bitsScaled), hn::Set(di, kFloatExponentBias)),
      hn::Set(di, kDenormalScaleLog2));
  bits = hn::IfThenElse(denormal, bitsScaled, bits);
  e = hn::IfThenElse(denormal, eScaled, e);
  VF m = hn::BitCast(
      d, hn::Or(hn::And(bits, hn::Set(di, kFloatMantissaMask)), hn::Set(di, kFloatOneBits)));
  const MF above = m > hn::Set(d, kSqrt2);
  m = hn::IfThenElse(above, hn::Mul(m, hn::Set(d, 0.5f)), m);
  e = hn::IfThenElse(hn::RebindMask(di, above), hn::Add(e, hn::Set(di, 1)), e);
  VF t = hn::Sub(m, hn::Set(d, 1.0f));
  VF r = hn::Add(hn::ConvertTo(d, e), hn::Mul(t, hornerV<kLog2Terms>(d, kLog2Coeffs, t)));
  r = hn::IfThenElse(x == hn::Inf(d), x, r);
  VF notPositive = hn::IfThenElse(x == hn::Zero(d), hn::Neg(hn::Inf(d)), hn::NaN(d));
  return hn::IfThenElse(x > hn::Zero(d), r, notPositive);
}

// x (c0 + x (c1 + ... + x c5)): the two series of log2OneMinus and oneMinusExp2 as common.h
// nests them (innermost x c5 first).
HWY_INLINE VF seriesV(DF d, VF x, const Real (&c)[6]) {
  VF p = hn::Mul(x, hn::Set(d, c[5]));
  for (int k = 4; k >= 0; --k) p = hn::Mul(x, hn::Add(hn::Set(d, c[k]), p));
  return p;
}

// log2OneMinus lane by lane: the series below kSeriesBelow, log2(1 - a) above, both computed
// and one selected.
HWY_INLINE VF log2OneMinusV(DF d, VF a) {
  static constexpr Real kLog2Series[6] = {Real(1), Real(0.5), kInv3, Real(0.25), kInv5, kInv6};
  return hn::IfThenElse(a < hn::Set(d, kSeriesBelow),
                        hn::Mul(hn::Neg(seriesV(d, a, kLog2Series)), hn::Set(d, kLog2e)),
                        log2V(d, hn::Sub(hn::Set(d, 1.0f), a)));
}

// correctOpacity = oneMinusExp2(stepRatio log2OneMinus(a)), both branches of each computed and
// selected by common.h's tests.
HWY_INLINE VF correctOpacityV(DF d, VF a, Real stepRatio) {
  static constexpr Real kExpSeries[6] = {Real(1), Real(0.5), kInv6, kInv24, kInv120, kInv720};
  const VF one = hn::Set(d, 1.0f);
  VF y = hn::Mul(hn::Set(d, stepRatio), log2OneMinusV(d, a));
  VF z = hn::Mul(y, hn::Set(d, kLn2));
  return hn::IfThenElse(y > hn::Set(d, -kSeriesBelow), hn::Neg(seriesV(d, z, kExpSeries)),
                        hn::Sub(one, exp2V(d, y)));
}

// opticalDepthLog2 = -stepRatio log2OneMinus(a), with a step ratio per lane.
HWY_INLINE VF opticalDepthLog2V(DF d, VF a, VF stepRatio) {
  return hn::Mul(hn::Neg(stepRatio), log2OneMinusV(d, a));
}

// The texel offsets relative to the window's first texel, (x - lo.x) + (y - lo.y) strideY +
// (z - lo.z) strideZ, are the scalar index x + y strideY + z strideZ - origin (exact integers;
// simdMarchFallback keeps them below 2^31). This is one axis's term for the texel `base + k`,
// clamped into the window as the scalar kernels clamp it.
HWY_INLINE VI texelOffsetV(DI di, const VolumeTexture& tex, int axis, VI base, int k) {
  const int64_t stride = axis == 0 ? 1 : axis == 1 ? tex.strideY : tex.strideZ;
  const VI lo = hn::Set(di, tex.lo[axis]);
  const VI index = clampV(hn::Add(base, hn::Set(di, k)), lo, hn::Set(di, tex.hi[axis]));
  return hn::Mul(hn::Sub(index, lo), hn::Set(di, int32_t(stride)));
}

// texCoord * size - 0.5 on one axis, split into its floor (as integers) and fraction.
HWY_INLINE void texelBaseV(DF d, const VolumeTexture& tex, int axis, VF texCoord, VI& base,
                           VF& fraction) {
  const VF u = hn::Sub(hn::Mul(texCoord, hn::Set(d, tex.size[axis])), hn::Set(d, 0.5f));
  const VF floorU = hn::Floor(u);
  fraction = hn::Sub(u, floorU);
  base = hn::ConvertTo(DI(), floorU);
}

// sampleVolume lane by lane, its eight texel reads by fetch(index vector) (a gather, or a load
// where the lanes' texels are consecutive: the same values either way).
template <class Fetch>
HWY_INLINE VF trilinearV(DF d, const VolumeTexture& tex, VF tx, VF ty, VF tz, Fetch&& fetch) {
  const DI di;
  VI bx, by, bz;
  VF fx, fy, fz;
  texelBaseV(d, tex, 0, tx, bx, fx);
  texelBaseV(d, tex, 1, ty, by, fy);
  texelBaseV(d, tex, 2, tz, bz, fz);
  const VI x0 = texelOffsetV(di, tex, 0, bx, 0), x1 = texelOffsetV(di, tex, 0, bx, 1);
  const VI y0 = texelOffsetV(di, tex, 1, by, 0), y1 = texelOffsetV(di, tex, 1, by, 1);
  const VI z0 = texelOffsetV(di, tex, 2, bz, 0), z1 = texelOffsetV(di, tex, 2, bz, 1);
  auto at = [&](VI x, VI y, VI z) HWY_ATTR { return fetch(hn::Add(hn::Add(x, y), z)); };
  VF c00 = lerpV(at(x0, y0, z0), at(x1, y0, z0), fx);
  VF c10 = lerpV(at(x0, y1, z0), at(x1, y1, z0), fx);
  VF c01 = lerpV(at(x0, y0, z1), at(x1, y0, z1), fx);
  VF c11 = lerpV(at(x0, y1, z1), at(x1, y1, z1), fx);
  VF c0 = lerpV(c00, c10, fy);
  VF c1 = lerpV(c01, c11, fy);
  return lerpV(c0, c1, fz);
}

// sampleVolume lane by lane, every texel gathered.
HWY_INLINE VF sampleVolumeV(DF d, const VolumeTexture& tex, VF tx, VF ty, VF tz) {
  return trilinearV(d, tex, tx, ty, tz,
                    [&](VI index) HWY_ATTR { return hn::GatherIndex(d, tex.texels, index); });
}

// One channel of sampleTransfer (0 .. 3 for r, g, b, a): the two entries' channel gathered
// and lerped, as the scalar vec4 lerp computes each channel on its own.
HWY_INLINE VF sampleTransferChannelV(DF d, const TransferTexture& tf, VF intensity, int channel) {
  const DI di;
  VF u = hn::Mul(intensity, hn::Set(d, Real(tf.size - 1)));
  VF base = hn::Floor(u);
  VF f = hn::Sub(u, base);
  const VI lo = hn::Zero(di), hi = hn::Set(di, tf.size - 1);
  VI b = hn::ConvertTo(di, base);
  VI j0 = hn::ShiftLeft<2>(clampV(b, lo, hi));
  VI j1 = hn::ShiftLeft<2>(clampV(hn::Add(b, hn::Set(di, 1)), lo, hi));
  const float* t = &tf.texels[0].x + channel;  // glm::vec4: four contiguous floats an entry
  return lerpV(hn::GatherIndex(d, t, j0), hn::GatherIndex(d, t, j1), f);
}

// sampleTransfer: its four channels.
HWY_INLINE void sampleTransferV(DF d, const TransferTexture& tf, VF intensity, VF rgba[4]) {
  for (int c = 0; c < 4; ++c) rgba[c] = sampleTransferChannelV(d, tf, intensity, c);
}

}  // namespace HWY_NAMESPACE
}  // namespace vs
HWY_AFTER_NAMESPACE();
#endif  // !VOLSHADOW_DOUBLE

#endif  // VOLSHADOW_SIMD_KERNELS_H_ toggle
