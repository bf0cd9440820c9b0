// The light sweep's cells in SIMD lanes (simd_sweep.h). Compiled once per instruction set by
// Highway's foreach_target, dispatched at run time as simd_march.cpp is; the bitwise rules at
// the top of that file hold here too (the same IEEE operations in the scalar order, no fused
// multiply-add, each branch as both sides and a select). std::min(a, b) is `b < a ? b : a` and
// std::max(a, b) `a < b ? b : a` (glm's min/max the same): they differ from the processor's
// min/max on signed zeros, so they are spelled as those selects.
#include "simd/simd_sweep.h"

#include <algorithm>
#include <stdexcept>

#ifndef HWY_DISABLED_TARGETS
#define HWY_DISABLED_TARGETS (HWY_SSSE3 | HWY_AVX3_DL)
#endif

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "simd/simd_sweep.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include "kernels/simd_kernels.h"  // the shared lane kernels, once per target

#ifndef VOLSHADOW_DOUBLE
HWY_BEFORE_NAMESPACE();
namespace vs {
namespace HWY_NAMESPACE {

HWY_INLINE VF minStd(VF a, VF b) { return hn::IfThenElse(b < a, b, a); }
HWY_INLINE VF maxStd(VF a, VF b) { return hn::IfThenElse(a < b, b, a); }

// shadowCellWorld of each lane's cell, `cell` with its `inner` coordinate first + l in lane l:
// (c + 0.5) / res, then boxMin + that times the extent.
HWY_INLINE void cellPositionsV(DF d, const SweepSetup& w, ivec3 cell, int inner, int first,
                               VF p[3]) {
  const RaycastSetup& s = *w.s;
  const vec3 extent = s.boxMaxWorld - s.boxMinWorld;
  for (int a = 0; a < 3; ++a) {
    const VF c = a == inner ? hn::Iota(d, Real(first)) : hn::Set(d, Real(cell[a]));
    const VF texCoord = hn::Div(hn::Add(c, hn::Set(d, Real(0.5))), hn::Set(d, Real(w.res[a])));
    p[a] = hn::Add(hn::Set(d, s.boxMinWorld[a]), hn::Mul(texCoord, hn::Set(d, extent[a])));
  }
}

// A point light's path per lane through the scalar kernel (its direction differs per lane).
HWY_INLINE VF pointLightPathsV(DF d, const SweepSetup& w, const VF p[3], MF valid, VF dir[3]) {
  HWY_ALIGN float pl[3][kMaxLanes], dl[3][kMaxLanes], length[kMaxLanes];
  for (int a = 0; a < 3; ++a) hn::Store(p[a], d, pl[a]);
  const uint32_t bits = laneBits(d, valid);
  for (int l = 0; l < int(hn::Lanes(d)); ++l) {
    vec3 dirWorld(0);
    Real startWorld, lengthWorld = Real(0);
    if (bits >> l & 1)
      w.lightSpace.lightPath(*w.s, vec3(pl[0][l], pl[1][l], pl[2][l]), dirWorld, startWorld,
                             lengthWorld);
    for (int a = 0; a < 3; ++a) dl[a][l] = dirWorld[a];
    length[l] = lengthWorld;
  }
  for (int a = 0; a < 3; ++a) dir[a] = hn::Load(d, dl[a]);
  return hn::Load(d, length);
}

// LightSpace::lightPath of each lane: `dir` and the returned path length inside the box (0 in
// the lanes outside `valid`).
HWY_INLINE VF lightPathsV(DF d, const SweepSetup& w, const VF p[3], MF valid, VF dir[3]) {
  if (!w.lightSpace.directional) return pointLightPathsV(d, w, p, valid, dir);
  const RaycastSetup& s = *w.s;
  const vec3 toLight = w.lightSpace.toLightWorld;
  for (int a = 0; a < 3; ++a) dir[a] = hn::Set(d, toLight[a]);
  // intersectBox (common.h) with the light's one direction: its reciprocals, with intersectBox's
  // own guard against a zero component (1e-20, 1e20), are the same in every lane.
  VF tMin[3], tMax[3];
  for (int a = 0; a < 3; ++a) {
    const Real inv = std::abs(toLight[a]) > Real(1e-20) ? Real(1) / toLight[a]
                                                        : std::copysign(Real(1e20), toLight[a]);
    const VF t0 = hn::Mul(hn::Sub(hn::Set(d, s.boxMinWorld[a]), p[a]), hn::Set(d, inv));
    const VF t1 = hn::Mul(hn::Sub(hn::Set(d, s.boxMaxWorld[a]), p[a]), hn::Set(d, inv));
    tMin[a] = minStd(t0, t1);
    tMax[a] = maxStd(t0, t1);
  }
  const VF tNear = maxStd(maxStd(tMin[0], tMin[1]), tMin[2]);
  const VF tFar = minStd(minStd(tMax[0], tMax[1]), tMax[2]);
  const MF hit = hn::And(tFar > tNear, tFar > hn::Zero(d));
  // lightPath's limit (light_space.h's literal): a directional light is 1e30 away.
  const VF length = minStd(maxStd(tFar, hn::Zero(d)), hn::Set(d, Real(1e30)));
  return hn::IfThenElse(hn::And(hit, valid), length, hn::Zero(d));
}

// The floats at `index` lane by lane: one contiguous load where the lanes' indices are
// consecutive (neighbouring cells of a row reading neighbouring texels or cells, as under a
// directional light where the field's grid and the cells' coincide), a gather otherwise. The
// same elements either way, so the same bits; gathers of 16 lanes are slow on this Zen 5.
HWY_INLINE VF loadOrGather(DF d, const float* base, VI index) {
  const DI di;
  const int32_t first = hn::GetLane(index);
  if (hn::AllTrue(di, index == hn::Add(hn::Set(di, first), hn::Iota(di, 0))))
    return hn::LoadU(d, base + first);
  return hn::GatherIndex(d, base, index);
}

// sampleVolume lane by lane (sampleVolumeV) with its eight texel reads by loadOrGather.
HWY_INLINE VF sampleVolumeRowV(DF d, const VolumeTexture& tex, VF tx, VF ty, VF tz) {
  return trilinearV(d, tex, tx, ty, tz,
                    [&](VI index) HWY_ATTR { return loadOrGather(d, tex.texels, index); });
}

// One chunk of a row: up to Lanes(d) consecutive cells, lane l at inner index first + l.
class SweepChunk {
 public:
  SweepChunk(const SweepSetup& w, const int32_t* emptyWords, int index, int outer,
             int upstreamIndex, std::vector<float>& swept, SweepCounts& counts)
      : w_(w),
        s_(*w.s),
        emptyWords_(emptyWords),
        index_(index),
        outer_(outer),
        upstream_(upstreamIndex),
        swept_(swept),
        counts_(counts) {
    const auto axes = sweepRowAxes(w.axis);
    outerAxis_ = axes.first;
    innerAxis_ = axes.second;
    stride_[0] = 1;
    stride_[1] = w.res.x;
    stride_[2] = w.res.x * w.res.y;
  }

