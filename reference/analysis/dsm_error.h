// @brief The deep shadow map's own error, texel by texel (`volshadow dsm-error`): each texel
// ray's sampled function (every feeler sample of the map build) and the exact continuous alpha
// at those samples, against the polyline each compression keeps (polyline_error.h for the
// measures and the floor, deep_shadow_compression.h for the compressions).
//
// The exact alpha at sample k is 1 - prod_{i<k} T_i, T_i the exact transmittance
// (exactTransmittance) over the feeler step from sample i, each requested to error e / n for n
// samples; |prod T - prod T_true| <= sum of the pieces' a-posteriori errors, reported as the
// bound (every factor lies in [0, 1]).
#pragma once

#include <string>
#include <vector>

#include "frame/renderer.h"
#include "techniques/shadow_volume.h"

namespace vs {

// The optimal floor's dynamic programme costs O(n^3) a texel: by default it runs on the texels
// (i, j) with i mod stride = j mod stride = stride / 2, the least stride that keeps at most
// this many texels.
constexpr int kFloorTexelsMax = 1024;
// The exact function's requested absolute error over a whole texel ray.
constexpr double kDsmExactError = 1e-5;

struct DsmErrorOptions {
  int kMax = 8;         // the K table: K = 1..kMax vertices (2K floats) a texel
  int floorStride = 0;  // 0: the default above
  double exactError = kDsmExactError;
  ProgressFn progress;  // (texel rows done, rows in all), from worker threads
};

// A compression's error over the texels whose rays meet the volume.
struct DsmMethodRow {
  std::string method;  // greedy, avsm, opacity-slices, uncompressed, optimal
  int k = 0;           // vertices a texel (2k floats); uncompressed: the longest ray's samples
  int texels = 0;      // texels measured (optimal: the floor's subsample)
  // Against the sampled function.
  double linfMean = 0, linfP99 = 0, linfMax = 0, l1Mean = 0;
  // Against the exact function at the samples.
  double linfExactMean = 0, linfExactMax = 0, l1ExactMean = 0;
  // L-infinity against the sampled function on the floor's subsample: beside the optimal row.
  double floorTexelsLinfMean = 0, floorTexelsLinfMax = 0;
};

// The channels of DsmErrorReport::maps, one value per texel (the scene's own build).
const std::vector<std::string>& dsmMapChannels();

struct DsmErrorReport {
  int width = 0, height = 0;       // the map (technique.resolution)
  Image maps;                      // row 0 is the map's top row (j = height - 1)
  DsmMethodRow own;                // the scene's own compression, layers and epsilon
  std::vector<DsmMethodRow> rows;  // the K table, every method
  int floorStride = 0, floorTexels = 0;
  int texelsMeasured = 0, layerCutTexels = 0, segmentCutTexels = 0;
  double samplesMean = 0;
  int samplesMax = 0;
  double exactBoundMax = 0;  // the exact function's own error bound, max over texels
};

// The scene's technique must be a deep shadow map (InputError on technique.name otherwise).
DsmErrorReport analyseDeepShadowError(const PreparedScene& p, const DsmErrorOptions& o);

}  // namespace vs
