// The primary march in SIMD lanes (simd_march.h). This file is compiled once per instruction
// set by Highway's foreach_target (SSE4, AVX2, AVX-512); HWY_DYNAMIC_DISPATCH picks the best the
// processor has at run time, so the x86-64-v2 build runs anywhere.
//
// Bitwise identity with marchStep rests on three rules: every vector operation is the scalar
// kernel's operation on each lane (IEEE add, subtract, multiply, divide, floor, float<->int
// conversion of in-range values, integer index arithmetic), in the kernel's order; no fused
// multiply-add (Mul then Add, never MulAdd; -ffp-contract=off keeps GCC from fusing them); and
// each branch of a kernel becomes both sides computed and one selected per lane, which changes
// no lane's value.
#include "simd/simd_march.h"

#include <algorithm>
#include <stdexcept>

#include "techniques/deep_shadow_map.h"

// Fewer targets, less build time: SSE4 is the x86-64-v2 baseline (SSSE3 below it is never
// picked), AVX3_DL adds nothing this march uses over AVX3 (AVX-512).
#ifndef HWY_DISABLED_TARGETS
#define HWY_DISABLED_TARGETS (HWY_SSSE3 | HWY_AVX3_DL)
#endif

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "simd/simd_march.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include "kernels/simd_kernels.h"  // the shared lane kernels, once per target

