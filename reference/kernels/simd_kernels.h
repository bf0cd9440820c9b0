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

#include "kernels/common.h"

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

// The lanes' mask as one bit per lane in an integer (at most 16 lanes).
HWY_INLINE uint32_t laneBits(DF d, MF m) {
  uint8_t bits[kMaxLanes / 8 + 8] = {};
  hn::StoreMaskBits(d, m, bits);
  return uint32_t(bits[0]) | uint32_t(bits[1]) << 8;
}

// f(l) for each lane l whose bit is set, in lane order: one iteration a set bit (count trailing
// zeros), not a test of every lane.
template <class F>
HWY_INLINE void forEachLane(uint32_t bits, const F& f) {
  for (; bits != 0; bits &= bits - 1) f(int(__builtin_ctz(bits)));
}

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
  // A zero has a zero field too, but its result is the -inf selected at the end whatever bits
  // and e it leaves: left out, a zero does not force the scaled branch (Phong's pow meets many).
  const auto denormal = hn::AndNot(hn::RebindMask(di, x == hn::Zero(d)), field == hn::Zero(di));
  if (!hn::AllFalse(di, denormal)) {  // the scaled branch where a lane needs it
    VI bitsScaled = hn::BitCast(di, hn::Mul(x, hn::Set(d, kDenormalScale)));
    VI eScaled = hn::Sub(
        hn::Sub(hn::ShiftRight<kFloatMantissaBits>(bitsScaled), hn::Set(di, kFloatExponentBias)),
        hn::Set(di, kDenormalScaleLog2));
    bits = hn::IfThenElse(denormal, bitsScaled, bits);
    e = hn::IfThenElse(denormal, eScaled, e);
  }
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
// A branch no lane takes is not computed: the selected values are the same.
HWY_INLINE VF log2OneMinusV(DF d, VF a) {
  static constexpr Real kLog2Series[6] = {Real(1), Real(0.5), kInv3, Real(0.25), kInv5, kInv6};
  const MF series = a < hn::Set(d, kSeriesBelow);
  auto seriesBranch = [&]() HWY_ATTR {
    return hn::Mul(hn::Neg(seriesV(d, a, kLog2Series)), hn::Set(d, kLog2e));
  };
  auto logBranch = [&]() HWY_ATTR { return log2V(d, hn::Sub(hn::Set(d, 1.0f), a)); };
  if (hn::AllFalse(d, series)) return logBranch();
  if (hn::AllTrue(d, series)) return seriesBranch();
  return hn::IfThenElse(series, seriesBranch(), logBranch());
}