  int innerLength() const { return w_.res[innerAxis_]; }

  // Fills the chunk's cells that take a segment; appends the feeler's cells to `feelerCells`.
  void run(int first, int* feelerCells, int& feelers) {
    const int lanes = int(hn::Lanes(d_));
    const MF valid = hn::FirstN(d_, size_t(std::min(lanes, innerLength() - first)));
    ivec3 cell;
    cell[w_.axis] = index_;
    cell[outerAxis_] = outer_;
    cellPositionsV(d_, w_, cell, innerAxis_, first, p_);
    const VF length = lightPathsV(d_, w_, p_, valid, dir_);
    // The distance to the upstream plane along each lane's path.
    const VF h = hn::Div(set(w_.cellWorld), hn::Abs(dir_[w_.axis]));
    const MF feeler = hn::And(valid, length < h);
    const uint32_t feelerBits = laneBits(d_, feeler);
    for (int l = 0; l < lanes; ++l)
      if (feelerBits >> l & 1) feelerCells[feelers++] = first + l;
    const MF segment = hn::AndNot(feeler, valid);
    if (hn::AllFalse(d_, segment)) return;
    const VF up = upstreamValue(h);
    VF t = hn::Mul(up, segmentFactor(segment, h));
    // Denormal products flush to 0 (kSweepSmallestNormal).
    t = hn::IfThenElse(t < set(kSweepSmallestNormal), hn::Zero(d_), t);
    HWY_ALIGN float out[kMaxLanes];
    hn::Store(t, d_, out);
    const uint32_t segmentBits = laneBits(d_, segment);
    size_t k = size_t(index_) * size_t(stride_[w_.axis]) +
               size_t(outer_) * size_t(stride_[outerAxis_]) +
               size_t(first) * size_t(stride_[innerAxis_]);
    for (int l = 0; l < lanes; ++l, k += size_t(stride_[innerAxis_]))
      if (segmentBits >> l & 1) swept_[k] = out[l];
  }