#ifndef VOLSHADOW_DOUBLE
HWY_BEFORE_NAMESPACE();
namespace vs {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// transmittanceOfDepth: 2^-depth below kOpaqueDepthLog2, else 0.
HWY_INLINE VF transmittanceOfDepthV(DF d, VF depthLog2) {
  return hn::IfThenElse(depthLog2 < hn::Set(d, kOpaqueDepthLog2), exp2V(d, hn::Neg(depthLog2)),
                        hn::Zero(d));
}

// Whether one of the gradient's six cells reads footprint texel (i, j, k) (each index 0 .. 3 for
// base - 1 .. base + 2): the union of the three 4x2x2 bars through the centre, 32 texels.
constexpr bool gradientReadsTexel(int i, int j, int k) {
  auto mid = [](int v) { return v == 1 || v == 2; };
  return (mid(j) && mid(k)) || (mid(i) && mid(k)) || (mid(i) && mid(j));
}

// A footprint cell with corner (i, j, k), trilinear: x-lerps, then y, then z (sampleVolume's).
HWY_INLINE VF footprintCellV(const VF (&t)[4][4][4], const VF f[3], int i, int j, int k) {
  const VF c00 = lerpV(t[i][j][k], t[i + 1][j][k], f[0]);
  const VF c10 = lerpV(t[i][j + 1][k], t[i + 1][j + 1][k], f[0]);
  const VF c01 = lerpV(t[i][j][k + 1], t[i + 1][j][k + 1], f[0]);
  const VF c11 = lerpV(t[i][j + 1][k + 1], t[i + 1][j + 1][k + 1], f[0]);
  return lerpV(lerpV(c00, c10, f[1]), lerpV(c01, c11, f[1]), f[2]);
}

// The central differences of the six cells, divided by 2 spacing (gradientWorldReference's end).
HWY_INLINE void gradientOfFootprintV(DF d, const VF (&t)[4][4][4], const VF f[3], vec3 spacingWorld,
                                     VF g[3]) {
  const VF diff[3] = {hn::Sub(footprintCellV(t, f, 2, 1, 1), footprintCellV(t, f, 0, 1, 1)),
                      hn::Sub(footprintCellV(t, f, 1, 2, 1), footprintCellV(t, f, 1, 0, 1)),
                      hn::Sub(footprintCellV(t, f, 1, 1, 2), footprintCellV(t, f, 1, 1, 0))};
  const vec3 twoSpacing = Real(2) * spacingWorld;
  for (int a = 0; a < 3; ++a) g[a] = hn::Div(diff[a], hn::Set(d, twoSpacing[a]));
}

// The footprint base - 1 .. base + 2 on each axis: its texel offsets per axis (o) and fractions.
HWY_INLINE void footprintV(DF d, const VolumeTexture& tex, const VF tc[3], VI base[3],
                           VI (&o)[3][4], VF f[3]) {
  const DI di;
  for (int a = 0; a < 3; ++a) {
    texelBaseV(d, tex, a, tc[a], base[a], f[a]);
    for (int k = 0; k < 4; ++k) o[a][k] = texelOffsetV(di, tex, a, base[a], k - 1);
  }
}

// gradientWorldReference lane by lane, each of the 32 texels the six cells read gathered once,
// each cell lerped along x, then y, then z, the central differences divided by 2 spacing, all in
// the reference's order.
HWY_INLINE void gradientWorldGatherV(DF d, const VolumeTexture& tex, const VF tc[3],
                                     vec3 spacingWorld, VF g[3]) {
  VI base[3], o[3][4];
  VF f[3];
  footprintV(d, tex, tc, base, o, f);
  VF t[4][4][4];
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      for (int k = 0; k < 4; ++k)
        if (gradientReadsTexel(i, j, k))
          t[i][j][k] = hn::GatherIndex(d, tex.texels, hn::Add(hn::Add(o[0][i], o[1][j]), o[2][k]));
  gradientOfFootprintV(d, t, f, spacingWorld, g);
}

#if HWY_TARGET != HWY_SCALAR
// Footprint row (j, k) loaded (r: element i of every lane's row) into t: t[i][j][k] is element
// i, or element[i] where a lane's row start was clamped.
HWY_INLINE void pickFootprintRow(DF d, int j, int k, const VF (&r)[4], bool clamped,
                                 const VI (&element)[4], VF (&t)[4][4][4]) {
  const DI di;
  for (int i = 0; i < 4; ++i) {
    if (!gradientReadsTexel(i, j, k)) continue;
    if (!clamped) {
      t[i][j][k] = r[i];
      continue;
    }
    const VI e = element[i];
    t[i][j][k] = hn::IfThenElse(
        hn::RebindMask(d, e == hn::Zero(di)), r[0],
        hn::IfThenElse(hn::RebindMask(d, e == hn::Set(di, 1)), r[1],
                       hn::IfThenElse(hn::RebindMask(d, e == hn::Set(di, 2)), r[2], r[3])));
  }
}

// The footprint's 12 rows where no lane clamps y or z: row (j, k) of lane l starts at its
// centre row's start (centre[l], j = k = 1) plus (j - 1) strideY + (k - 1) strideZ. Each
// lane's pointer is computed once and each row's load adds the row's offset to it (loaded row
// by row, each load also recomputed the lane's index, one instruction more a load); the rows go
// in groups of kRowsAtOnce, the same four lanes' rows one after the other. 1.5% of a frame
// without shadows. rows(j, k, r) receives each row transposed.
template <class Rows>
HWY_INLINE void centredRowsV(DF d, const VolumeTexture& tex, const int32_t (&centre)[kMaxLanes],
                             const Rows& rows) {
  constexpr int kRows = 12, kRowsAtOnce = 4;  // 12 rows in 3 groups: 16 vectors live in a group
  int rowJ[kRows], rowK[kRows];
  int64_t rowOffset[kRows];
  int n = 0;
  for (int j = 0; j < 4; ++j)
    for (int k = 0; k < 4; ++k) {
      if (!gradientReadsTexel(1, j, k)) continue;  // rows the cells never read
      rowJ[n] = j, rowK[n] = k;
      rowOffset[n++] = int64_t(j - 1) * tex.strideY + int64_t(k - 1) * tex.strideZ;
    }
  // The loops below are unrolled, so that the vectors stay in registers: GCC keeps them as
  // loops otherwise, and blocked[][] in memory made the frame 4% slower than row by row.
  const float* lane[kMaxLanes];
  for (size_t l = 0; l < hn::Lanes(d); ++l) lane[l] = tex.texels + centre[l];
#pragma GCC unroll 3
  for (int first = 0; first < kRows; first += kRowsAtOnce) {
    VF blocked[kRowsAtOnce][4];
#pragma GCC unroll 4
    for (int q = 0; q < 4; ++q)
#pragma GCC unroll 4
      for (int m = 0; m < kRowsAtOnce; ++m)
        blocked[m][q] = blockedLanesV(
            d, q, [&](int l) HWY_ATTR { return hn::LoadU(D4(), lane[l] + rowOffset[first + m]); });
#pragma GCC unroll 4
    for (int m = 0; m < kRowsAtOnce; ++m) {
      VF r[4];
      transposeBlocksV(d, blocked[m][0], blocked[m][1], blocked[m][2], blocked[m][3], r);
      rows(rowJ[first + m], rowK[first + m], r);
    }
  }
}
#endif

// gradientWorldGatherV with the footprint's 12 rows (j, k) loaded, not gathered: each lane's
// row of four texels along x is one 128-bit load from a start that keeps the row in the window
// (rowStartV); where the clamp repeats a border texel, texel i is picked from the row by its
// offset. The same texels, so the same bits. Windows under four texels wide gather.
HWY_INLINE void gradientWorldV(DF d, const VolumeTexture& tex, const VF tc[3], vec3 spacingWorld,
                               VF g[3]) {
#if HWY_TARGET == HWY_SCALAR
  gradientWorldGatherV(d, tex, tc, spacingWorld, g);
#else
  if (!rowsFit(tex, 4)) return gradientWorldGatherV(d, tex, tc, spacingWorld, g);
  const DI di;
  VI base[3], o[3][4];
  VF f[3];
  footprintV(d, tex, tc, base, o, f);
  const VI start = rowStartV(di, tex, hn::Sub(base[0], hn::Set(di, 1)), 4);
  // Texel i of the footprint is element o[0][i] - start of the row: i itself unless clamped.
  VI element[4];
  bool clamped = false;
  for (int i = 0; i < 4; ++i) {
    element[i] = hn::Sub(o[0][i], start);
    clamped = clamped || !hn::AllTrue(di, element[i] == hn::Set(di, i));
  }
  VF t[4][4][4];
  // Row (j, k) from its lanes' starts.
  auto rowFrom = [&](int j, int k, auto&& rowStart) HWY_ATTR {
    VF r[4];
    loadBlocksV(
        d, [&](int l) HWY_ATTR { return hn::LoadU(D4(), tex.texels + rowStart(l)); }, r);
    pickFootprintRow(d, j, k, r, clamped, element, t);
  };
  // Where no lane clamps y or z, every row is the lanes' centre row (j, k = 1) plus strides.
  bool yzInside = true;
  for (int a = 1; a < 3; ++a)
    for (int k = 0; k < 3; ++k)
      yzInside = yzInside && nextTexelUnclamped(di, tex, a, o[a][k], o[a][k + 1]);
  HWY_ALIGN int32_t row[kMaxLanes];
  if (yzInside) {
    hn::Store(hn::Add(hn::Add(start, o[1][1]), o[2][1]), di, row);
    offsetsInMemory(row);
    centredRowsV(d, tex, row, [&](int j, int k, const VF(&r)[4]) HWY_ATTR {
      pickFootprintRow(d, j, k, r, clamped, element, t);
    });
    return gradientOfFootprintV(d, t, f, spacingWorld, g);
  }
  for (int j = 0; j < 4; ++j)
    for (int k = 0; k < 4; ++k) {
      if (!gradientReadsTexel(1, j, k)) continue;  // rows the cells never read
      hn::Store(hn::Add(hn::Add(start, o[1][j]), o[2][k]), di, row);
      offsetsInMemory(row);
      rowFrom(j, k, [&](int l) HWY_ATTR { return int64_t(row[l]); });
    }
  gradientOfFootprintV(d, t, f, spacingWorld, g);
#endif
}

// Floats in [-kIntRange, kIntRange) convert to int32 exactly (integers there are exact floats).
constexpr Real kIntRange = Real(2147483648.0);

// The lanes whose integral v lies in [-kIntRange, kIntRange): there ConvertTo gives the scalar
// conversion's int (outside it Highway saturates, the scalar conversion does not).
HWY_INLINE MF convertsToIntV(DF d, VF v) {
  return hn::And(v >= hn::Set(d, -kIntRange), v < hn::Set(d, kIntRange));
}

// EmptySpaceGrid::blockOf(texCoord * dims - 0.5) on every lane (b) and the block's index into
// g.empty.
HWY_INLINE VI blockIndexV(DF d, const EmptySpaceGrid& g, vec3 dimsReal, const VF tc[3], VI b[3]) {
  const DI di;
  for (int a = 0; a < 3; ++a) {
    VF u = hn::Sub(hn::Mul(tc[a], hn::Set(d, dimsReal[a])), hn::Set(d, Real(0.5)));
    b[a] = clampV(hn::ConvertTo(di, hn::Floor(hn::Mul(u, hn::Set(d, g.invBlockSize)))),
                  hn::Zero(di), hn::Set(di, g.blocks[a] - 1));
  }
  return hn::Add(b[0], hn::Mul(hn::Set(di, g.blocks.x),
                               hn::Add(b[1], hn::Mul(hn::Set(di, g.blocks.y), b[2]))));
}

// blockExit lane by lane: per axis the face the ray leaves by, selected before the one divide
// (blockExit divides only on the face its test picks), tExit = min(tExit, (face - uO) / uD) as
// std::min keeps it ((x < tExit) ? x : tExit). An axis with uD neither > 0 nor < 0 (0, NaN) is
// left out, as blockExit's two tests leave it out.
HWY_INLINE VF blockExitV(DF d, const EmptySpaceGrid& g, const VI b[3], const VF uO[3],
                         const VF uD[3]) {
  const DI di;
  const VI size = hn::Set(di, g.blockSize);
  VF tExit = hn::Set(d, kFarBlockFace);
  for (int a = 0; a < 3; ++a) {
    const VF lo = hn::IfThenElse(hn::RebindMask(d, b[a] == hn::Zero(di)),
                                 hn::Set(d, -kFarBlockFace), hn::ConvertTo(d, hn::Mul(b[a], size)));
    const VF hi = hn::IfThenElse(hn::RebindMask(d, b[a] == hn::Set(di, g.blocks[a] - 1)),
                                 hn::Set(d, kFarBlockFace),
                                 hn::ConvertTo(d, hn::Mul(hn::Add(b[a], hn::Set(di, 1)), size)));
    const MF up = uD[a] > hn::Zero(d), down = uD[a] < hn::Zero(d);
    const VF toFace = hn::Div(hn::Sub(hn::IfThenElse(up, hi, lo), uO[a]), uD[a]);
    tExit = hn::IfThenElse(hn::And(hn::Or(up, down), toFace < tExit), toFace, tExit);
  }
  return tExit;
}

// firstSampleAfter(tWorld, tStart, dt)'s quotient ceil((tWorld - tStart) / dt) on every lane;
// `converts` marks the lanes where it lies in the int range, so that ConvertTo gives the
// scalar conversion's int. The other lanes (a ray that never leaves the border blocks) convert
// as the scalar conversion does only lane by lane.
HWY_INLINE VF samplesAfterV(DF d, VF tWorld, VF tStart, Real dt, MF& converts) {
  const VF after = hn::Ceil(hn::Div(hn::Sub(tWorld, tStart), hn::Set(d, dt)));
  converts = convertsToIntV(d, after);
  return after;
}

// The lanes' rays: arrays indexed by lane, loaded into vectors each step. A lane without a ray
// has i = n = 0.
struct Lanes {
  HWY_ALIGN float ox[kMaxLanes], oy[kMaxLanes], oz[kMaxLanes];
  HWY_ALIGN float dx[kMaxLanes], dy[kMaxLanes], dz[kMaxLanes];
  HWY_ALIGN float t0[kMaxLanes];
  HWY_ALIGN float uO[3][kMaxLanes], uD[3][kMaxLanes];  // the ray in texel coordinates
  HWY_ALIGN int32_t i[kMaxLanes], n[kMaxLanes];
  HWY_ALIGN int32_t needsFirst[kMaxLanes];  // -1 while the ray has no shaded sample yet
  HWY_ALIGN float dst[4][kMaxLanes];
  HWY_ALIGN int32_t ray[kMaxLanes];
  // Samples the lane's ray has jumped so far, added to the counters when the ray ends (at most
  // n, an int): one vector add a jump instead of a sum across the lanes.
  HWY_ALIGN int32_t skipped[kMaxLanes];
  // Pre-integration: the field value at the next sample (RayMarch::front), and -1 where the
  // lane holds it (RayMarch::haveFront).
  HWY_ALIGN float front[kMaxLanes];
  HWY_ALIGN int32_t haveFront[kMaxLanes];
};

// Shaded samples waiting for Phong's gradient and shading (Batch::enqueueShading): a step
// shades about half its lanes, the queue shades full vectors. Each entry keeps what the
// shading and the colour's compositing need: the ray, its compositing weight w = (1 - a) alpha,
// the albedo, the texture position, the ray direction and the shadow factor.
struct ShadeQueue {
  static constexpr int kCapacity = 2 * kMaxLanes;  // a full vector and a step's lanes
  HWY_ALIGN float w[kCapacity] = {}, albedo[3][kCapacity] = {}, tc[3][kCapacity] = {};
  HWY_ALIGN float dir[3][kCapacity] = {}, shadow[kCapacity] = {};
  HWY_ALIGN int32_t ray[kCapacity] = {};
  int count = 0;
};

// A sample's values, stored lane by lane for the scalar work on some lanes.
struct LaneSample {
  HWY_ALIGN float t[kMaxLanes], p[3][kMaxLanes], tc[3][kMaxLanes];
  HWY_ALIGN float rgba[4][kMaxLanes], alpha[kMaxLanes];
  HWY_ALIGN int32_t blockIndex[kMaxLanes];
  HWY_ALIGN float shadow[kMaxLanes];
};

class Batch {
 public:
  Batch(const RaycastSetup& s, RayMarch* rays, int count, RayCounters& counters,
        const ShadowCallback& shadow)
      : s_(s),
        rays_(rays),
        count_(count),
        counters_(counters),
        shadow_(shadow),
        laneShading_(laneShadingOf(s)) {}