// correctOpacity = oneMinusExp2(stepRatio log2OneMinus(a)), both branches of each computed and
// selected by common.h's tests.
HWY_INLINE VF correctOpacityV(DF d, VF a, Real stepRatio) {
  static constexpr Real kExpSeries[6] = {Real(1), Real(0.5), kInv6, kInv24, kInv120, kInv720};
  const VF one = hn::Set(d, 1.0f);
  VF y = hn::Mul(hn::Set(d, stepRatio), log2OneMinusV(d, a));
  const MF series = y > hn::Set(d, -kSeriesBelow);
  auto seriesBranch = [&]() HWY_ATTR {
    return hn::Neg(seriesV(d, hn::Mul(y, hn::Set(d, kLn2)), kExpSeries));
  };
  auto expBranch = [&]() HWY_ATTR { return hn::Sub(one, exp2V(d, y)); };
  if (hn::AllFalse(d, series)) return expBranch();
  if (hn::AllTrue(d, series)) return seriesBranch();
  return hn::IfThenElse(series, seriesBranch(), expBranch());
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
// A trilinear sample's cell on every lane: the floor texel along x (bx), the offsets of the
// cell's two texels on each axis (clamped into the window) and the fractions.
struct TrilinearCellV {
  VI bx, x0, x1, y0, y1, z0, z1;
  VF fx, fy, fz;
};
HWY_INLINE TrilinearCellV trilinearCellV(DF d, const VolumeTexture& tex, VF tx, VF ty, VF tz) {
  const DI di;
  TrilinearCellV c;
  VI by, bz;
  texelBaseV(d, tex, 0, tx, c.bx, c.fx);
  texelBaseV(d, tex, 1, ty, by, c.fy);
  texelBaseV(d, tex, 2, tz, bz, c.fz);
  c.x0 = texelOffsetV(di, tex, 0, c.bx, 0), c.x1 = texelOffsetV(di, tex, 0, c.bx, 1);
  c.y0 = texelOffsetV(di, tex, 1, by, 0), c.y1 = texelOffsetV(di, tex, 1, by, 1);
  c.z0 = texelOffsetV(di, tex, 2, bz, 0), c.z1 = texelOffsetV(di, tex, 2, bz, 1);
  return c;
}

// sampleVolume's lerps of the cell's texels tXYZ: along x, then y, then z.
HWY_INLINE VF trilinearLerpV(VF t000, VF t100, VF t010, VF t110, VF t001, VF t101, VF t011, VF t111,
                             const TrilinearCellV& c) {
  VF c00 = lerpV(t000, t100, c.fx);
  VF c10 = lerpV(t010, t110, c.fx);
  VF c01 = lerpV(t001, t101, c.fx);
  VF c11 = lerpV(t011, t111, c.fx);
  return lerpV(lerpV(c00, c10, c.fy), lerpV(c01, c11, c.fy), c.fz);
}

template <class Fetch>
HWY_INLINE VF trilinearV(DF d, const VolumeTexture& tex, VF tx, VF ty, VF tz, Fetch&& fetch) {
  const TrilinearCellV c = trilinearCellV(d, tex, tx, ty, tz);
  auto at = [&](VI x, VI y, VI z) HWY_ATTR { return fetch(hn::Add(hn::Add(x, y), z)); };
  return trilinearLerpV(at(c.x0, c.y0, c.z0), at(c.x1, c.y0, c.z0), at(c.x0, c.y1, c.z0),
                        at(c.x1, c.y1, c.z0), at(c.x0, c.y0, c.z1), at(c.x1, c.y0, c.z1),
                        at(c.x0, c.y1, c.z1), at(c.x1, c.y1, c.z1), c);
}

// ---- Block loads: a lane's consecutive floats read by one load, not gathered.
// On this project's processor (AMD Zen 5) a 16-lane gather costs about 6.5 ns from L1, sixteen
// 128-bit loads with their inserts about 4.6 ns: four consecutive texels (a footprint row, a
// transfer entry's rgba) cost a quarter of a gather each. The loads and the transpose move bits
// and compute nothing, so a value loaded is the value gathered.

// Written for vectors of 4, 8 or 16 floats (SSE4, AVX2, AVX-512); the one-lane HWY_SCALAR
// target gathers.
#if HWY_TARGET != HWY_SCALAR
using D4 = hn::Full128<float>;

// After storing lane offsets to an array: the block loads read them back from memory. Without
// it GCC extracts each lane from the vector register (two instructions a lane) instead of one
// scalar load.
HWY_INLINE void offsetsInMemory(int32_t (&offsets)[kMaxLanes]) { asm volatile("" : "+m"(offsets)); }

// Vector q of the blocked layout: its 128-bit block b holds block(4 b + q), lane 4 b + q's four
// floats.
template <class Block>
HWY_INLINE VF blockedLanesV(DF d, int q, const Block& block) {
  constexpr size_t kLanes = hn::MaxLanes(DF());
  if constexpr (kLanes == 4) {
    return block(q);
  } else if constexpr (kLanes == 8) {
    return hn::Combine(d, block(4 + q), block(q));
  } else {
    static_assert(kLanes == 16 || sizeof(Block) == 0, "the block layout covers 4, 8 or 16 lanes");
#if HWY_ARCH_X86
    // Three inserts into the first block (each can take its block straight from memory).
    // Combine zero-extends each half first: one instruction more a vector, for bits the inserts
    // overwrite anyway (the undefined upper bits of the cast are all overwritten too).
    (void)d;
    __m512 v = _mm512_castps128_ps512(block(q).raw);
    v = _mm512_insertf32x4(v, block(4 + q).raw, 1);
    v = _mm512_insertf32x4(v, block(8 + q).raw, 2);
    return VF{_mm512_insertf32x4(v, block(12 + q).raw, 3)};
#else
    const hn::Half<DF> dh;
    return hn::Combine(d, hn::Combine(dh, block(12 + q), block(8 + q)),
                       hn::Combine(dh, block(4 + q), block(q)));
#endif
  }
}

// The 4x4 transpose inside every 128-bit block: block b of z[q] holds lane 4 b + q's floats
// e0 .. e3; afterwards v[e] holds element e of every lane, in lane order.
HWY_INLINE void transposeBlocksV(DF d, VF z0, VF z1, VF z2, VF z3, VF v[4]) {
  const hn::Repartition<double, DF> dd;  // the second stage moves 64-bit pairs
  auto lower64 = [&](VF a, VF b) HWY_ATTR {
    return hn::BitCast(d, hn::InterleaveLower(dd, hn::BitCast(dd, a), hn::BitCast(dd, b)));
  };
  auto upper64 = [&](VF a, VF b) HWY_ATTR {
    return hn::BitCast(d, hn::InterleaveUpper(dd, hn::BitCast(dd, a), hn::BitCast(dd, b)));
  };
  const VF t0 = hn::InterleaveLower(d, z0, z1), t1 = hn::InterleaveLower(d, z2, z3);  // e0 e1
  const VF t2 = hn::InterleaveUpper(d, z0, z1), t3 = hn::InterleaveUpper(d, z2, z3);  // e2 e3
  v[0] = lower64(t0, t1);
  v[1] = upper64(t0, t1);
  v[2] = lower64(t2, t3);
  v[3] = upper64(t2, t3);
}

// block(l) (a V4 of lane l's four floats) for every lane, transposed: v[e] lane l is element e
// of block(l).
template <class Block>
HWY_INLINE void loadBlocksV(DF d, const Block& block, VF v[4]) {
  transposeBlocksV(d, blockedLanesV(d, 0, block), blockedLanesV(d, 1, block),
                   blockedLanesV(d, 2, block), blockedLanesV(d, 3, block), v);
}

// A row's first texel for a block load of `width` texels: the floor index clamped into
// [lo, hi - width + 1], so that the whole row lies in the window (width <= the window's width).
// Every texel the clamped indices base + k (k = 0 .. width - 1) name is in that row.
HWY_INLINE VI rowStartV(DI di, const VolumeTexture& tex, VI first, int width) {
  const VI lo = hn::Set(di, tex.lo.x);
  return hn::Sub(clampV(first, lo, hn::Set(di, tex.hi.x - width + 1)), lo);
}

#endif  // HWY_TARGET != HWY_SCALAR

// Whether the window is wide enough along x for rows of `width` texels.
inline bool rowsFit(const VolumeTexture& tex, int width) {
  return tex.hi.x - tex.lo.x + 1 >= width;
}

// sampleVolume lane by lane, every texel gathered.
HWY_INLINE VF sampleVolumeGatherV(DF d, const VolumeTexture& tex, VF tx, VF ty, VF tz) {
  return trilinearV(d, tex, tx, ty, tz,
                    [&](VI index) HWY_ATTR { return hn::GatherIndex(d, tex.texels, index); });
}

// Whether every lane's texel base + 1 along `axis` is base + 1 (no clamp at the window's far
// face): the rows of a footprint are then each lane's first row plus offsets shared by all lanes.
HWY_INLINE bool nextTexelUnclamped(DI di, const VolumeTexture& tex, int axis, VI offset0,
                                   VI offset1) {
  const int32_t stride = int32_t(axis == 1 ? tex.strideY : tex.strideZ);
  return hn::AllTrue(di, offset1 == hn::Add(offset0, hn::Set(di, stride)));
}

#if HWY_TARGET != HWY_SCALAR
// A block of two float pairs: lo[0], lo[1], hi[0], hi[1]. On x86 the second pair is loaded
// straight into the upper half (movhps); Combine loads both and then interleaves them, one
// instruction more a block.
HWY_INLINE hn::Vec<D4> loadTwoPairsV(const float* lo, const float* hi) {
#if HWY_ARCH_X86
  // _mm_loadl_epi64 reads through an unaligned, may-alias type (_mm_load_sd dereferences a
  // double*: misaligned for half the pairs, which UBSan's alignment check rejects).
  const __m128 low = _mm_castsi128_ps(_mm_loadl_epi64(reinterpret_cast<const __m128i_u*>(lo)));
  return hn::Vec<D4>{_mm_loadh_pi(low, reinterpret_cast<const __m64*>(hi))};
#else
  const hn::Full64<float> d2;
  return hn::Combine(D4(), hn::LoadU(d2, hi), hn::LoadU(d2, lo));
#endif
}

// The trilinear cell from pair loads: rowAt(r, l) is the texel index of row r's start on lane
// l, rows (y0, z0), (y1, z0), (y0, z1), (y1, z1); each lane's x0 and x1 picked from its pairs
// (x0AtStart, x1AtStart: rowStartV's picks), then sampleVolume's lerps in its order.
template <class RowAt>
HWY_INLINE VF trilinearFromPairsV(DF d, const float* texels, const RowAt& rowAt, MF x0AtStart,
                                  MF x1AtStart, const TrilinearCellV& c) {
  auto pairs = [&](int a, int b) HWY_ATTR {
    return [&, a, b](int l)
               HWY_ATTR { return loadTwoPairsV(texels + rowAt(a, l), texels + rowAt(b, l)); };
  };
  VF z0Rows[4], z1Rows[4];  // each: x0 y0, x0 + 1 y0, x0 y1, x0 + 1 y1 of its z
  loadBlocksV(d, pairs(0, 1), z0Rows);
  loadBlocksV(d, pairs(2, 3), z1Rows);
  auto texelX0 = [&](const VF* r, int e)
                     HWY_ATTR { return hn::IfThenElse(x0AtStart, r[e], r[e + 1]); };
  auto texelX1 = [&](const VF* r, int e)
                     HWY_ATTR { return hn::IfThenElse(x1AtStart, r[e], r[e + 1]); };
  return trilinearLerpV(texelX0(z0Rows, 0), texelX1(z0Rows, 0), texelX0(z0Rows, 2),
                        texelX1(z0Rows, 2), texelX0(z1Rows, 0), texelX1(z1Rows, 0),
                        texelX0(z1Rows, 2), texelX1(z1Rows, 2), c);
}
#endif

// sampleVolume lane by lane with its texels loaded as pairs: each lane's x0 and x1 on a row
// (y, z) are two floats read by one 64-bit load from the row's start, two rows to a block. The
// row start keeps both in the window; where the clamp makes x0 = x1 (a sample outside the
// x range) the texel is picked from the pair by its offset, so every lane gets the texels the
// gathers read. Where no lane clamps y1 or z1, each lane's four rows are its first row plus the
// strides (one index a lane). Windows one texel wide gather.
HWY_INLINE VF sampleVolumeV(DF d, const VolumeTexture& tex, VF tx, VF ty, VF tz) {
#if HWY_TARGET == HWY_SCALAR
  return sampleVolumeGatherV(d, tex, tx, ty, tz);
#else
  if (!rowsFit(tex, 2)) return sampleVolumeGatherV(d, tex, tx, ty, tz);
  const DI di;
  const TrilinearCellV c = trilinearCellV(d, tex, tx, ty, tz);
  const VI start = rowStartV(di, tex, c.bx, 2);
  const MF x0AtStart = hn::RebindMask(d, c.x0 == start);
  const MF x1AtStart = hn::RebindMask(d, c.x1 == start);
  if (nextTexelUnclamped(di, tex, 1, c.y0, c.y1) && nextTexelUnclamped(di, tex, 2, c.z0, c.z1)) {
    HWY_ALIGN int32_t first[kMaxLanes];
    hn::Store(hn::Add(hn::Add(start, c.y0), c.z0), di, first);
    offsetsInMemory(first);
    const int64_t rowOffset[4] = {0, tex.strideY, tex.strideZ, tex.strideY + tex.strideZ};
    return trilinearFromPairsV(
        d, tex.texels, [&](int r, int l) HWY_ATTR { return first[l] + rowOffset[r]; }, x0AtStart,
        x1AtStart, c);
  }
  HWY_ALIGN int32_t row[4][kMaxLanes];  // (y0, z0), (y1, z0), (y0, z1), (y1, z1)
  hn::Store(hn::Add(hn::Add(start, c.y0), c.z0), di, row[0]);
  hn::Store(hn::Add(hn::Add(start, c.y1), c.z0), di, row[1]);
  hn::Store(hn::Add(hn::Add(start, c.y0), c.z1), di, row[2]);
  hn::Store(hn::Add(hn::Add(start, c.y1), c.z1), di, row[3]);
  for (auto& r : row) offsetsInMemory(r);
  return trilinearFromPairsV(
      d, tex.texels, [&](int r, int l) HWY_ATTR { return int64_t(row[r][l]); }, x0AtStart,
      x1AtStart, c);
#endif
}

// The two table entries of sampleTransfer on every lane: u = intensity (size - 1), the entry
// indices floor(u) and floor(u) + 1 clamped into the table, and the fraction.
HWY_INLINE void transferEntriesV(DF d, const TransferTexture& tf, VF intensity, VI& j0, VI& j1,
                                 VF& f) {
  const DI di;
  VF u = hn::Mul(intensity, hn::Set(d, Real(tf.size - 1)));
  VF base = hn::Floor(u);
  f = hn::Sub(u, base);
  const VI lo = hn::Zero(di), hi = hn::Set(di, tf.size - 1);
  VI b = hn::ConvertTo(di, base);
  j0 = clampV(b, lo, hi);
  j1 = clampV(hn::Add(b, hn::Set(di, 1)), lo, hi);
}

// One channel of sampleTransfer (0 .. 3 for r, g, b, a): the two entries' channel gathered
// and lerped, as the scalar vec4 lerp computes each channel on its own.
HWY_INLINE VF sampleTransferChannelV(DF d, const TransferTexture& tf, VF intensity, int channel) {
  VI j0, j1;
  VF f;
  transferEntriesV(d, tf, intensity, j0, j1, f);
  const float* t = &tf.texels[0].x + channel;  // glm::vec4: four contiguous floats an entry
  return lerpV(hn::GatherIndex(d, t, hn::ShiftLeft<2>(j0)),
               hn::GatherIndex(d, t, hn::ShiftLeft<2>(j1)), f);
}

// N rgba entries of a table on every lane (entry[k]: each lane's index), each loaded whole
// (16 bytes) and transposed into channels: e[k][c] is channel c of entry k. The one-lane target
// gathers each channel.
template <int N>
HWY_INLINE void tableEntriesV(DF d, const glm::vec4* texels, const VI (&entry)[N], VF (&e)[N][4]) {
#if HWY_TARGET == HWY_SCALAR
  for (int k = 0; k < N; ++k)
    for (int c = 0; c < 4; ++c)
      e[k][c] = hn::GatherIndex(d, &texels[0].x + c, hn::ShiftLeft<2>(entry[k]));
#else
  const DI di;
  HWY_ALIGN int32_t index[N][kMaxLanes];
  for (int k = 0; k < N; ++k) hn::Store(entry[k], di, index[k]);
  for (auto& x : index) offsetsInMemory(x);
  for (int k = 0; k < N; ++k)
    loadBlocksV(
        d, [&](int l) HWY_ATTR { return hn::LoadU(D4(), &texels[index[k][l]].x); }, e[k]);
#endif
}

// sampleTransfer: each lane's two entries loaded whole (rgba, 16 bytes) and transposed into
// channels, each channel lerped as the scalar vec4 lerp does.
HWY_INLINE void sampleTransferV(DF d, const TransferTexture& tf, VF intensity, VF rgba[4]) {
  VI j[2];
  VF f;
  transferEntriesV(d, tf, intensity, j[0], j[1], f);
  VF e[2][4];
  tableEntriesV(d, tf.texels, j, e);
  for (int c = 0; c < 4; ++c) rgba[c] = lerpV(e[0][c], e[1][c], f);
}

// samplePreintegrated on every lane: u = front (size - 1) and v = back (size - 1) split into
// floor and fraction, the four entries (i0 | i1, k0 | k1) clamped into the table and loaded
// whole (rgba, 16 bytes) and transposed into channels, each channel lerped along front, then
// back, as the scalar vec4 lerps do.
HWY_INLINE void samplePreintegratedV(DF d, const PreintTexture& tf, VF front, VF back, VF rgba[4]) {
  const DI di;
  const VF last = hn::Set(d, Real(tf.size - 1));
  const VF u = hn::Mul(front, last), v = hn::Mul(back, last);
  const VF bu = hn::Floor(u), bv = hn::Floor(v);
  const VF fu = hn::Sub(u, bu), fv = hn::Sub(v, bv);
  const VI lo = hn::Zero(di), hi = hn::Set(di, tf.size - 1), one = hn::Set(di, 1);
  const VI iu = hn::ConvertTo(di, bu), kv = hn::ConvertTo(di, bv);
  const VI i0 = clampV(iu, lo, hi), i1 = clampV(hn::Add(iu, one), lo, hi);
  const VI row0 = hn::Mul(clampV(kv, lo, hi), hn::Set(di, tf.size));
  const VI row1 = hn::Mul(clampV(hn::Add(kv, one), lo, hi), hn::Set(di, tf.size));
  const VI entry[4] = {hn::Add(i0, row0), hn::Add(i1, row0), hn::Add(i0, row1), hn::Add(i1, row1)};
  VF e[4][4];  // e[entry][channel]
  tableEntriesV(d, tf.texels, entry, e);
  for (int c = 0; c < 4; ++c)
    rgba[c] = lerpV(lerpV(e[0][c], e[1][c], fu), lerpV(e[2][c], e[3][c], fu), fv);
}

}  // namespace HWY_NAMESPACE
}  // namespace vs
HWY_AFTER_NAMESPACE();
#endif  // !VOLSHADOW_DOUBLE

#endif  // VOLSHADOW_SIMD_KERNELS_H_ toggle
