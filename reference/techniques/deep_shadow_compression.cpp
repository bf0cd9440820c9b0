#include "techniques/deep_shadow_compression.h"

#include <tbb/parallel_for.h>

#include <limits>

#include "base/error.h"

namespace vs {

void collectTexelSamples(const RaycastSetup& s, const LightSpace& ls, const FeelerSetup& f,
                         ivec3 res, int i, int j, Real tStopWorld, TexelSamples& out) {
  out.span = texelSpan(s, ls, f, res, i, j, tStopWorld);
  out.t.clear();
  out.alpha.clear();
  out.firstHit = -1;
  walkDeepShadowTexel(s, f, out.span, [&](Real t, Real alpha, bool aboveTau) {
    if (aboveTau && out.firstHit < 0) out.firstHit = out.size();
    out.t.push_back(t);
    out.alpha.push_back(alpha);
    return true;
  });
}

CompressionSetup compressionSetup(const RaycastSetup& s, const LightSpace& ls, const FeelerSetup& f,
                                  const DeepShadowParams& p, ivec3 res,
                                  const std::vector<float>* meshDepth) {
  CompressionSetup cs;
  cs.params = p;
  if (p.compression == DeepCompression::Greedy || p.compression == DeepCompression::Avsm) return cs;
  // Per row, then in row order: the same figures whatever the thread count.
  std::vector<Real> nearRow(size_t(res.y), std::numeric_limits<Real>::max());
  std::vector<Real> farRow(size_t(res.y), std::numeric_limits<Real>::lowest());
  std::vector<int> longestRow(size_t(res.y), 0);
  tbb::parallel_for(0, res.y, [&](int j) {
    for (int i = 0; i < res.x; ++i) {
      size_t t = size_t(j) * size_t(res.x) + size_t(i);
      TexelSpan sp = texelSpan(s, ls, f, res, i, j, meshDepth ? Real((*meshDepth)[t]) : kNoStop);
      if (sp.n == 0) continue;
      nearRow[size_t(j)] = std::min(nearRow[size_t(j)], sp.tEntry);
      farRow[size_t(j)] = std::max(farRow[size_t(j)], sp.tEntry + Real(sp.n - 1) * f.stepWorld);
      longestRow[size_t(j)] = std::max(longestRow[size_t(j)], sp.n);
    }
  });
  cs.sliceNear = *std::min_element(nearRow.begin(), nearRow.end());
  cs.sliceFar = *std::max_element(farRow.begin(), farRow.end());
  if (cs.sliceFar < cs.sliceNear) cs.sliceNear = cs.sliceFar = 0;  // no texel meets the volume
  cs.longestRay = *std::max_element(longestRow.begin(), longestRow.end());
  return cs;
}

int compressionCapacity(const CompressionSetup& cs) {
  // The map counts a texel's vertices in 16 bits.
  constexpr int kMaxVertices = 65535;
  int capacity = cs.params.layers;
  switch (cs.params.compression) {
    case DeepCompression::Greedy:
    case DeepCompression::Avsm:
      break;
    case DeepCompression::OpacitySlices:
      capacity = 2 * cs.params.layers;
      break;
    case DeepCompression::Uncompressed:
      capacity = std::max(cs.longestRay, 1);
      break;
  }
  if (capacity > kMaxVertices)
    throw InputError("", "technique.compression",
                     std::string(deepCompressionName(cs.params.compression)) + " needs " +
                         std::to_string(capacity) + " vertices a texel, over the map's " +
                         std::to_string(kMaxVertices));
  return capacity;
}

CompressedTexel compressTexel(const TexelSamples& in, const CompressionSetup& cs, glm::vec2* out) {
  CompressedTexel r;
  const DeepShadowParams& p = cs.params;
  switch (p.compression) {
    case DeepCompression::Greedy:
      r.count = compressGreedy(in, p, out, &r.segmentCut);
      break;
    case DeepCompression::Avsm:
      r.count = compressAvsm(in, p.layers, out);
      break;
    case DeepCompression::OpacitySlices:
      r.count = compressOpacitySlices(in, 2 * p.layers, cs.sliceNear, cs.sliceFar, out);
      break;
    case DeepCompression::Uncompressed:
      r.count = compressUncompressed(in, out);
      break;
  }
  r.layerCut =
      r.count == compressionCapacity(cs) && in.size() > 0 && Real(out[r.count - 1].x) < in.t.back();
  return r;
}

int compressGreedy(const TexelSamples& in, const DeepShadowParams& p, glm::vec2* out,
                   bool* segmentCut) {
  GreedyPolyline greedy(p, out);
  bool full = false;
  for (int k = 0; k < in.size() && !full; ++k)
    full = !greedy.push(in.t[size_t(k)], in.alpha[size_t(k)], in.firstHit >= 0 && k >= in.firstHit);
  if (segmentCut) *segmentCut = greedy.segmentCapCut();
  return full ? greedy.count() : greedy.finish();
}

namespace {

struct Node {
  Real t, a;
};

// The area under the function that removing node i of `nodes` changes (see the file's top).
Real removalArea(const std::vector<Node>& nodes, size_t i) {
  const Node& c = nodes[i];
  const Node& next = nodes[i + 1];
  if (i == 0) return Real(0.5) * (next.t - c.t) * std::abs(next.a - c.a);
  const Node& prev = nodes[i - 1];
  return Real(0.5) *
         std::abs((c.t - prev.t) * (next.a - prev.a) - (next.t - prev.t) * (c.a - prev.a));
}

}  // namespace

int compressAvsm(const TexelSamples& in, int nodesMax, glm::vec2* out) {
  std::vector<Node> nodes;
  nodes.reserve(size_t(nodesMax) + 1);
  for (int k = 0; k < in.size(); ++k) {
    nodes.push_back({in.t[size_t(k)], in.alpha[size_t(k)]});
    if (int(nodes.size()) <= nodesMax) continue;
    // Every node but the newest is a candidate; the first of equal areas goes.
    size_t best = 0;
    Real bestArea = removalArea(nodes, 0);
    for (size_t i = 1; i + 1 < nodes.size(); ++i) {
      Real area = removalArea(nodes, i);
      if (area < bestArea) best = i, bestArea = area;
    }
    nodes.erase(nodes.begin() + std::ptrdiff_t(best));
  }
  for (size_t i = 0; i < nodes.size(); ++i)
    out[i] = glm::vec2(float(nodes[i].t), float(nodes[i].a));
  return int(nodes.size());
}

namespace {

// The sampled function at light distance d: linear between samples, constant outside them.
Real sampledAlphaAt(const TexelSamples& in, Real d) {
  const int n = in.size();
  if (d <= in.t[0]) return in.alpha[0];
  auto it = std::upper_bound(in.t.begin(), in.t.end(), d);
  if (it == in.t.end()) return in.alpha[size_t(n - 1)];
  size_t k = size_t(it - in.t.begin());
  Real w = (d - in.t[k - 1]) / (in.t[k] - in.t[k - 1]);
  return lerp(in.alpha[k - 1], in.alpha[k], w);
}

}  // namespace

int compressOpacitySlices(const TexelSamples& in, int slices, Real nearD, Real farD,
                          glm::vec2* out) {
  if (in.size() == 0) return 0;
  for (int m = 0; m < slices; ++m) {
    Real d = slices == 1 ? nearD : lerp(nearD, farD, Real(m) / Real(slices - 1));
    out[m] = glm::vec2(float(d), float(sampledAlphaAt(in, d)));
  }
  return slices;
}

int compressUncompressed(const TexelSamples& in, glm::vec2* out) {
  for (int k = 0; k < in.size(); ++k)
    out[k] = glm::vec2(float(in.t[size_t(k)]), float(in.alpha[size_t(k)]));
  return in.size();
}

}  // namespace vs