  void run() {
    const int lanes = int(hn::Lanes(d_));
    for (int l = 0; l < lanes; ++l) take(l);
    while (step()) {
      // The lanes whose ray has ended (i >= n; a lane without a ray has i = n = 0 and ray -1).
      const MF ended =
          hn::RebindMask(d_, hn::AndNot(hn::Load(di_, L_.ray) < hn::Zero(di_),
                                        hn::Not(hn::Load(di_, L_.i) < hn::Load(di_, L_.n))));
      if (hn::AllFalse(d_, ended)) continue;
      forEachLane(laneBits(d_, ended), [&](int l) {
        give(l);
        take(l);
      });
    }
    if (Q_.count > 0) flushShading(Q_.count);
  }

 private:
  // Lane l takes the next ray with samples (a ray without any is finished as beginRay left it).
  void take(int l) {
    while (next_ < count_ && rays_[next_].n <= 0) ++next_;
    if (next_ >= count_) {
      L_.ray[l] = -1;
      L_.i[l] = L_.n[l] = 0;
      L_.ox[l] = L_.oy[l] = L_.oz[l] = L_.dx[l] = L_.dy[l] = L_.dz[l] = L_.t0[l] = 0;
      for (int a = 0; a < 3; ++a) L_.uO[a][l] = L_.uD[a][l] = 0;
      L_.needsFirst[l] = 0;
      L_.skipped[l] = 0;
      L_.front[l] = 0;
      L_.haveFront[l] = 0;
      for (auto& c : L_.dst) c[l] = 0;
      return;
    }
    const RayMarch& r = rays_[next_];
    L_.ray[l] = next_++;
    L_.ox[l] = r.originWorld.x, L_.oy[l] = r.originWorld.y, L_.oz[l] = r.originWorld.z;
    L_.dx[l] = r.dirWorld.x, L_.dy[l] = r.dirWorld.y, L_.dz[l] = r.dirWorld.z;
    L_.t0[l] = r.tEntry;
    for (int a = 0; a < 3; ++a) {
      L_.uO[a][l] = r.uO[a];
      L_.uD[a][l] = r.uD[a];
    }
    L_.needsFirst[l] = r.out.depth < 0 ? -1 : 0;
    L_.i[l] = r.i;
    L_.n[l] = r.n;
    L_.skipped[l] = 0;
    L_.front[l] = r.front;
    L_.haveFront[l] = r.haveFront ? -1 : 0;
    for (int c = 0; c < 4; ++c) L_.dst[c][l] = r.dst[c];
  }

  // Lane l's ray has ended: its state goes back to its RayMarch.
  void give(int l) {
    RayMarch& r = rays_[L_.ray[l]];
    r.i = L_.i[l];
    r.n = L_.n[l];
    counters_.skipped += uint64_t(L_.skipped[l]);
    r.front = L_.front[l];
    r.haveFront = L_.haveFront[l] != 0;
    // With queued shading the colour is composited into r.dst itself (flushShading).
    if (laneShading_ != LaneShading::Phong)
      for (int c = 0; c < 3; ++c) r.dst[c] = L_.dst[c][l];
    r.dst.a = L_.dst[3][l];
    L_.ray[l] = -1;
  }

  // One sample (or one jump) on every lane with a ray; false once no lane has one.
  bool step() {
    const VI i = hn::Load(di_, L_.i);
    const MF active = hn::RebindMask(d_, i < hn::Load(di_, L_.n));
    if (hn::AllFalse(d_, active)) return false;
    // Step 2: t0 + i dt and the sample's world and texture position, as samplePosition and
    // texFromWorld.
    VF p[3], tc[3];
    const VF t = samplePositionV(i, p, tc);
    MF evaluate = active;
    if (s_.skip) evaluate = hn::AndNot(jumpEmptyBlocks(active, tc), active);
    hn::Store(hn::IfThenElse(hn::RebindMask(di_, evaluate), hn::Add(i, hn::Set(di_, 1)),
                             hn::Load(di_, L_.i)),
              di_, L_.i);
    if (hn::AllFalse(d_, evaluate)) return true;
    // Step 3: field value and transfer function (or the segment's pre-integrated values).
    counters_.evaluated += hn::CountTrue(d_, evaluate);
    VF rgba[4], alpha;
    MF shaded;
    if (s_.preint.texels) {
      classifySegmentsV(evaluate, i, tc, rgba);
      alpha = rgba[3];
      shaded = hn::And(evaluate, alpha > hn::Zero(d_));
      if (hn::AllFalse(d_, shaded)) return true;
      // The pre-integrated table holds premultiplied colour: its mean colour is what is lit.
      for (int c = 0; c < 3; ++c) rgba[c] = hn::Div(rgba[c], alpha);
    } else {
      VF intensity = sampleVolumeV(d_, s_.volume, tc[0], tc[1], tc[2]);
      sampleTransferV(d_, s_.transfer, intensity, rgba);
      // Step 4: opacity correction; only lanes with alpha > 0 after it are shaded.
      const MF visible = hn::And(evaluate, rgba[3] > hn::Zero(d_));
      if (hn::AllFalse(d_, visible)) return true;
      alpha = correctOpacityV(d_, rgba[3], s_.stepRatio);
      shaded = hn::And(visible, alpha > hn::Zero(d_));
      if (hn::AllFalse(d_, shaded)) return true;
    }
    // What the lane-by-lane work reads: the position (shadows, first samples), and for the
    // scalar shading also the texture position, colour and alpha.
    hn::Store(t, d_, S_.t);
    for (int a = 0; a < 3; ++a) hn::Store(p[a], d_, S_.p[a]);
    if (laneShading_ == LaneShading::Scalar) {
      for (int a = 0; a < 3; ++a) hn::Store(tc[a], d_, S_.tc[a]);
      for (int c = 0; c < 4; ++c) hn::Store(rgba[c], d_, S_.rgba[c]);
      hn::Store(alpha, d_, S_.alpha);
    }
    const uint32_t bits = laneBits(d_, shaded);
    // Step 5: the shadow factor of every shaded lane, then the shading.
    if (shadow_.lanes.unshadowed) {
      hn::Store(set(Real(1)), d_, S_.shadow);
      recordUnshadowed(shaded);
    } else if (shadow_.lanes.plainFeeler) {
      feelersV(bits);
    } else if (shadow_.lanes.plainDeepMap) {
      deepMapLookupsV(shaded, bits);
    } else {
      forEachLane(bits, [&](int l) { S_.shadow[l] = shadowOfLane(l); });
    }
    if (laneShading_ == LaneShading::Scalar) {
      forEachLane(bits, [&](int l) { shadeLane(l); });
      return true;
    }
    if (laneShading_ == LaneShading::Phong) {
      enqueueShading(shaded, compositeAlphaV(shaded, alpha), rgba, tc);
      return true;
    }
    compositeV(shaded, rgba, alpha);  // the albedo itself
    return true;
  }

