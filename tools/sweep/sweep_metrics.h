// @brief The error of a discrete frame against its references: colour (R, G, B, A) RMSE, mean
// and max abs and the 99.9th percentile against the colour reference, and the shadow factor at
// the first contributing sample against exact-shadows' S at the same sample (the same march
// places it), with the references' own error estimates beside them.
#pragma once

#include <cstdint>
#include <vector>

#include "frame/renderer.h"

namespace vs::sweep {

// The share of values at or under the percentile reported (99.9th).
constexpr double kPercentile = 0.999;

struct ErrorMetrics {
  double rmse = 0, meanAbs = 0, maxAbs = 0, p999 = 0;  // colour, over R, G, B, A of every pixel
  double shadowRmse = 0, shadowMeanAbs = 0, shadowMaxAbs = 0;
  int64_t shadowPixels = 0;  // pixels with a first contributing sample in both frames
  // The references' a-posteriori estimates: colour (exact_error) and S (shadow_error).
  double referenceColourMax = 0, referenceColourMean = 0;
  double referenceShadowMax = 0, referenceShadowMean = 0;
};

// Nearest-rank percentile (the smallest value with at least `share` of the values at or under
// it); 0 for no values. Reorders `values`.
double percentile(std::vector<double>& values, double share);

// `frame` against `colourReference` (R, G, B, A) and `shadowReference` (shadow, at pixels where
// both have depth >= 0). The references carry exact_error and shadow_error when they come from
// an exact mode (absent channels count as 0). Throws std::invalid_argument on a size mismatch
// or a missing channel.
ErrorMetrics measureError(const Image& frame, const Image& colourReference,
                          const Image& shadowReference);

// Per pixel, the largest abs colour difference over R, G, B, A.
std::vector<float> colourErrorMap(const Image& frame, const Image& reference);

}  // namespace vs::sweep