 private:
  // bilinearInSlice at the point one segment up each lane's path, in the upstream slice.
  VF upstreamValue(VF h) {
    const int ab = (w_.axis + 1) % 3, ac = (w_.axis + 2) % 3;
    VF u[3];
    for (int a = 0; a < 3; ++a) {
      const VF upWorld = hn::Add(p_[a], hn::Mul(h, dir_[a]));
      u[a] = hn::Sub(hn::Mul(hn::Sub(upWorld, set(s_.boxMinWorld[a])), set(w_.cellsPerWorld[a])),
                     set(Real(0.5)));
    }
    VI i0[2], i1[2];
    VF f[2];
    const int lateral[2] = {ab, ac};
    for (int k = 0; k < 2; ++k) {
      const int a = lateral[k];
      const VF base = hn::Floor(u[a]);
      f[k] = hn::Sub(u[a], base);
      const VI b = hn::ConvertTo(di_, base);
      const VI lo = hn::Zero(di_), hi = hn::Set(di_, w_.res[a] - 1);
      const VI strideA = hn::Set(di_, stride_[a]);
      i0[k] = hn::Mul(clampV(b, lo, hi), strideA);
      i1[k] = hn::Mul(clampV(hn::Add(b, hn::Set(di_, 1)), lo, hi), strideA);
    }
    const VI slice = hn::Set(di_, upstream_ * stride_[w_.axis]);
    auto at = [&](VI b, VI c) HWY_ATTR {
      return loadOrGather(d_, swept_.data(), hn::Add(slice, hn::Add(b, c)));
    };
    const VF lo = lerpV(at(i0[0], i0[1]), at(i1[0], i0[1]), f[0]);
    const VF hi = lerpV(at(i0[0], i1[1]), at(i1[0], i1[1]), f[0]);
    return lerpV(lo, hi, f[1]);
  }

  // Whether each lane's sample at texture coordinate tc lies in a block of the segment grid.
  MF inSkippedBlock(const VF tc[3]) const {
    const EmptySpaceGrid& g = *w_.segmentGrid();
    VI b[3];
    for (int a = 0; a < 3; ++a) {
      const VF u = hn::Sub(hn::Mul(tc[a], set(s_.dimsReal[a])), set(Real(0.5)));
      b[a] = clampV(hn::ConvertTo(di_, hn::Floor(hn::Mul(u, set(g.invBlockSize)))), hn::Zero(di_),
                    hn::Set(di_, g.blocks[a] - 1));
    }
    const VI block = hn::Add(b[0], hn::Mul(hn::Set(di_, g.blocks.x),
                                           hn::Add(b[1], hn::Mul(hn::Set(di_, g.blocks.y), b[2]))));
    return hn::RebindMask(d_, hn::GatherIndex(di_, emptyWords_, block) != hn::Zero(di_));
  }