  // samplePosition(index) and texFromWorld on every lane: t0 + index dt (returned), the world
  // position (p) and the texture position (tc).
  VF samplePositionV(VI index, VF p[3], VF tc[3]) const {
    const VF t = hn::Add(hn::Load(d_, L_.t0), hn::Mul(hn::ConvertTo(d_, index), set(s_.stepWorld)));
    p[0] = hn::Add(hn::Load(d_, L_.ox), hn::Mul(t, hn::Load(d_, L_.dx)));
    p[1] = hn::Add(hn::Load(d_, L_.oy), hn::Mul(t, hn::Load(d_, L_.dy)));
    p[2] = hn::Add(hn::Load(d_, L_.oz), hn::Mul(t, hn::Load(d_, L_.dz)));
    for (int a = 0; a < 3; ++a)
      tc[a] = hn::Mul(hn::Sub(p[a], set(s_.boxMinWorld[a])), set(s_.invExtentWorld[a]));
    return t;
  }

  // classifySegment on the evaluated lanes: the segment from sample i to i + 1, its front field
  // value the lane's kept one (or fetched at sample i where it holds none), its back fetched at
  // sample i + 1 and kept as the next front; rgba from the pre-integrated table.
  void classifySegmentsV(MF evaluate, VI i, const VF tc[3], VF rgba[4]) {
    const VF kept = hn::Load(d_, L_.front);
    const MF have = hn::RebindMask(d_, hn::Load(di_, L_.haveFront) != hn::Zero(di_));
    VF front = kept;
    if (!hn::AllTrue(d_, hn::Or(have, hn::Not(evaluate))))
      front = hn::IfThenElse(have, kept, sampleVolumeV(d_, s_.volume, tc[0], tc[1], tc[2]));
    VF pBack[3], tcBack[3];
    samplePositionV(hn::Add(i, hn::Set(di_, 1)), pBack, tcBack);
    const VF back = sampleVolumeV(d_, s_.volume, tcBack[0], tcBack[1], tcBack[2]);
    hn::Store(hn::IfThenElse(evaluate, back, kept), d_, L_.front);
    hn::Store(hn::IfThenElse(hn::RebindMask(di_, evaluate), hn::Set(di_, -1),
                             hn::Load(di_, L_.haveFront)),
              di_, L_.haveFront);
    samplePreintegratedV(d_, s_.preint, front, back, rgba);
  }

  // Phong's shading of the shaded lanes, queued: alpha and early termination are composited
  // now (compositeAlphaV: they need only alpha), the colour w * c once a full vector waits.
  void enqueueShading(MF shaded, VF w, const VF rgba[4], const VF tc[3]) {
    const int at = Q_.count;
    auto put = [&](float* queue, VF v)
                   HWY_ATTR { hn::StoreU(hn::Compress(v, shaded), d_, queue + at); };
    put(Q_.w, w);
    for (int a = 0; a < 3; ++a) {
      put(Q_.albedo[a], rgba[a]);
      put(Q_.tc[a], tc[a]);
    }
    put(Q_.dir[0], hn::Load(d_, L_.dx));
    put(Q_.dir[1], hn::Load(d_, L_.dy));
    put(Q_.dir[2], hn::Load(d_, L_.dz));
    put(Q_.shadow, hn::Load(d_, S_.shadow));
    hn::StoreU(hn::Compress(hn::Load(di_, L_.ray), hn::RebindMask(di_, shaded)), di_, Q_.ray + at);
    Q_.count += int(hn::CountTrue(d_, shaded));
    if (Q_.count >= int(hn::Lanes(d_))) flushShading(int(hn::Lanes(d_)));
  }

  // The queue's first `entries` (at most a vector) shaded: gradient, Phong, and w * colour added
  // to each entry's ray in queue order, which is each ray's sample order, so every ray's sums
  // are compositeFrontToBack's. The entries left move to the front.
  void flushShading(int entries) {
    VF tc[3], albedo[4], dir[3], g[3], color[3];
    for (int a = 0; a < 3; ++a) {
      tc[a] = hn::Load(d_, Q_.tc[a]);
      albedo[a] = hn::Load(d_, Q_.albedo[a]);
      dir[a] = hn::Load(d_, Q_.dir[a]);
    }
    gradientWorldV(d_, s_.volume, tc, s_.spacingWorld, g);
    shadePhongV(albedo, g, dir, hn::Load(d_, Q_.shadow), color);
    HWY_ALIGN float contribution[3][kMaxLanes];
    const VF w = hn::Load(d_, Q_.w);
    for (int c = 0; c < 3; ++c) hn::Store(hn::Mul(w, color[c]), d_, contribution[c]);
    for (int e = 0; e < entries; ++e) {
      RayMarch& r = rays_[Q_.ray[e]];
      for (int c = 0; c < 3; ++c) r.dst[c] = r.dst[c] + contribution[c][e];
    }
    Q_.count -= entries;
    if (Q_.count == 0) return;
    const size_t lanes = hn::Lanes(d_);  // entries < lanes only at the last flush, which empties
    auto move = [&](float* queue) HWY_ATTR { hn::Store(hn::LoadU(d_, queue + lanes), d_, queue); };
    move(Q_.w);
    for (int a = 0; a < 3; ++a) {
      move(Q_.albedo[a]);
      move(Q_.tc[a]);
      move(Q_.dir[a]);
    }
    move(Q_.shadow);
    hn::Store(hn::LoadU(di_, Q_.ray + lanes), di_, Q_.ray);
  }

  // How the lanes shade: Phong of a directional light and the albedo-only models in vectors,
  // the rest (single scattering, point lights) lane by lane through shadeSample.
  enum class LaneShading { Albedo, Phong, Scalar };
  static LaneShading laneShadingOf(const RaycastSetup& s) {
    if (!s.phong.enabled || s.phong.model == ShadingModel::EmissionAbsorption)
      return LaneShading::Albedo;
    if (s.phong.model == ShadingModel::Phong && s.light.directional) return LaneShading::Phong;
    return LaneShading::Scalar;
  }

  // Step 5's shadow factor for lane l (a shaded sample), and the ray's first-sample channels
  // when it is the first: marchStep's bookkeeping, lane by lane.
  Real shadowOfLane(int l) {
    const vec3 pWorld(S_.p[0][l], S_.p[1][l], S_.p[2][l]);
    int layers = 0;
    const bool first = L_.needsFirst[l] != 0;
    // The call writes `layers`: sequenced before recordShadow reads it.
    const Real shadowFactor = shadow_(pWorld, first ? &layers : nullptr);
    return recordShadow(l, shadowFactor, layers);
  }

  // Lane l's shaded sample with its shadow factor: counted, and the ray's first-sample channels
  // when it is the first.
  Real recordShadow(int l, Real shadowFactor, int layers) {
    ++counters_.shaded;
    if (L_.needsFirst[l]) recordFirst(l, shadowFactor, layers);
    return shadowFactor;
  }

  // Lane l's shaded sample is its ray's first: its channels.
  void recordFirst(int l, Real shadowFactor, int layers) {
    RayMarch& r = rays_[L_.ray[l]];
    r.out.depth = S_.t[l];
    r.out.shadowFirst = shadowFactor;
    r.out.layersFirst = Real(layers);
    r.out.firstWorld = vec3(S_.p[0][l], S_.p[1][l], S_.p[2][l]);
    L_.needsFirst[l] = 0;
  }

  // recordShadow of every shaded lane for a technique without shadows (S = 1, no layers): the
  // count in one step, the first-sample channels on the lanes whose ray has none yet.
  void recordUnshadowed(MF shaded) {
    counters_.shaded += hn::CountTrue(d_, shaded);
    const MF firsts =
        hn::And(shaded, hn::RebindMask(d_, hn::Load(di_, L_.needsFirst) != hn::Zero(di_)));
    if (hn::AllFalse(d_, firsts)) return;
    forEachLane(laneBits(d_, firsts), [&](int l) { recordFirst(l, Real(1), 0); });
  }

