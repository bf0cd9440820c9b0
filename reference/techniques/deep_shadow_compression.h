// @brief The deep shadow map's texel function and the ways to compress it
// (`technique.compression`), all from the same texel rays and all read by the same lookup
// (deepShadowAlpha):
// - greedy: the paper's epsilon build (GreedyPolyline, deep_shadow_map.h);
// - avsm: adaptive volumetric shadow maps (Salvi et al. 2010): every sample is inserted as a
//   node; while there are more than `layers` nodes, the node whose removal changes the area under
//   the function least is removed (an interior node: the triangle it spans with its neighbours;
//   the first node: the triangle between its segment and the constant read before the second;
//   the newest node is never removed, so K = 1 keeps the ray's last sample). Ties: the nearest
//   node to the light.
// - opacity-slices: opacity shadow maps (Kim and Neumann 2001) at equal storage: a polyline
//   vertex is 2 floats, a slice's distance is implicit, so `layers` vertices buy 2 x layers
//   slices, uniform over the map's sampled light distances (the same planes for every texel);
//   a slice holds the sampled function read at its plane (linear between samples).
// - uncompressed: every sample a vertex (the baseline; the map holds the longest ray's count).
// A vertex of greedy, avsm and uncompressed is a sample point: (its distance, its alpha), as
// floats.
#pragma once

#include <vector>

#include "techniques/deep_shadow_map.h"

namespace vs {

// The sampled function of one texel ray: every feeler sample of the map build.
struct TexelSamples {
  TexelSpan span;
  std::vector<Real> t, alpha;  // light distance, opacity in front of the sample
  int firstHit = -1;           // the first sample reaching tau; -1 when none does
  int size() const { return int(t.size()); }
};
void collectTexelSamples(const RaycastSetup& s, const LightSpace& ls, const FeelerSetup& f,
                         ivec3 res, int i, int j, Real tStopWorld, TexelSamples& out);

// What the texels of one map share.
struct CompressionSetup {
  DeepShadowParams params;
  Real sliceNear = 0, sliceFar = 0;  // opacity slices: the first and last sample over the map
  int longestRay = 0;                // uncompressed: samples on the map's longest texel ray
};
// Passes over the map's texel spans only for what params.compression needs (greedy: none).
CompressionSetup compressionSetup(const RaycastSetup& s, const LightSpace& ls, const FeelerSetup& f,
                                  const DeepShadowParams& p, ivec3 res,
                                  const std::vector<float>* meshDepth);
// Vertices a texel can hold; an InputError on technique.compression past the count's range.
int compressionCapacity(const CompressionSetup& cs);

struct CompressedTexel {
  int count = 0;
  bool layerCut = false;    // every vertex used before the ray's last sample
  bool segmentCut = false;  // greedy: max_segment_samples placed a vertex
};
// Writes at most compressionCapacity(cs) vertices to `out`.
CompressedTexel compressTexel(const TexelSamples& in, const CompressionSetup& cs, glm::vec2* out);

int compressGreedy(const TexelSamples& in, const DeepShadowParams& p, glm::vec2* out,
                   bool* segmentCut = nullptr);
int compressAvsm(const TexelSamples& in, int nodes, glm::vec2* out);
int compressOpacitySlices(const TexelSamples& in, int slices, Real nearD, Real farD,
                          glm::vec2* out);
int compressUncompressed(const TexelSamples& in, glm::vec2* out);

}  // namespace vs
