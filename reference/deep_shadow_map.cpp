#include "deep_shadow_map.h"

#include <tbb/parallel_for.h>

namespace vs {

int buildDeepShadowTexel(const RaycastSetup& s, const LightSpace& ls, const FeelerSetup& f,
                         const DeepShadowParams& p, ivec3 res, int i, int j, glm::vec2* out,
                         Real tStopWorld) {
  // Step 1: the texel's ray against the volume box.
  vec3 originWorld, dirWorld;
  ls.texelRay(i, j, res, originWorld, dirWorld);
  Real tNear, tFar;
  if (!intersectBox(originWorld, dirWorld, s.boxMinWorld, s.boxMaxWorld, tNear, tFar)) return 0;
  const Real tEntry = std::max(tNear, Real(0));
  const int n = std::max(sampleCount(tEntry, std::min(tFar, tStopWorld), f.stepWorld), 0);
  int count = 0;
  Real alpha = 0;  // opacity in front of the current sample
  // The open segment: its start vertex, the admissible slope window, the previous sample.
  Real vt = 0, va = 0, slopeLo = 0, slopeHi = 0, prevT = 0, prevA = 0;
  int segmentStart = 0;
  bool hit = false;
  for (int k = 0; k < n; ++k) {
    Real t = tEntry + Real(k) * f.stepWorld;
    Real intensity = sampleVolume(s.volume, s.texFromWorld(originWorld + t * dirWorld));
    if (!hit) {
      // Step 2: the first hit becomes layer 0.
      if (intensity >= f.tau) {
        hit = true;
        out[count++] = glm::vec2(float(t), float(alpha));
        vt = t, va = alpha, segmentStart = k;
        slopeLo = -Real(1e30), slopeHi = Real(1e30);
        if (count == p.layers) return count;
      }
    } else {
      // Step 3: extend the segment while its chord stays within +-epsilon.
      Real slope = (alpha - va) / (t - vt);
      if (slope < slopeLo || slope > slopeHi || k - segmentStart > p.maxSegmentSamples) {
        out[count++] = glm::vec2(float(prevT), float(prevA));
        if (count == p.layers) return count;
        vt = prevT, va = prevA, segmentStart = k - 1;
        slopeLo = -Real(1e30), slopeHi = Real(1e30);
      }
      slopeLo = std::max(slopeLo, (alpha - p.epsilon - va) / (t - vt));
      slopeHi = std::min(slopeHi, (alpha + p.epsilon - va) / (t - vt));
    }
    prevT = t, prevA = alpha;
    // Step 4: accumulate this sample's absorption for the samples behind it.
    Real a = sampleTransfer(s.transfer, intensity).a;
    if (a > Real(0)) alpha += (Real(1) - alpha) * correctOpacity(a, f.stepRatio);
  }
  // Step 5: the last sample closes the polyline.
  if (hit && count < p.layers && Real(out[count - 1].x) < prevT)
    out[count++] = glm::vec2(float(prevT), float(prevA));
  return count;
}

DeepShadowMap buildDeepShadowMap(const RaycastSetup& s, const LightSpace& ls, const FeelerSetup& f,
                                 const DeepShadowParams& p, ivec3 res,
                                 const std::vector<float>* meshDepth) {
  DeepShadowMap map;
  map.res = ivec3(res.x, res.y, 1);
  map.layers = p.layers;
  map.vertices.assign(size_t(res.x) * size_t(res.y) * size_t(p.layers), glm::vec2(0));
  map.count.assign(size_t(res.x) * size_t(res.y), 0);
  tbb::parallel_for(0, res.y, [&](int j) {
    for (int i = 0; i < res.x; ++i) {
      size_t t = size_t(j) * size_t(res.x) + size_t(i);
      Real tStop = meshDepth ? Real((*meshDepth)[t]) : kNoStop;
      map.count[t] = uint16_t(buildDeepShadowTexel(s, ls, f, p, map.res, i, j,
                                                   &map.vertices[t * size_t(p.layers)], tStop));
    }
  });
  return map;
}

}  // namespace vs