  // The feelers of the shaded lanes (`bits`) at once, for PlainFeeler: shadowRayTransmittance's
  // bits on every lane. Step 1 per lane through the scalar kernels (the light path, the first
  // sample and the count, the texel-space ray the jumps use); step 2 in vectors, each lane
  // leaving the loop where the scalar loop ends it (past its last sample, at the stop depth, or
  // at an opaque sample, S = 0); a lane in an empty block jumps as the scalar loop jumps.
  void feelersV(uint32_t bits) {
    const FeelerSetup& f = *shadow_.lanes.plainFeeler->feeler;
    const LightSpace& ls = *shadow_.lanes.plainFeeler->lightSpace;
    const int lanes = int(hn::Lanes(d_));
    HWY_ALIGN float dir[3][kMaxLanes] = {}, first[kMaxLanes] = {};
    // A lane without a shaded sample has j = 1 > n = 0: never active.
    HWY_ALIGN int32_t j[kMaxLanes], n[kMaxLanes] = {};
    HWY_ALIGN float uO[3][kMaxLanes] = {}, uD[3][kMaxLanes] = {};  // texel-space rays
    // Step 1: the light path from each shaded lane's sample.
    for (int l = 0; l < lanes; ++l) {
      j[l] = 1;
      if (!(bits >> l & 1)) continue;
      const vec3 pWorld(S_.p[0][l], S_.p[1][l], S_.p[2][l]);
      vec3 dirWorld;
      Real startWorld, lengthWorld;
      ls.lightPath(s_, pWorld, dirWorld, startWorld, lengthWorld);
      first[l] = feelerFirst(f, startWorld);
      n[l] = feelerSampleCount(f, first[l], lengthWorld);
      for (int a = 0; a < 3; ++a) dir[a][l] = dirWorld[a];
      const vec3 uOl = s_.texFromWorld(pWorld) * s_.dimsReal - Real(0.5);
      const vec3 uDl = dirWorld * s_.invExtentWorld * s_.dimsReal;
      for (int a = 0; a < 3; ++a) {
        uO[a][l] = uOl[a];
        uD[a][l] = uDl[a];
      }
    }
    // Step 2: accumulate optical depth; stop when nothing is left or at the stop depth.
    VF p[3], dv[3];
    FeelerRays rays;
    for (int a = 0; a < 3; ++a) {
      p[a] = hn::Load(d_, S_.p[a]);
      dv[a] = hn::Load(d_, dir[a]);
      rays.uO[a] = hn::Load(d_, uO[a]);
      rays.uD[a] = hn::Load(d_, uD[a]);
    }
    const VF firstV = hn::Load(d_, first), stop = set(f.stopDepthLog2);
    const VI nV = hn::Load(di_, n), one = hn::Set(di_, 1);
    VF depth = hn::Zero(d_);
    MF opaque = hn::FirstN(d_, 0);
    uint64_t jumped = 0;
    for (;;) {
      const VI jV = hn::Load(di_, j);
      const MF active =
          hn::AndNot(opaque, hn::And(hn::RebindMask(d_, hn::Not(jV > nV)), depth < stop));
      if (hn::AllFalse(d_, active)) break;
      const VF t = hn::Add(firstV, hn::Mul(hn::ConvertTo(d_, hn::Sub(jV, one)), set(f.stepWorld)));
      VF tc[3];
      for (int a = 0; a < 3; ++a)
        tc[a] = hn::Mul(hn::Sub(hn::Add(p[a], hn::Mul(t, dv[a])), set(s_.boxMinWorld[a])),
                        set(s_.invExtentWorld[a]));
      MF evaluate = active;
      if (f.skip)
        evaluate = hn::AndNot(
            jumpFeelers(*f.skip, active, tc, firstV, rays, n, j, f.stepWorld, jumped), active);
      if (hn::AllFalse(d_, evaluate)) continue;
      const VF a = sampleTransferChannelV(d_, s_.transfer,
                                          sampleVolumeV(d_, s_.volume, tc[0], tc[1], tc[2]), 3);
      const MF opaqueHere = hn::And(evaluate, a >= set(Real(1)));
      opaque = hn::Or(opaque, opaqueHere);
      const MF absorbs = hn::AndNot(opaqueHere, hn::And(evaluate, a > hn::Zero(d_)));
      depth = hn::IfThenElse(absorbs, hn::Add(depth, opticalDepthLog2V(d_, a, set(f.stepRatio))),
                             depth);
      hn::Store(hn::IfThenElse(hn::RebindMask(di_, evaluate), hn::Add(jV, one), hn::Load(di_, j)),
                di_, j);
    }
    countFeelerSkips(f, jumped);
    // Step 3: the transmittance of the whole path (0 for a lane that met an opaque sample).
    HWY_ALIGN float shadow[kMaxLanes];
    hn::Store(hn::IfThenElse(opaque, hn::Zero(d_), transmittanceOfDepthV(d_, depth)), d_, shadow);
    forEachLane(bits, [&](int l) { S_.shadow[l] = recordShadow(l, shadow[l], 0); });
  }

  // deepShadowLookup of a directional light on every shaded lane (`bits`), for PlainDeepMap, in
  // its operation order: step 1's texel from mapFromWorld, step 2's polyline walked one vertex
  // a round on every lane still searching (deepShadowAlpha's tests, the first vertex, the
  // segments, the last vertex), S = 1 - alpha with the texel's count as the first sample's
  // layers. A lane whose map coordinate lies outside the int range takes the callable.
  void deepMapLookupsV(MF shaded, uint32_t bits) {
    const PlainDeepMap& m = *shadow_.lanes.plainDeepMap;
    const DeepShadowMap& map = *m.map;
    const LightSpace& ls = *m.lightSpace;
    // Step 1: the texel containing the point (mapFromWorld, directional).
    VF q[3], right[3], up[3], forward[3];
    for (int a = 0; a < 3; ++a) {
      q[a] = hn::Sub(hn::Load(d_, S_.p[a]), set(ls.centreWorld[a]));
      right[a] = set(ls.rightWorld[a]);
      up[a] = set(ls.upWorld[a]);
      forward[a] = set(ls.forwardWorld[a]);
    }
    auto mapCoordinate = [&](const VF axis[3], int size) HWY_ATTR {
      const VF ndc = hn::Div(dotV(q, axis), set(ls.radius));
      return hn::Mul(hn::Add(hn::Mul(ndc, set(Real(0.5))), set(Real(0.5))), set(Real(size)));
    };
    const VF fx = hn::Floor(mapCoordinate(right, map.res.x));
    const VF fy = hn::Floor(mapCoordinate(up, map.res.y));
    const MF inLanes = hn::And(shaded, hn::And(convertsToIntV(d_, fx), convertsToIntV(d_, fy)));
    auto texelIndex = [&](VF v, int size) HWY_ATTR {
      return clampV(hn::ConvertTo(di_, hn::IfThenElseZero(inLanes, v)), hn::Zero(di_),
                    hn::Set(di_, size - 1));
    };
    const VI texel = hn::Add(hn::Mul(texelIndex(fy, map.res.y), hn::Set(di_, map.res.x)),
                             texelIndex(fx, map.res.x));
    // Step 2: the polyline at the point's light distance (lightDistance - bias).
    const VI count = hn::GatherIndex(di_, map.countWords.data(), texel);
    const VF dist = hn::Sub(hn::Add(dotV(q, forward), set(ls.radius)), set(m.biasWorld));
    const float* vertices = &map.vertices[0].x;  // (light distance, alpha) pairs
    const VI first = hn::Mul(texel, hn::Set(di_, 2 * map.layers));
    auto vertexX = [&](VI k) HWY_ATTR {
      return hn::GatherIndex(d_, vertices, hn::Add(first, hn::Add(k, k)));
    };
    auto vertexY = [&](VI k) HWY_ATTR {
      return hn::GatherIndex(d_, vertices, hn::Add(first, hn::Add(hn::Add(k, k), hn::Set(di_, 1))));
    };
    const VI zero = hn::Zero(di_), one = hn::Set(di_, 1);
    const MF empty = hn::RebindMask(d_, count == zero);
    VF prevX = vertexX(zero), prevY = vertexY(zero);  // vertex k - 1 of each searching lane
    const MF beforeFirst = hn::AndNot(empty, dist <= prevX);
    VF alpha = hn::IfThenElse(beforeFirst, prevY, hn::Zero(d_));
    MF searching = hn::AndNot(hn::Or(empty, beforeFirst), inLanes);
    for (VI k = one;; k = hn::Add(k, one)) {
      // A lane past its last vertex without a segment: the last vertex's alpha.
      const MF inPolyline = hn::RebindMask(d_, k < count);
      alpha = hn::IfThenElse(hn::AndNot(inPolyline, searching), prevY, alpha);
      searching = hn::And(searching, inPolyline);
      if (hn::AllFalse(d_, searching)) break;
      const VF x = vertexX(k), y = vertexY(k);
      const MF inSegment = hn::And(searching, dist < x);
      const VF w = hn::Div(hn::Sub(dist, prevX), hn::Sub(x, prevX));
      alpha = hn::IfThenElse(inSegment, lerpV(prevY, y, w), alpha);
      searching = hn::AndNot(inSegment, searching);
      prevX = hn::IfThenElse(searching, x, prevX);
      prevY = hn::IfThenElse(searching, y, prevY);
    }
    HWY_ALIGN float shadow[kMaxLanes];
    HWY_ALIGN int32_t layers[kMaxLanes];
    hn::Store(hn::Sub(set(Real(1)), alpha), d_, shadow);
    hn::Store(count, di_, layers);
    const uint32_t inLaneBits = laneBits(d_, inLanes);
    forEachLane(bits, [&](int l) {
      S_.shadow[l] = inLaneBits >> l & 1 ? recordShadow(l, shadow[l], layers[l]) : shadowOfLane(l);
    });
  }

