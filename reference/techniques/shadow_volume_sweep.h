// @brief The light-sweep build of the ray techniques' shadow volume (`technique.build: sweep`):
// instead of one feeler per cell (O(cells x path) samples), the shadow factor is propagated
// slice by slice along the sweep axis, from the light's side of the box inwards, so each cell
// costs O(1): T(p) = T(p_up) * A(p, p_up), p_up where the light path from p crosses the
// previous slice's plane (bilinear in that slice, clamp-to-edge) and A the attenuation of the
// segment between them in the feelers' sampling model (the same transfer table, opacity
// correction and optical-depth sum as shadow_rays.h; for the opaque technique A is the 0/1 test
// of the segment's samples against tau). A cell whose light path leaves the box before that
// plane (the light's first slice, cells near a side face) takes the feeler itself: its path is
// under one segment long, so still O(1). The feeler's `offset` is applied last by a gather:
// S(p) = T(p + (offset - step) L), trilinear in the swept volume, since a feeler that skips
// `offset` is the swept field from that point on.
//
// Directional light: the sweep axis is the one the light crosses most cells along, every cell
// the same direction. Point light (outside the box): the slices are the planes of the axis the
// light lies beyond, ordered by distance from the light's side; each cell follows its own ray to
// the light, which meets the previous plane closer to the light. A point light inside the box
// (no plane ordering exists) is an InputError naming `technique.build`.
//
// Error (interpolation diffusion), beyond the feeler's own: bilinear interpolation is exact
// where T is linear across a slice (axis-aligned light: the upstream point is a cell centre and
// nothing diffuses; a homogeneous slab: T is constant across the slice). Elsewhere each slice
// adds at most (dx^2 |T_bb| + dy^2 |T_cc|) / 8 (cell spacings, second derivatives across the
// slice), and a sharp shadow edge spreads like the random walk it represents: after n slices
// with lateral fractions f its 10-90% width is about 2.56 sqrt(n f (1 - f)) cells. The opaque
// sweep carries the fraction of lit upstream corners (it does not re-threshold each slice: an
// edge moving under half a cell per slice would freeze), so its values lie in [0, 1].
#pragma once

#include <algorithm>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "march/light_space.h"
#include "techniques/shadow_rays.h"
#include "techniques/shadow_volume.h"

namespace vs {

enum class ShadowVolumeBuild { Feelers, Sweep };

// Products of two normal transmittances can be denormal; GPUs flush those to 0, so both sides
// do (the same rule as kOpaqueDepthLog2 on a single path).
constexpr float kSweepSmallestNormal = std::numeric_limits<float>::min();

// A slice's two lateral axes as (outer, inner), the inner one with the smaller memory stride:
// rows then run along memory, not across it (a sweep along y visiting z innermost strides
// 256 KiB a cell on engine). Each cell reads only the upstream slice, so the order changes no
// value.
inline std::pair<int, int> sweepRowAxes(int axis) {
  const int ab = (axis + 1) % 3, ac = (axis + 2) % 3;
  return {std::max(ab, ac), std::min(ab, ac)};  // x (0) is fastest, then y, then z
}
ShadowVolumeBuild parseShadowVolumeBuild(const std::string& name);  // "feelers", "sweep"
const char* shadowVolumeBuildName(ShadowVolumeBuild build);

// What one row of a slice jumped: segment sample positions in skipped blocks, and segments
// whose every sample was jumped (no fetch at all).
struct SweepCounts {
  uint64_t positions = 0, segments = 0;
  void add(int jumped, int samples) {
    positions += uint64_t(jumped);
    if (jumped == samples) ++segments;
  }
};

struct SweepSetup;
// The SIMD rows (simd/simd_sweep.h: sweepRowSimd, gatherRowSimd).
using SweepRowLanesFn = int (*)(const SweepSetup& w, const int32_t* emptyWords, int index,
                                int outer, int upstreamIndex, std::vector<float>& swept,
                                SweepCounts& counts, int* feelerCells);
using GatherRowLanesFn = void (*)(const SweepSetup& w, const VolumeTexture& swept, int y, int z,
                                  float* out);

// Everything one sweep step needs; the same on every slice.
struct SweepSetup {
  const RaycastSetup* s = nullptr;
  LightSpace lightSpace;
  FeelerSetup feeler;  // the technique's feeler
  FeelerSetup full;    // the same with offset = step: the swept field's own sampling
  bool opaque = false;
  ivec3 res{0};
  int axis = 2;              // the sweep axis
  int towardsLight = 1;      // +1: the light lies towards higher indices along the axis
  vec3 cellsPerWorld{1};     // res / box extent
  Real cellWorld = 1;        // one cell along the axis, world units
  Real gatherShift = 0;      // offset - step: where the final gather reads along the light path
  Real zeroDepthFactor = 1;  // transmittanceOfDepth(0): a segment that adds no optical depth
  // Segments whose every sample lies in a skipped block (segmentGrid), per thread; may be null.
  FeelerSkipCounter* segmentsWithoutSamples = nullptr;
  // The rows' cells in SIMD lanes (simd/simd_sweep.h: the same bits), set by useSimdSweep,
  // which also fills emptyWords (the segment grid's flags as the lanes gather them); null: the
  // scalar rows. Pointers, so that this floor calls the lanes without including them.
  SweepRowLanesFn rowLanes = nullptr;
  GatherRowLanesFn gatherRowLanes = nullptr;
  std::vector<int32_t> emptyWords;
  bool simd() const { return rowLanes != nullptr; }
  // The blocks a segment's samples may jump, by the feelers' rule: the transmittance feelers'
  // alpha-0 blocks, or the opaque feelers' blocks below tau (null: the plan leaves the jump out,
  // every sample is fetched). The jumped positions go to feeler.skipped.
  const EmptySpaceGrid* segmentGrid() const { return opaque ? feeler.thresholdSkip : feeler.skip; }
  int sliceCount() const { return res[axis]; }
  // Slice k in sweep order (0: the light's side) as an index along the axis.
  int sliceIndex(int k) const { return towardsLight > 0 ? res[axis] - 1 - k : k; }
};

// The sweep's frame for the shadow volume `res` over the box of `s`. Throws InputError (field
// technique.build) for a point light inside the box.
SweepSetup makeSweepSetup(const RaycastSetup& s, const LightSpace& ls, const FeelerSetup& f,
                          bool opaque, ivec3 res);

// Fills slice `index` (along the axis) of `swept` (the full-path transmittance, x fastest)
// from the values of slice `upstreamIndex`, which the geometry takes to be the adjacent slice
// towards the light (index + towardsLight; the light's first slice reads none). Parallel over
// the slice's rows; each cell is a function of the upstream slice alone, so the result is the
// same whatever the thread count. With w.simd the rows' segment cells run in lanes, the
// feeler's cells (and the first slice) on the scalar path: the same bits either way.
void sweepSlice(const SweepSetup& w, int index, int upstreamIndex, std::vector<float>& swept);

// The shadow factor of every cell from the swept field: the gather at offset (see above).
std::vector<float> gatherOffset(const SweepSetup& w, const std::vector<float>& swept);

// The whole build: every slice in sweep order, then the gather. Progress counts slices.
ShadowVolume buildShadowVolumeSweep(const SweepSetup& w, const ProgressFn& progress = {});

}  // namespace vs
