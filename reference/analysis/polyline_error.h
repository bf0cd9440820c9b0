// @brief How far a deep shadow map texel's polyline is from the function it stands for, and the
// least that any polyline of K vertices can reach (the floor the greedy build is judged by).
//
// The polyline model is the renderer's (deepShadowAlpha): vertices (distance, alpha) as floats,
// linear between vertices, the first vertex's alpha before it and the last vertex's alpha past
// it. Errors are measured at the ray's feeler samples t_k against a target value per sample
// (the sampled alpha, or the exact continuous alpha there):
//   L-infinity = max_k |P(t_k) - target_k|,
//   L1 = sum_k |P(t_k) - target_k| * step, the samples' own rectangle rule for the integral of
//   |P - target| over distance (it is the integral of the error's step function; against a
//   smooth target its quadrature error is O(step) of the error's variation).
//
// The floor: the least L-infinity error against the sampled function over every polyline of at
// most K vertices whose vertices are sample points, a vertex holding its sample's alpha (the
// points the greedy, AVSM and uncompressed builds choose from), read as above. It is found in
// double on the float vertices by dynamic programming on the min-max chain: the chord errors of
// n samples in O(n^2 log n) (each chord's error is the max of two upper envelopes of lines in
// the chord's slope), the chains in O(K n^2). The renderer evaluates the same polyline in float
// (Real): its measured error may differ from the floor's double arithmetic by a few float ulps
// of alpha (under 1e-6), so a stored polyline can sit that much below the floor.
#pragma once

#include <vector>

#include "techniques/deep_shadow_compression.h"

namespace vs {

struct PolylineError {
  double linf = 0, l1 = 0;
};

// Against `target` (one value per sample of `in`).
PolylineError polylineError(const glm::vec2* v, int count, const std::vector<Real>& t,
                            const std::vector<double>& target, double stepWorld);

// floor[K - 1] for K = 1..kMax. With no samples every floor is 0.
std::vector<double> optimalLinfFloor(const TexelSamples& in, int kMax);

// The brute-force floor over every subset of at most K sample points (tests; n of a dozen).
std::vector<double> bruteForceLinfFloor(const TexelSamples& in, int kMax);

}  // namespace vs