  // The feelers' rays in texel coordinates, u(t) = uO + t uD (blockExit's), one lane each.
  struct FeelerRays {
    VF uO[3], uD[3];
  };

  // The feelers' empty-block test (shadowRayTransmittance's): every active lane whose sample j
  // lies in an empty block moves j past the block's exit (at least one sample, at most n + 1),
  // its jumped samples added to `jumped`. The exit and the sample after it are computed in
  // lanes (blockExitV, samplesAfterV); a quotient outside the int range goes through the
  // scalar kernels, as in jumpEmptyBlocks. Returns the mask of the lanes that jumped.
  MF jumpFeelers(const EmptySpaceGrid& g, MF active, const VF tc[3], VF firstV,
                 const FeelerRays& rays, const int32_t* n, int32_t* j, Real stepWorld,
                 uint64_t& jumped) {
    VI b[3];
    hn::Store(blockIndexV(d_, g, s_.dimsReal, tc, b), di_, S_.blockIndex);
    const MF jumps = hn::And(active, emptyBlocksV(g, active));
    if (hn::AllFalse(d_, jumps)) return jumps;
    // Sample j' sits at first + (j' - 1) dt: the first one past the block's exit.
    MF fits;
    const VF after =
        samplesAfterV(d_, blockExitV(d_, g, b, rays.uO, rays.uD), firstV, stepWorld, fits);
    const VI one = hn::Set(di_, 1), jV = hn::Load(di_, j);
    const VI next = hn::Min(hn::Max(hn::Add(jV, one), hn::Add(one, hn::ConvertTo(di_, after))),
                            hn::Add(hn::Load(di_, n), one));
    const MF inLanes = hn::And(jumps, fits);
    hn::Store(hn::IfThenElse(hn::RebindMask(di_, inLanes), next, jV), di_, j);
    jumped += uint64_t(hn::GetLane(hn::SumOfLanes(
        di_, hn::IfThenElse(hn::RebindMask(di_, inLanes), hn::Sub(next, jV), hn::Zero(di_)))));
    if (hn::AllTrue(d_, hn::Or(fits, hn::Not(jumps)))) return jumps;
    // The lanes whose quotient does not fit, through the scalar kernels.
    HWY_ALIGN int32_t block[3][kMaxLanes];
    HWY_ALIGN float first[kMaxLanes], uO[3][kMaxLanes], uD[3][kMaxLanes];
    for (int a = 0; a < 3; ++a) {
      hn::Store(b[a], di_, block[a]);
      hn::Store(rays.uO[a], d_, uO[a]);
      hn::Store(rays.uD[a], d_, uD[a]);
    }
    hn::Store(firstV, d_, first);
    forEachLane(laneBits(d_, hn::AndNot(fits, jumps)), [&](int l) {
      const ivec3 bl(block[0][l], block[1][l], block[2][l]);
      const vec3 uOl(uO[0][l], uO[1][l], uO[2][l]), uDl(uD[0][l], uD[1][l], uD[2][l]);
      int next =
          std::max(j[l] + 1, 1 + firstSampleAfter(blockExit(g, bl, uOl, uDl), first[l], stepWorld));
      next = std::min(next, n[l] + 1);
      jumped += uint64_t(next - j[l]);
      j[l] = next;
    });
    return jumps;
  }

  // std::max(v, 0): v itself unless v < 0 (so -0 and NaN stay, as std::max keeps them).
  VF maxZero(VF v) const { return hn::IfThenElse(v < hn::Zero(d_), hn::Zero(d_), v); }

  // (a.x b.x + a.y b.y) + a.z b.z: glm::dot's order.
  static VF dotV(const VF a[3], const VF b[3]) {
    return hn::Add(hn::Add(hn::Mul(a[0], b[0]), hn::Mul(a[1], b[1])), hn::Mul(a[2], b[2]));
  }

  // shadePhong of a directional light, lane by lane, in its operation order.
  // The view direction is -dir (the ray's direction).
  void shadePhongV(const VF albedo[4], const VF g[3], const VF dir[3], VF shadow,
                   VF color[3]) const {
    const PhongParams& ph = s_.phong;
    VF L[3], V[3], n[3], r[3];
    for (int a = 0; a < 3; ++a) {
      L[a] = set(s_.light.toLightWorld[a]);
      V[a] = hn::Neg(dir[a]);
    }
    const VF len = hn::Sqrt(dotV(g, g));
    // A zero toLight (no direction) never has a normal.
    const MF normal = hn::And(len > set(kMinGradientMagnitude), s_.light.toLightWorld != vec3(0)
                                                                    ? hn::FirstN(d_, hn::Lanes(d_))
                                                                    : hn::FirstN(d_, 0));
    for (int a = 0; a < 3; ++a) n[a] = hn::Div(hn::Neg(g[a]), len);
    const VF nL = dotV(n, L);
    const VF twoNL = hn::Mul(set(Real(2)), nL);
    for (int a = 0; a < 3; ++a) r[a] = hn::Sub(hn::Mul(twoNL, n[a]), L[a]);
    const VF nDotL = hn::IfThenElse(normal, maxZero(nL), set(Real(1)));
    const VF rDotV = hn::IfThenElse(normal, maxZero(dotV(r, V)), hn::Zero(d_));
    VF highlight = hn::Zero(d_);
    if (ph.specular > 0) {
      if (ph.shininess == 0) {
        highlight = set(Real(1));  // kernelPow(x, 0) = 1
      } else if (const MF lit = rDotV > hn::Zero(d_); !hn::AllFalse(d_, lit)) {
        // pow where a lane can be non-zero (shadePhong's test), as the scalar kernel skips it.
        const VF pow = exp2V(d_, hn::Mul(set(ph.shininess), log2V(d_, rDotV)));
        highlight = hn::IfThenElse(lit, pow, hn::Zero(d_));
      }
    }
    const VF specular = hn::Mul(set(ph.specular), highlight);
    const VF diffuseK = hn::Mul(set(ph.diffuse), nDotL);
    for (int c = 0; c < 3; ++c) {
      const VF ambient = hn::Mul(set(ph.ambient), albedo[c]);
      const VF diffuse = hn::Mul(diffuseK, albedo[c]);
      const VF lit =
          hn::Mul(hn::Mul(shadow, hn::Add(diffuse, specular)), set(s_.light.radiance[c]));
      color[c] = hn::Add(ambient, lit);
    }
  }

  // Step 6 on the shaded lanes: compositeFrontToBack and early termination.
  void compositeV(MF shaded, const VF color[3], VF alpha) {
    const VF w = compositeAlphaV(shaded, alpha);
    for (int c = 0; c < 3; ++c) {
      const VF dst = hn::Load(d_, L_.dst[c]);
      hn::Store(hn::IfThenElse(shaded, hn::Add(dst, hn::Mul(w, color[c])), dst), d_, L_.dst[c]);
    }
  }