  // segmentFactor of each segment lane: n = round(h / step) samples (at least 1) at p + j (h / n)
  // L, the lanes with fewer samples masked off once their j passes n.
  VF segmentFactor(MF segment, VF h) {
    const FeelerSetup& f = w_.feeler;
    const VI n = hn::Max(
        hn::Set(di_, 1),
        hn::ConvertTo(di_, hn::Floor(hn::Add(hn::Div(h, set(f.stepWorld)), set(Real(0.5))))));
    const VF step = hn::Div(h, hn::ConvertTo(d_, n));
    const VF ratio = hn::Mul(set(f.stepRatio), hn::Div(step, set(f.stepWorld)));
    HWY_ALIGN int32_t nLanes[kMaxLanes];
    hn::Store(hn::IfThenElseZero(hn::RebindMask(di_, segment), n), di_, nLanes);
    const int maxN = *std::max_element(nLanes, nLanes + hn::Lanes(d_));
    const bool skipping = w_.segmentGrid() != nullptr;
    VI jumped = hn::Zero(di_);
    VF depth = hn::Zero(d_);
    MF stopped = hn::FirstN(d_, 0);  // an opaque sample, alpha >= 1, or (opaque) intensity >= tau
    for (int j = 1; j <= maxN; ++j) {
      // j <= n, as j - 1 < n (Highway 1.0.3 has no integer <=).
      MF live = hn::AndNot(stopped, hn::And(segment, hn::RebindMask(d_, hn::Set(di_, j - 1) < n)));
      if (!w_.opaque) live = hn::And(live, depth < set(kOpaqueDepthLog2));
      if (hn::AllFalse(d_, live)) break;
      const VF t = hn::Mul(set(Real(j)), step);
      VF tc[3];
      for (int a = 0; a < 3; ++a)
        tc[a] = hn::Mul(hn::Sub(hn::Add(p_[a], hn::Mul(t, dir_[a])), set(s_.boxMinWorld[a])),
                        set(s_.invExtentWorld[a]));
      MF evaluate = live;
      if (skipping) {
        const MF empty = hn::And(live, inSkippedBlock(tc));
        jumped = hn::Add(jumped, hn::IfThenElseZero(hn::RebindMask(di_, empty), hn::Set(di_, 1)));
        evaluate = hn::AndNot(empty, live);
        if (hn::AllFalse(d_, evaluate)) continue;
      }
      const VF v = sampleVolumeRowV(d_, s_.volume, tc[0], tc[1], tc[2]);
      if (w_.opaque) {
        stopped = hn::Or(stopped, hn::And(evaluate, v >= set(f.tau)));
        continue;
      }
      const VF alpha = sampleTransferChannelV(d_, s_.transfer, v, 3);
      const MF opaque = hn::And(evaluate, alpha >= set(Real(1)));
      stopped = hn::Or(stopped, opaque);
      const MF adds = hn::And(hn::AndNot(opaque, evaluate), alpha > hn::Zero(d_));
      depth = hn::IfThenElse(adds, hn::Add(depth, opticalDepthLog2V(d_, alpha, ratio)), depth);
    }
    if (skipping) countJumped(segment, jumped, n);
    if (w_.opaque) return hn::IfThenElse(stopped, hn::Zero(d_), set(Real(1)));
    // transmittanceOfDepth, and the one-off factor of depth 0 (w.zeroDepthFactor).
    const VF transmittance =
        hn::IfThenElse(depth < set(kOpaqueDepthLog2), exp2V(d_, hn::Neg(depth)), hn::Zero(d_));
    const VF factor = hn::IfThenElse(depth == hn::Zero(d_), set(w_.zeroDepthFactor), transmittance);
    return hn::IfThenElse(stopped, hn::Zero(d_), factor);
  }

  // SweepCounts::add of each segment lane.
  void countJumped(MF segment, VI jumped, VI n) {
    HWY_ALIGN int32_t j[kMaxLanes], count[kMaxLanes];
    hn::Store(jumped, di_, j);
    hn::Store(n, di_, count);
    const uint32_t bits = laneBits(d_, segment);
    for (int l = 0; l < int(hn::Lanes(d_)); ++l)
      if (bits >> l & 1) counts_.add(j[l], count[l]);
  }

  VF set(Real v) const { return hn::Set(d_, v); }

