#include "techniques/shadow_volume_sweep.h"

#include <tbb/parallel_for.h>

#include <atomic>
#include <cmath>
#include <stdexcept>
#include <utility>

#include "base/error.h"

namespace vs {

namespace {

size_t cellIndex(ivec3 res, ivec3 c) {
  return size_t(c.x) + size_t(res.x) * (size_t(c.y) + size_t(res.y) * size_t(c.z));
}

// The cell at (along, b, c) with b, c the lateral axes (axis + 1, axis + 2 mod 3).
ivec3 cellAt(int axis, int along, int b, int c) {
  ivec3 cell;
  cell[axis] = along;
  cell[(axis + 1) % 3] = b;
  cell[(axis + 2) % 3] = c;
  return cell;
}

// Bilinear in slice `along` at lateral cell coordinates (ub, uc) (centres at integers), lerping
// along b then c, clamp-to-edge as sampleVolume.
Real bilinearInSlice(const SweepSetup& w, const std::vector<float>& v, int along, Real ub,
                     Real uc) {
  const int ab = (w.axis + 1) % 3, ac = (w.axis + 2) % 3;
  const Real baseB = std::floor(ub), baseC = std::floor(uc);
  const Real fb = ub - baseB, fc = uc - baseC;
  const int b0 = std::clamp(int(baseB), 0, w.res[ab] - 1);
  const int b1 = std::clamp(int(baseB) + 1, 0, w.res[ab] - 1);
  const int c0 = std::clamp(int(baseC), 0, w.res[ac] - 1);
  const int c1 = std::clamp(int(baseC) + 1, 0, w.res[ac] - 1);
  auto at = [&](int b, int c) { return Real(v[cellIndex(w.res, cellAt(w.axis, along, b, c))]); };
  const Real lo = lerp(at(b0, c0), at(b1, c0), fb);
  const Real hi = lerp(at(b0, c1), at(b1, c1), fb);
  return lerp(lo, hi, fc);
}

// Whether a segment sample at texture coordinate `texCoord` lies in a block of `grid` (null: no
// grid, every sample is fetched): the feelers' rule (shadow_rays.h). A block of the feelers'
// grid has alpha 0 at every lookup (the sample adds no optical depth); one of the opaque
// feelers' grid holds no lookup at or above tau (the sample is no hit). Either way the sample's
// fetch changes no bit of the segment's factor.
__attribute__((always_inline)) inline bool inSkippedBlock(const EmptySpaceGrid* grid,
                                                          const RaycastSetup& s, vec3 texCoord) {
  return grid && grid->isEmpty(grid->blockOf(texCoord * s.dimsReal - Real(0.5)));
}

// The segment's factor from p to p + h L in the feelers' model: n = round(h / step) (at least
// 1) samples at p + j (h / n) L, j = 1 .. n, each of h / n world units; for homogeneous material
// the segment's optical depth is exact whatever the rounding of n. Samples in the setup's
// skipped blocks are not fetched (inSkippedBlock); `counts` tallies them.
Real segmentFactor(const SweepSetup& w, vec3 pWorld, vec3 dirWorld, Real h, SweepCounts& counts) {
  const RaycastSetup& s = *w.s;
  const int n = std::max(1, int(std::floor(h / w.feeler.stepWorld + Real(0.5))));
  const Real step = h / Real(n);
  const EmptySpaceGrid* grid = w.segmentGrid();
  int jumped = 0;
  if (w.opaque) {
    for (int j = 1; j <= n; ++j) {
      const vec3 texCoord = s.texFromWorld(pWorld + (Real(j) * step) * dirWorld);
      if (inSkippedBlock(grid, s, texCoord)) {
        ++jumped;
        continue;
      }
      if (sampleVolume(s.volume, texCoord) >= w.feeler.tau) return counts.add(jumped, n), Real(0);
    }
    return counts.add(jumped, n), Real(1);
  }
  const Real ratio = w.feeler.stepRatio * (step / w.feeler.stepWorld);
  Real depthLog2 = Real(0);
  for (int j = 1; j <= n && depthLog2 < kOpaqueDepthLog2; ++j) {
    const vec3 texCoord = s.texFromWorld(pWorld + (Real(j) * step) * dirWorld);
    if (inSkippedBlock(grid, s, texCoord)) {
      ++jumped;
      continue;
    }
    Real a = sampleTransfer(s.transfer, sampleVolume(s.volume, texCoord)).a;
    if (a >= Real(1)) return counts.add(jumped, n), Real(0);
    if (a > Real(0)) depthLog2 = depthLog2 + opticalDepthLog2(a, ratio);
  }
  counts.add(jumped, n);
  // A segment that added no depth (every sample jumped or of alpha 0, most of a sparse volume)
  // takes the factor of depth 0, computed once: the same bits without the exp2.
  return depthLog2 == Real(0) ? w.zeroDepthFactor : transmittanceOfDepth(depthLog2);
}

// One cell of the swept field: the feeler where the path leaves the box within one segment,
// else the upstream value times the segment's factor.
float sweptCell(const SweepSetup& w, const std::vector<float>& swept, ivec3 cell, int upstreamIndex,
                SweepCounts& counts) {
  const RaycastSetup& s = *w.s;
  const vec3 pWorld = shadowCellWorld(s, w.res, cell.x, cell.y, cell.z);
  vec3 dirWorld;
  Real startWorld, lengthWorld;
  w.lightSpace.lightPath(s, pWorld, dirWorld, startWorld, lengthWorld);
  // The distance to the previous slice's plane along the light path.
  const Real h = w.cellWorld / std::abs(dirWorld[w.axis]);
  const bool noUpstream = upstreamIndex < 0 || upstreamIndex >= w.res[w.axis];
  if (lengthWorld < h || noUpstream) {
    return float(w.opaque ? shadowRayOpaque(s, w.lightSpace, w.full, pWorld)
                          : shadowRayTransmittance(s, w.lightSpace, w.full, pWorld));
  }
  const vec3 upWorld = pWorld + h * dirWorld;
  const vec3 u = (upWorld - s.boxMinWorld) * w.cellsPerWorld - Real(0.5);
  const Real up =
      bilinearInSlice(w, swept, upstreamIndex, u[(w.axis + 1) % 3], u[(w.axis + 2) % 3]);
  const Real t = up * segmentFactor(w, pWorld, dirWorld, h, counts);
  return t < kSweepSmallestNormal ? 0.0f : float(t);
}

}  // namespace

ShadowVolumeBuild parseShadowVolumeBuild(const std::string& name) {
  if (name == "feelers") return ShadowVolumeBuild::Feelers;
  if (name == "sweep") return ShadowVolumeBuild::Sweep;
  throw InputError("", "technique.build", "'" + name + "' is not one of: feelers, sweep");
}

const char* shadowVolumeBuildName(ShadowVolumeBuild build) {
  return build == ShadowVolumeBuild::Sweep ? "sweep" : "feelers";
}

SweepSetup makeSweepSetup(const RaycastSetup& s, const LightSpace& ls, const FeelerSetup& f,
                          bool opaque, ivec3 res) {
  SweepSetup w;
  w.s = &s;
  w.lightSpace = ls;
  w.feeler = f;
  w.full = f;
  w.full.offsetWorld = f.stepWorld;
  w.opaque = opaque;
  w.res = res;
  const vec3 extent = s.boxMaxWorld - s.boxMinWorld;
  w.cellsPerWorld = vec3(res) / extent;
  // Directional: the axis the light crosses most cells along per unit length. Point: among the
  // axes the light lies beyond the box on, the one its direction from the centre favours most.
  vec3 towards = ls.toLightWorld;
  bool beyond[3] = {true, true, true};
  if (!ls.directional) {
    towards = ls.positionWorld - Real(0.5) * (s.boxMinWorld + s.boxMaxWorld);
    for (int a = 0; a < 3; ++a)
      beyond[a] = ls.positionWorld[a] > s.boxMaxWorld[a] || ls.positionWorld[a] < s.boxMinWorld[a];
    if (!beyond[0] && !beyond[1] && !beyond[2])
      throw InputError("", "technique.build",
                       "sweep needs a point light outside the volume box (no slice order "
                       "exists from inside it); use build feelers");
  }
  Real best = Real(-1);
  for (int a = 0; a < 3; ++a) {
    const Real crossed = std::abs(towards[a]) * w.cellsPerWorld[a];
    if (beyond[a] && crossed > best) best = crossed, w.axis = a;
  }
  w.towardsLight = towards[w.axis] > Real(0) ? 1 : -1;
  w.cellWorld = extent[w.axis] / Real(res[w.axis]);
  w.gatherShift = f.offsetWorld - f.stepWorld;
  w.zeroDepthFactor = transmittanceOfDepth(Real(0));
  return w;
}

// The cells of row `o` (along `outer`) of slice `index` in order, one by one.
static void sweepRowScalar(const SweepSetup& w, int index, int o, int upstreamIndex,
                           std::vector<float>& swept, SweepCounts& counts) {
  const auto [outer, inner] = sweepRowAxes(w.axis);
  ivec3 cell;
  cell[w.axis] = index;
  cell[outer] = o;
  for (int i = 0; i < w.res[inner]; ++i) {
    cell[inner] = i;
    swept[cellIndex(w.res, cell)] = sweptCell(w, swept, cell, upstreamIndex, counts);
  }
}

// The row in SIMD lanes; the cells the lanes hand back (the feeler's) one by one.
static void sweepRowLanes(const SweepSetup& w, int index, int o, int upstreamIndex,
                          std::vector<float>& swept, SweepCounts& counts) {
  const auto [outer, inner] = sweepRowAxes(w.axis);
  std::vector<int> feelerCells(size_t(w.res[inner]));
  const int feelers = w.rowLanes(w, w.emptyWords.data(), index, o, upstreamIndex, swept, counts,
                                 feelerCells.data());
  ivec3 cell;
  cell[w.axis] = index;
  cell[outer] = o;
  for (int k = 0; k < feelers; ++k) {
    cell[inner] = feelerCells[size_t(k)];
    swept[cellIndex(w.res, cell)] = sweptCell(w, swept, cell, upstreamIndex, counts);
  }
}

void sweepSlice(const SweepSetup& w, int index, int upstreamIndex, std::vector<float>& swept) {
  const EmptySpaceGrid* grid = w.segmentGrid();
  if (w.simd() && grid && w.emptyWords.size() != grid->empty.size())
    throw std::logic_error("sweepSlice: simd set without useSimdSweep's empty words");
  // The light's first slice has no upstream: every cell takes the feeler, on the scalar path.
  const bool lanes = w.simd() && upstreamIndex >= 0 && upstreamIndex < w.res[w.axis];
  tbb::parallel_for(0, w.res[sweepRowAxes(w.axis).first], [&](int o) {
    SweepCounts counts;
    if (lanes)
      sweepRowLanes(w, index, o, upstreamIndex, swept, counts);
    else
      sweepRowScalar(w, index, o, upstreamIndex, swept, counts);
    // Integer sums per thread: the same totals in any order.
    countFeelerSkips(w.feeler, counts.positions);
    if (w.segmentsWithoutSamples && counts.segments)
      w.segmentsWithoutSamples->local() += counts.segments;
  });
}

std::vector<float> gatherOffset(const SweepSetup& w, const std::vector<float>& swept) {
  if (w.gatherShift == Real(0)) return swept;
  const RaycastSetup& s = *w.s;
  const VolumeTexture tex = makeVolumeTexture(swept.data(), w.res);
  std::vector<float> out(swept.size());
  tbb::parallel_for(0, w.res.z, [&](int z) {
    for (int y = 0; y < w.res.y; ++y) {
      if (w.simd()) {
        w.gatherRowLanes(w, tex, y, z, &out[cellIndex(w.res, ivec3(0, y, z))]);
        continue;
      }
      for (int x = 0; x < w.res.x; ++x) {
        const vec3 pWorld = shadowCellWorld(s, w.res, x, y, z);
        vec3 dirWorld;
        Real startWorld, lengthWorld;
        w.lightSpace.lightPath(s, pWorld, dirWorld, startWorld, lengthWorld);
        // A path that leaves the box before the offset has no feeler sample: S = 1.
        Real v = w.gatherShift > Real(0) && lengthWorld < w.gatherShift
                     ? Real(1)
                     : sampleVolume(tex, s.texFromWorld(pWorld + w.gatherShift * dirWorld));
        out[cellIndex(w.res, ivec3(x, y, z))] = float(v);
      }
    }
  });
  return out;
}

ShadowVolume buildShadowVolumeSweep(const SweepSetup& w, const ProgressFn& progress) {
  std::vector<float> swept(size_t(w.res.x) * size_t(w.res.y) * size_t(w.res.z), 1.0f);
  const int n = w.sliceCount();
  for (int k = 0; k < n; ++k) {
    const int index = w.sliceIndex(k);
    sweepSlice(w, index, index + w.towardsLight, swept);
    if (progress) progress(size_t(k + 1), size_t(n));
  }
  ShadowVolume v;
  v.res = w.res;
  // Without an offset to gather, the swept field is the result: moved, not copied.
  v.factor = w.gatherShift == Real(0) ? std::move(swept) : gatherOffset(w, swept);
  return v;
}

}  // namespace vs