  // compositeFrontToBack's alpha on the shaded lanes, and early termination: returns the
  // sample's weight w = (1 - a) alpha, which its colour is composited with.
  VF compositeAlphaV(MF shaded, VF alpha) {
    const VF a = hn::Load(d_, L_.dst[3]);
    const VF w = hn::Mul(hn::Sub(set(Real(1)), a), alpha);
    const VF a2 = hn::IfThenElse(shaded, hn::Add(a, w), a);
    hn::Store(a2, d_, L_.dst[3]);
    const MF ends = hn::And(shaded, a2 >= set(s_.terminationOpacity));
    hn::Store(hn::IfThenElse(hn::RebindMask(di_, ends), hn::Load(di_, L_.i), hn::Load(di_, L_.n)),
              di_, L_.n);
    return w;
  }

  // The empty-space test of every active lane (blockOf, isEmpty); a lane in an empty block
  // jumps past it as marchStep does, the jump's exit and sample index computed in lanes
  // (blockExitV). Returns the mask of the lanes that jumped.
  MF jumpEmptyBlocks(MF active, const VF tc[3]) {
    const EmptySpaceGrid& g = *s_.skip;
    VI b[3];
    hn::Store(blockIndexV(d_, g, s_.dimsReal, tc, b), di_, S_.blockIndex);
    const MF jumps = hn::And(active, emptyBlocksV(g, active));
    if (hn::AllFalse(d_, jumps)) return jumps;
    // firstSampleAfter(blockExit(...), tEntry, dt), in lanes where the quotient converts.
    VF uO[3], uD[3];
    for (int a = 0; a < 3; ++a) {
      uO[a] = hn::Load(d_, L_.uO[a]);
      uD[a] = hn::Load(d_, L_.uD[a]);
    }
    MF fits;
    const VF after =
        samplesAfterV(d_, blockExitV(d_, g, b, uO, uD), hn::Load(d_, L_.t0), s_.stepWorld, fits);
    const VI i = hn::Load(di_, L_.i), n = hn::Load(di_, L_.n);
    VI next = hn::Max(hn::Add(i, hn::Set(di_, 1)), hn::ConvertTo(di_, after));
    MF moves = jumps;
    if (s_.preint.texels) {
      // A segment reaches one step on: the block's last one ends outside it and is evaluated,
      // and a lane whose jump lands back on i is evaluated instead (marchStep's next > i).
      next = hn::Sub(next, hn::Set(di_, 1));
      moves = hn::AndNot(hn::AndNot(hn::RebindMask(d_, next > i), fits), jumps);
    }
    next = hn::Min(next, n);
    const MF inLanes = hn::And(moves, fits);
    hn::Store(hn::IfThenElse(hn::RebindMask(di_, inLanes), next, i), di_, L_.i);
    hn::Store(hn::Add(hn::Load(di_, L_.skipped), hn::IfThenElse(hn::RebindMask(di_, inLanes),
                                                                hn::Sub(next, i), hn::Zero(di_))),
              di_, L_.skipped);
    if (s_.preint.texels)  // a jump drops the kept front
      hn::Store(
          hn::IfThenElseZero(hn::RebindMask(di_, hn::Not(inLanes)), hn::Load(di_, L_.haveFront)),
          di_, L_.haveFront);
    if (hn::AllTrue(d_, hn::Or(fits, hn::Not(jumps)))) return moves;
    // The lanes whose quotient does not fit, through the scalar kernels.
    HWY_ALIGN int32_t blocks[3][kMaxLanes];
    for (int a = 0; a < 3; ++a) hn::Store(b[a], di_, blocks[a]);
    uint32_t stay = 0;  // lanes whose jump lands back on i (pre-integration): evaluated
    forEachLane(laneBits(d_, hn::AndNot(fits, jumps)), [&](int l) {
      const RayMarch& r = rays_[L_.ray[l]];
      const int iLane = L_.i[l];
      const ivec3 block(blocks[0][l], blocks[1][l], blocks[2][l]);
      int jump = std::max(
          iLane + 1, firstSampleAfter(blockExit(g, block, r.uO, r.uD), r.tEntry, s_.stepWorld));
      if (s_.preint.texels) jump -= 1;
      if (jump <= iLane) {
        stay |= 1u << l;
        return;
      }
      L_.i[l] = std::min(jump, L_.n[l]);
      L_.skipped[l] += L_.i[l] - iLane;
      L_.haveFront[l] = 0;
    });
    if (stay == 0) return moves;
    HWY_ALIGN int32_t stays[kMaxLanes] = {};
    forEachLane(stay, [&](int l) { stays[l] = -1; });
    return hn::AndNot(hn::RebindMask(d_, hn::Load(di_, stays) != hn::Zero(di_)), moves);
  }

  // isEmpty of each lane's block (S_.blockIndex): the flags gathered from the grid's words,
  // or read lane by lane (active lanes only) from a grid without them.
  MF emptyBlocksV(const EmptySpaceGrid& g, MF active) {
    const VI index = hn::Load(di_, S_.blockIndex);
    if (g.hasWords())
      return hn::RebindMask(d_, hn::GatherIndex(di_, g.emptyWords.data(), index) != hn::Zero(di_));
    HWY_ALIGN int32_t empty[kMaxLanes] = {};
    forEachLane(laneBits(d_, active), [&](int l) {
      if (g.empty[size_t(S_.blockIndex[l])]) empty[l] = -1;
    });
    return hn::RebindMask(d_, hn::Load(di_, empty) != hn::Zero(di_));
  }

  // Step 5 and 6 of marchStep for lane l's sample, its shadow factor in S_.shadow: gradient,
  // shading, compositing and early termination, through the scalar kernels.
  void shadeLane(int l) {
    RayMarch& r = rays_[L_.ray[l]];
    const vec3 pWorld(S_.p[0][l], S_.p[1][l], S_.p[2][l]);
    const vec3 texCoord(S_.tc[0][l], S_.tc[1][l], S_.tc[2][l]);
    const Real shadowFactor = S_.shadow[l];
    const vec3 gradient =
        needsGradient(s_.phong) ? gradientWorld(s_.volume, texCoord, s_.spacingWorld) : vec3(0);
    const vec3 albedo(S_.rgba[0][l], S_.rgba[1][l], S_.rgba[2][l]);
    const vec3 color = shadeSample(s_.phong, albedo, gradient, s_.light.toLight(pWorld),
                                   -r.dirWorld, s_.light.radiance, shadowFactor);
    vec4 dst(L_.dst[0][l], L_.dst[1][l], L_.dst[2][l], L_.dst[3][l]);
    compositeFrontToBack(dst, color, S_.alpha[l]);
    for (int c = 0; c < 4; ++c) L_.dst[c][l] = dst[c];
    if (dst.a >= s_.terminationOpacity) L_.n[l] = L_.i[l];
  }

  VF set(Real v) const { return hn::Set(d_, v); }

