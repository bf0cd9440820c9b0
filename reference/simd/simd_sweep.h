// @brief The light sweep's cells in SIMD lanes (technique.build sweep, shadow_volume_sweep.h):
// 4, 8 or 16 consecutive cells of a slice's row side by side (SSE4, AVX2 or AVX-512, picked at
// run time as the SIMD march picks them), each lane computing the bits sweptCell computes for
// its cell.
//
// The lanes run the cell's position, its light path (a directional light's box exit in lanes; a
// point light's path lane by lane through LightSpace::lightPath), the upstream bilinear lookup,
// the segment's samples (each lane its own count n, masked where the lanes' counts differ), the
// empty-block test, the trilinear fetch, the table's alpha (or the opaque test against tau), the
// optical-depth sum in the scalar order, transmittanceOfDepth and the denormal flush, with the
// scalar kernels' operations in their order and no fused multiply-add (simd_kernels.h). A cell
// whose light path leaves the box within one segment takes the feeler: those the caller computes
// through the scalar sweptCell. The offset's gather runs its rows in lanes too.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "techniques/shadow_volume_sweep.h"

namespace vs {

// Why the sweep cannot run in lanes (the double build, a stored volume window or a shadow
// volume too large for 32-bit gather indices); empty when it can.
std::string simdSweepFallback(int64_t storedTexels, ivec3 res);

// Makes sweepSlice run the rows in lanes: sets w.rowLanes and w.gatherRowLanes and fills w.emptyWords, the segment
// grid's empty flags widened to 32-bit words for the lanes' gather (a byte gather would read
// past the flags' end). Requires simdSweepFallback to be empty.
void useSimdSweep(SweepSetup& w);

// Fills the cells of row `outer` (the index along sweepRowAxes(w.axis).first) of slice `index`
// whose light path reaches slice `upstreamIndex`'s plane, as sweptCell would, tallying their
// jumped samples in `counts`. The inner indices of the others (their path leaves the box within
// one segment: the feeler's cells) go to `feelerCells` (room for the row's length); returns their
// number. `emptyWords` is w.emptyWords (useSimdSweep). Requires simdSweepFallback to be empty and
// the upstream slice inside the box.
int sweepRowSimd(const SweepSetup& w, const int32_t* emptyWords, int index, int outer,
                 int upstreamIndex, std::vector<float>& swept, SweepCounts& counts,
                 int* feelerCells);

// gatherOffset's row (y, z) (x fastest) in lanes, as the scalar gather computes each cell: the
// swept field's texture `swept` read at w.gatherShift along the cell's light path, 1 where the
// path leaves the box first. Writes res.x values to `out`.
void gatherRowSimd(const SweepSetup& w, const VolumeTexture& swept, int y, int z, float* out);

}  // namespace vs
