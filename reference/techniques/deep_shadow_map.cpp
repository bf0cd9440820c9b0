#include "techniques/deep_shadow_map.h"

#include <tbb/parallel_for.h>

#include "techniques/deep_shadow_compression.h"
#include "base/error.h"
#include "base/memory_limit.h"

namespace vs {

DeepCompression parseDeepCompression(const std::string& name) {
  for (DeepCompression c : {DeepCompression::Greedy, DeepCompression::Avsm,
                            DeepCompression::OpacitySlices, DeepCompression::Uncompressed})
    if (name == deepCompressionName(c)) return c;
  throw InputError(
      "", "technique.compression",
      "unknown compression '" + name + "' (greedy, avsm, opacity-slices or uncompressed)");
}

const char* deepCompressionName(DeepCompression c) {
  switch (c) {
    case DeepCompression::Greedy:
      return "greedy";
    case DeepCompression::Avsm:
      return "avsm";
    case DeepCompression::OpacitySlices:
      return "opacity-slices";
    case DeepCompression::Uncompressed:
      break;
  }
  return "uncompressed";
}

// Outside every slope window: the window of a segment's first chord is unbounded.
constexpr Real kOpenSlope = Real(1e30);

bool GreedyPolyline::push(Real t, Real alpha, bool aboveTau) {
  const int k = k_++;
  if (!hit_) {
    // The first hit becomes layer 0.
    if (!aboveTau) return true;
    hit_ = true;
    out_[count_++] = glm::vec2(float(t), float(alpha));
    vt_ = t, va_ = alpha, segmentStart_ = k;
    slopeLo_ = -kOpenSlope, slopeHi_ = kOpenSlope;
    if (count_ == p_.layers) return false;
  } else {
    // Extend the segment while its chord stays within +-epsilon.
    Real slope = (alpha - va_) / (t - vt_);
    const bool outside = slope < slopeLo_ || slope > slopeHi_;
    const bool capped = k - segmentStart_ > p_.maxSegmentSamples;
    if (outside || capped) {
      segmentCut_ = segmentCut_ || !outside;
      out_[count_++] = glm::vec2(float(prevT_), float(prevA_));
      if (count_ == p_.layers) return false;
      vt_ = prevT_, va_ = prevA_, segmentStart_ = k - 1;
      slopeLo_ = -kOpenSlope, slopeHi_ = kOpenSlope;
    }
    slopeLo_ = std::max(slopeLo_, (alpha - p_.epsilon - va_) / (t - vt_));
    slopeHi_ = std::min(slopeHi_, (alpha + p_.epsilon - va_) / (t - vt_));
  }
  prevT_ = t, prevA_ = alpha;
  return true;
}

int GreedyPolyline::finish() {
  // The last sample closes the polyline.
  if (hit_ && count_ < p_.layers && Real(out_[count_ - 1].x) < prevT_)
    out_[count_++] = glm::vec2(float(prevT_), float(prevA_));
  return count_;
}

int buildDeepShadowTexel(const RaycastSetup& s, const LightSpace& ls, const FeelerSetup& f,
                         const DeepShadowParams& p, ivec3 res, int i, int j, glm::vec2* out,
                         Real tStopWorld) {
  GreedyPolyline greedy(p, out);
  bool full = false;
  walkDeepShadowTexel(
      s, f, texelSpan(s, ls, f, res, i, j, tStopWorld),
      [&](Real t, Real alpha, bool aboveTau) {
        full = !greedy.push(t, alpha, aboveTau);
        return !full;
      },
      f.thresholdSkip);
  return full ? greedy.count() : greedy.finish();
}

namespace {

Real texelStop(const std::vector<float>* meshDepth, size_t t) {
  return meshDepth ? Real((*meshDepth)[t]) : kNoStop;
}

// The alternatives: every texel's samples collected, then compressed (deep_shadow_compression.h).
void buildCompressedTexels(const RaycastSetup& s, const LightSpace& ls, const FeelerSetup& f,
                           const CompressionSetup& cs, const std::vector<float>* meshDepth,
                           DeepShadowMap& map) {
  const ivec3 res = map.res;
  tbb::parallel_for(0, res.y, [&](int j) {
    TexelSamples samples;
    for (int i = 0; i < res.x; ++i) {
      size_t t = size_t(j) * size_t(res.x) + size_t(i);
      collectTexelSamples(s, ls, f, res, i, j, texelStop(meshDepth, t), samples);
      map.count[t] =
          uint16_t(compressTexel(samples, cs, &map.vertices[t * size_t(map.layers)]).count);
    }
  });
}

}  // namespace

DeepShadowMap buildDeepShadowMap(const RaycastSetup& s, const LightSpace& ls, const FeelerSetup& f,
                                 const DeepShadowParams& p, ivec3 res,
                                 const std::vector<float>* meshDepth) {
  DeepShadowMap map;
  map.res = ivec3(res.x, res.y, 1);
  const CompressionSetup cs = compressionSetup(s, ls, f, p, map.res, meshDepth);
  map.layers = compressionCapacity(cs);
  if (p.compression == DeepCompression::Uncompressed)
    checkMemory({{"technique.compression",
                  "uncompressed deep shadow map (" + std::to_string(map.layers) +
                      " vertices on the longest texel ray)",
                  uint64_t(res.x) * uint64_t(res.y) * uint64_t(map.layers) * sizeof(glm::vec2)}},
                "");
  map.vertices.assign(size_t(res.x) * size_t(res.y) * size_t(map.layers), glm::vec2(0));
  map.count.assign(size_t(res.x) * size_t(res.y), 0);
  if (p.compression != DeepCompression::Greedy) {
    buildCompressedTexels(s, ls, f, cs, meshDepth, map);
  } else {
    tbb::parallel_for(0, res.y, [&](int j) {
      for (int i = 0; i < res.x; ++i) {
        size_t t = size_t(j) * size_t(res.x) + size_t(i);
        map.count[t] = uint16_t(buildDeepShadowTexel(s, ls, f, p, map.res, i, j,
                                                     &map.vertices[t * size_t(p.layers)],
                                                     texelStop(meshDepth, t)));
      }
    });
  }
  map.countWords.assign(map.count.begin(), map.count.end());
  return map;
}

}  // namespace vs