  const DF d_;
  const DI di_;
  const RaycastSetup& s_;
  RayMarch* rays_;
  const int count_;
  RayCounters& counters_;
  const ShadowCallback& shadow_;
  const LaneShading laneShading_;
  int next_ = 0;
  Lanes L_;
  LaneSample S_;
  ShadeQueue Q_;
};

void MarchRays(const RaycastSetup& s, RayMarch* rays, int count, RayCounters& counters,
               const ShadowCallback& shadow) {
  Batch(s, rays, count, counters, shadow).run();
}

void LaneKernels(const VolumeTexture& tex, const TransferTexture& tf, vec3 spacingWorld,
                 const std::vector<vec3>& texCoords, const std::vector<Real>& intensity,
                 LaneKernelResults& out) {
  const DF d;
  const size_t lanes = hn::Lanes(d), count = texCoords.size();
  out.intensity.resize(count);
  out.rgba.resize(count);
  out.gradient.resize(count);
  for (size_t first = 0; first < count; first += lanes) {
    // A short last batch repeats its last point in the spare lanes.
    HWY_ALIGN float tc[3][kMaxLanes], in[kMaxLanes], value[kMaxLanes], rgba[4][kMaxLanes],
        g[3][kMaxLanes];
    for (size_t l = 0; l < lanes; ++l) {
      const size_t k = std::min(first + l, count - 1);
      for (int a = 0; a < 3; ++a) tc[a][l] = texCoords[k][a];
      in[l] = intensity[k];
    }
    const VF tcV[3] = {hn::Load(d, tc[0]), hn::Load(d, tc[1]), hn::Load(d, tc[2])};
    hn::Store(sampleVolumeV(d, tex, tcV[0], tcV[1], tcV[2]), d, value);
    VF rgbaV[4], gV[3];
    sampleTransferV(d, tf, hn::Load(d, in), rgbaV);
    gradientWorldV(d, tex, tcV, spacingWorld, gV);
    for (int c = 0; c < 4; ++c) hn::Store(rgbaV[c], d, rgba[c]);
    for (int a = 0; a < 3; ++a) hn::Store(gV[a], d, g[a]);
    for (size_t l = 0; l < lanes && first + l < count; ++l) {
      out.intensity[first + l] = value[l];
      out.rgba[first + l] = vec4(rgba[0][l], rgba[1][l], rgba[2][l], rgba[3][l]);
      out.gradient[first + l] = vec3(g[0][l], g[1][l], g[2][l]);
    }
  }
}

void LaneJumps(const EmptySpaceGrid& g, const std::vector<ivec3>& blocks,
               const std::vector<vec3>& uO, const std::vector<vec3>& uD,
               const std::vector<Real>& tStart, Real dt, LaneJumpResults& out) {
  const DF d;
  const DI di;
  const size_t lanes = hn::Lanes(d), count = blocks.size();
  out.exit.resize(count);
  out.sampleAfter.resize(count);
  out.converts.resize(count);
  for (size_t first = 0; first < count; first += lanes) {
    // A short last batch repeats its last case in the spare lanes.
    HWY_ALIGN int32_t b[3][kMaxLanes], after[kMaxLanes], converts[kMaxLanes];
    HWY_ALIGN float o[3][kMaxLanes], dir[3][kMaxLanes], t[kMaxLanes], exit[kMaxLanes];
    for (size_t l = 0; l < lanes; ++l) {
      const size_t k = std::min(first + l, count - 1);
      for (int a = 0; a < 3; ++a) {
        b[a][l] = blocks[k][a];
        o[a][l] = uO[k][a];
        dir[a][l] = uD[k][a];
      }
      t[l] = tStart[k];
    }
    VI bV[3];
    VF oV[3], dV[3];
    for (int a = 0; a < 3; ++a) {
      bV[a] = hn::Load(di, b[a]);
      oV[a] = hn::Load(d, o[a]);
      dV[a] = hn::Load(d, dir[a]);
    }
    const VF exitV = blockExitV(d, g, bV, oV, dV);
    MF fits;
    const VF afterV = samplesAfterV(d, exitV, hn::Load(d, t), dt, fits);
    hn::Store(exitV, d, exit);
    // Only the lanes that convert are converted (the others' ConvertTo is not the scalar's).
    hn::Store(hn::ConvertTo(di, hn::IfThenElseZero(fits, afterV)), di, after);
    hn::Store(hn::VecFromMask(di, hn::RebindMask(di, fits)), di, converts);
    for (size_t l = 0; l < lanes && first + l < count; ++l) {
      out.exit[first + l] = exit[l];
      out.sampleAfter[first + l] = after[l];
      out.converts[first + l] = converts[l] != 0;
    }
  }
}

void LaneOpacity(const std::vector<Real>& alphas, Real stepRatio, std::vector<Real>& corrected,
                 std::vector<Real>& log2) {
  const DF d;
  const size_t lanes = hn::Lanes(d), count = alphas.size();
  corrected.resize(count);
  log2.resize(count);
  for (size_t first = 0; first < count; first += lanes) {
    HWY_ALIGN float a[kMaxLanes], c[kMaxLanes], l2[kMaxLanes];
    for (size_t l = 0; l < lanes; ++l) a[l] = alphas[std::min(first + l, count - 1)];
    hn::Store(correctOpacityV(d, hn::Load(d, a), stepRatio), d, c);
    hn::Store(log2V(d, hn::Load(d, a)), d, l2);
    for (size_t l = 0; l < lanes && first + l < count; ++l) {
      corrected[first + l] = c[l];
      log2[first + l] = l2[l];
    }
  }
}

int64_t DispatchedTarget() { return HWY_TARGET; }
int LanesOfTarget() { return int(hn::Lanes(DF())); }

}  // namespace HWY_NAMESPACE
}  // namespace vs
HWY_AFTER_NAMESPACE();
#endif  // !VOLSHADOW_DOUBLE

#if HWY_ONCE
namespace vs {

#ifndef VOLSHADOW_DOUBLE
HWY_EXPORT(MarchRays);
HWY_EXPORT(LaneKernels);
HWY_EXPORT(LaneOpacity);
HWY_EXPORT(LaneJumps);
HWY_EXPORT(DispatchedTarget);
HWY_EXPORT(LanesOfTarget);

// Gather indices are int32 lanes: the stored window must have fewer texels than 2^31.
constexpr int64_t kMaxGatherTexels = int64_t(1) << 31;

std::string simdMarchFallback(int64_t storedTexels) {
  if (storedTexels >= kMaxGatherTexels) return "the stored volume has 2^31 texels or more";
  return {};
}

void marchRaysSimd(const RaycastSetup& s, RayMarch* rays, int count, RayCounters& counters,
                   const ShadowCallback& shadow) {
  HWY_DYNAMIC_DISPATCH(MarchRays)(s, rays, count, counters, shadow);
}

void laneOpacityForTest(const std::vector<Real>& alphas, Real stepRatio,
                        std::vector<Real>& corrected, std::vector<Real>& log2) {
  HWY_DYNAMIC_DISPATCH(LaneOpacity)(alphas, stepRatio, corrected, log2);
}

LaneJumpResults laneJumpsForTest(const EmptySpaceGrid& g, const std::vector<ivec3>& blocks,
                                 const std::vector<vec3>& uO, const std::vector<vec3>& uD,
                                 const std::vector<Real>& tStart, Real dt) {
  LaneJumpResults out;
  HWY_DYNAMIC_DISPATCH(LaneJumps)(g, blocks, uO, uD, tStart, dt, out);
  return out;
}

LaneKernelResults laneKernelsForTest(const VolumeTexture& tex, const TransferTexture& tf,
                                     vec3 spacingWorld, const std::vector<vec3>& texCoords,
                                     const std::vector<Real>& intensity) {
  LaneKernelResults out;
  HWY_DYNAMIC_DISPATCH(LaneKernels)(tex, tf, spacingWorld, texCoords, intensity, out);
  return out;
}

std::string simdTargetName() { return hwy::TargetName(HWY_DYNAMIC_DISPATCH(DispatchedTarget)()); }
int simdLanes() { return HWY_DYNAMIC_DISPATCH(LanesOfTarget)(); }
#else
std::string simdMarchFallback(int64_t) { return "the double build"; }
void marchRaysSimd(const RaycastSetup&, RayMarch*, int, RayCounters&, const ShadowCallback&) {
  throw std::logic_error("marchRaysSimd in the double build (see simdMarchFallback)");
}
LaneKernelResults laneKernelsForTest(const VolumeTexture&, const TransferTexture&, vec3,
                                     const std::vector<vec3>&, const std::vector<Real>&) {
  throw std::logic_error("laneKernelsForTest in the double build");
}
void laneOpacityForTest(const std::vector<Real>&, Real, std::vector<Real>&, std::vector<Real>&) {
  throw std::logic_error("laneOpacityForTest in the double build");
}
LaneJumpResults laneJumpsForTest(const EmptySpaceGrid&, const std::vector<ivec3>&,
                                 const std::vector<vec3>&, const std::vector<vec3>&,
                                 const std::vector<Real>&, Real) {
  throw std::logic_error("laneJumpsForTest in the double build");
}
std::string simdTargetName() { return "none"; }
int simdLanes() { return 1; }
#endif

std::vector<int64_t> simdTargets() { return hwy::SupportedAndGeneratedTargets(); }
std::string simdTargetName(int64_t target) { return hwy::TargetName(target); }
void forceSimdTarget(int64_t target) { hwy::SetSupportedTargetsForTest(target); }

}  // namespace vs
#endif  // HWY_ONCE