  const DF d_;
  const DI di_;
  const SweepSetup& w_;
  const RaycastSetup& s_;
  const int32_t* emptyWords_;
  const int index_, outer_, upstream_;
  std::vector<float>& swept_;
  SweepCounts& counts_;
  int outerAxis_ = 0, innerAxis_ = 0;
  int32_t stride_[3] = {};
  VF p_[3], dir_[3];
};

int SweepRow(const SweepSetup& w, const int32_t* emptyWords, int index, int outer,
             int upstreamIndex, std::vector<float>& swept, SweepCounts& counts, int* feelerCells) {
  SweepChunk chunk(w, emptyWords, index, outer, upstreamIndex, swept, counts);
  int feelers = 0;
  const int lanes = int(hn::Lanes(DF()));
  for (int first = 0; first < chunk.innerLength(); first += lanes)
    chunk.run(first, feelerCells, feelers);
  return feelers;
}

// gatherOffset's row (y, z) of x cells, in lanes: the swept field `tex` at gatherShift along
// each cell's light path, 1 where the path leaves the box before it.
void GatherRow(const SweepSetup& w, const VolumeTexture& tex, int y, int z, float* out) {
  const DF d;
  const RaycastSetup& s = *w.s;
  const int lanes = int(hn::Lanes(d));
  for (int first = 0; first < w.res.x; first += lanes) {
    const int count = std::min(lanes, w.res.x - first);
    VF p[3], dir[3], tc[3];
    cellPositionsV(d, w, ivec3(0, y, z), 0, first, p);
    const VF length = lightPathsV(d, w, p, hn::FirstN(d, size_t(count)), dir);
    for (int a = 0; a < 3; ++a)
      tc[a] = hn::Mul(hn::Sub(hn::Add(p[a], hn::Mul(hn::Set(d, w.gatherShift), dir[a])),
                              hn::Set(d, s.boxMinWorld[a])),
                      hn::Set(d, s.invExtentWorld[a]));
    VF v = sampleVolumeRowV(d, tex, tc[0], tc[1], tc[2]);
    if (w.gatherShift > Real(0))
      v = hn::IfThenElse(length < hn::Set(d, w.gatherShift), hn::Set(d, Real(1)), v);
    HWY_ALIGN float values[kMaxLanes];
    hn::Store(v, d, values);
    std::copy(values, values + count, out + first);
  }
}

}  // namespace HWY_NAMESPACE
}  // namespace vs
HWY_AFTER_NAMESPACE();
#endif  // !VOLSHADOW_DOUBLE

#if HWY_ONCE
namespace vs {

// Gather indices are int32 lanes: the stored volume window and the swept field must each have
// fewer than 2^31 entries.
constexpr int64_t kMaxSweepGatherEntries = int64_t(1) << 31;

void useSimdSweep(SweepSetup& w) {
  w.rowLanes = &sweepRowSimd;
  w.gatherRowLanes = &gatherRowSimd;
  const EmptySpaceGrid* g = w.segmentGrid();
  w.emptyWords =
      g ? std::vector<int32_t>(g->empty.begin(), g->empty.end()) : std::vector<int32_t>();
}

#ifndef VOLSHADOW_DOUBLE
HWY_EXPORT(SweepRow);
HWY_EXPORT(GatherRow);

std::string simdSweepFallback(int64_t storedTexels, ivec3 res) {
  if (storedTexels >= kMaxSweepGatherEntries) return "the stored volume has 2^31 texels or more";
  if (int64_t(res.x) * res.y * res.z >= kMaxSweepGatherEntries)
    return "the shadow volume has 2^31 cells or more";
  return {};
}

int sweepRowSimd(const SweepSetup& w, const int32_t* emptyWords, int index, int outer,
                 int upstreamIndex, std::vector<float>& swept, SweepCounts& counts,
                 int* feelerCells) {
  return HWY_DYNAMIC_DISPATCH(SweepRow)(w, emptyWords, index, outer, upstreamIndex, swept, counts,
                                        feelerCells);
}
void gatherRowSimd(const SweepSetup& w, const VolumeTexture& swept, int y, int z, float* out) {
  HWY_DYNAMIC_DISPATCH(GatherRow)(w, swept, y, z, out);
}
#else
std::string simdSweepFallback(int64_t, ivec3) { return "the double build"; }
void gatherRowSimd(const SweepSetup&, const VolumeTexture&, int, int, float*) {
  throw std::logic_error("gatherRowSimd in the double build (see simdSweepFallback)");
}
int sweepRowSimd(const SweepSetup&, const int32_t*, int, int, int, std::vector<float>&,
                 SweepCounts&, int*) {
  throw std::logic_error("sweepRowSimd in the double build (see simdSweepFallback)");
}
#endif

}  // namespace vs
#endif  // HWY_ONCE
