// @brief Deep shadow maps for semi-transparent occluders (the paper's section 3.3). Per map
// texel the accumulated-alpha function along the light ray is approximated by a polyline of at
// most `layers` vertices (distance, alpha):
// - vertex 0 is the first hit (the first sample with intensity >= tau) with the alpha
//   accumulated in front of it since the ray entered the volume;
// - walking on, the segment from the last vertex grows sample by sample while the chord from
//   that vertex to the current sample stays within +-epsilon of every sample in between (an
//   O(1) test: the chord's slope must lie in the running window of admissible slopes); when it
//   no longer does, or the segment would exceed `max_segment_samples`, the previous sample
//   becomes the next vertex;
// - the last sample of the ray closes the polyline if layers remain; past the last vertex alpha
//   stays constant (the paper's Figure 5 artifacts when layers run out).
// Alpha at a sample is the opacity between the light and that sample (the sample itself not
// included), so 1 - alpha is what a feeler from that sample would see. Lookup: the texel
// containing the point, linear interpolation between the vertices around its light distance
// less the bias, S = 1 - alpha. The GPU writes the layers into 4 RGBA targets, two (distance,
// alpha) a target.
#pragma once

#include <algorithm>
#include <string>
#include <vector>

#include "march/light_space.h"
#include "techniques/shadow_rays.h"

namespace vs {

// How the texel's sampled function becomes its polyline (`technique.compression`): the
// paper's greedy epsilon build above, or an alternative from deep_shadow_compression.h.
enum class DeepCompression { Greedy, Avsm, OpacitySlices, Uncompressed };
DeepCompression parseDeepCompression(const std::string& name);  // InputError on an unknown name
const char* deepCompressionName(DeepCompression c);

struct DeepShadowParams {
  Real epsilon = Real(0.01);
  int layers = 8;
  int maxSegmentSamples = 255;
  DeepCompression compression = DeepCompression::Greedy;
};

// The part of a texel's ray inside the volume box that the map build samples: n samples at
// tEntry + k stepWorld (n = 0 when the ray misses the box).
struct TexelSpan {
  vec3 originWorld{0}, dirWorld{0, 0, 1};
  Real tEntry = 0;
  int n = 0;
};
VS_INLINE TexelSpan texelSpan(const RaycastSetup& s, const LightSpace& ls, const FeelerSetup& f,
                              ivec3 res, int i, int j, Real tStopWorld) {
  TexelSpan r;
  ls.texelRay(i, j, res, r.originWorld, r.dirWorld);
  Real tNear, tFar;
  if (!intersectBox(r.originWorld, r.dirWorld, s.boxMinWorld, s.boxMaxWorld, tNear, tFar)) return r;
  r.tEntry = std::max(tNear, Real(0));
  r.n = std::max(sampleCount(r.tEntry, std::min(tFar, tStopWorld), f.stepWorld), 0);
  return r;
}

// Walks the texel's ray as the map build samples it: visit(t, alpha, aboveTau) for every feeler
// sample of its span in order, t its light distance, alpha the opacity in front of it, aboveTau
// whether its intensity reaches tau; stops early when visit returns false. Samples at or past
// tStopWorld (an opaque mesh) are not on the ray. With `beforeHit` (f.thresholdSkip: blocks
// below tau of alpha 0), the samples before the first one reaching tau that lie in its blocks
// are not visited: only for a visitor that does nothing with them (GreedyPolyline, whose
// polyline starts at the first hit), since they leave alpha unchanged.
template <class Visit>
void walkDeepShadowTexel(const RaycastSetup& s, const FeelerSetup& f, const TexelSpan& span,
                         Visit&& visit, const EmptySpaceGrid* beforeHit = nullptr) {
  Real alpha = 0;  // opacity in front of the current sample
  bool hit = false;
  uint64_t jumped = 0;
  const vec3 uO = s.texFromWorld(span.originWorld) * s.dimsReal - Real(0.5);
  const vec3 uD = span.dirWorld * s.invExtentWorld * s.dimsReal;
  for (int k = 0; k < span.n; ++k) {
    Real t = span.tEntry + Real(k) * f.stepWorld;
    vec3 texCoord = s.texFromWorld(span.originWorld + t * span.dirWorld);
    if (beforeHit && !hit) {
      const int next = std::min(jumpPastBlock(*beforeHit, texCoord * s.dimsReal - Real(0.5), uO, uD,
                                              span.tEntry, f.stepWorld, k),
                                span.n);
      if (next > k) {
        jumped += uint64_t(next - k);
        k = next - 1;
        continue;
      }
    }
    Real intensity = sampleVolume(s.volume, texCoord);
    hit = hit || intensity >= f.tau;
    if (!visit(t, alpha, intensity >= f.tau)) break;
    // Accumulate this sample's absorption for the samples behind it.
    Real a = sampleTransfer(s.transfer, intensity).a;
    if (a > Real(0)) alpha += (Real(1) - alpha) * correctOpacity(a, f.stepRatio);
  }
  if (beforeHit) countTexelSkips(f, jumped, span.n);
}

// The paper's greedy epsilon build, fed one sample at a time (the description at the top of
// this file): push() each sample in order while it returns true, then finish().
class GreedyPolyline {
 public:
  GreedyPolyline(const DeepShadowParams& p, glm::vec2* out) : p_(p), out_(out) {}
  // False once every layer is used (later samples cannot change the polyline).
  bool push(Real t, Real alpha, bool aboveTau);
  // Closes the polyline at the last sample pushed if layers remain; returns the vertex count.
  int finish();
  int count() const { return count_; }
  // A vertex was placed because the segment reached max_segment_samples while its chord still
  // fitted within epsilon.
  bool segmentCapCut() const { return segmentCut_; }

 private:
  DeepShadowParams p_;
  glm::vec2* out_;
  int count_ = 0, k_ = 0, segmentStart_ = 0;
  bool hit_ = false, segmentCut_ = false;
  // The open segment: its start vertex, the admissible slope window, the previous sample.
  Real vt_ = 0, va_ = 0, slopeLo_ = 0, slopeHi_ = 0, prevT_ = 0, prevA_ = 0;
};

struct DeepShadowMap {
  ivec3 res{0};
  int layers = 0;
  std::vector<glm::vec2> vertices;  // [texel][layer]: (light distance, alpha)
  std::vector<uint16_t> count;      // vertices used per texel
  // `count` as 32-bit words, which the SIMD march gathers (hasCountWords: filled with `count`).
  std::vector<int32_t> countWords;
  const glm::vec2* texel(int i, int j) const {
    return &vertices[(size_t(j) * size_t(res.x) + size_t(i)) * size_t(layers)];
  }
  int countAt(int i, int j) const { return count[size_t(j) * size_t(res.x) + size_t(i)]; }
  bool hasCountWords() const { return countWords.size() == count.size(); }
};

// A shadow factor that is exactly deepShadowLookup(*map, *lightSpace, biasWorld, p) of a
// directional light (technique deep-shadow-map, discrete, without meshes: plainDeepMapOf): the
// SIMD march looks such maps up in lanes.
struct PlainDeepMap {
  const DeepShadowMap* map = nullptr;
  const LightSpace* lightSpace = nullptr;
  Real biasWorld = 0;
};

// Builds the polyline of one texel into `out` (room for p.layers vertices); returns its length.
// An opaque mesh at light distance tStopWorld ends the texel's ray: only samples before it
// count (the mesh itself is the separate mesh depth test, see mesh_shadow.h).
int buildDeepShadowTexel(const RaycastSetup& s, const LightSpace& ls, const FeelerSetup& f,
                         const DeepShadowParams& p, ivec3 res, int i, int j, glm::vec2* out,
                         Real tStopWorld = kNoStop);

// `meshDepth` (null: no meshes) gives each texel's tStopWorld. A non-greedy p.compression
// builds through deep_shadow_compression.h; `uncompressed` sizes the layers to the longest ray.
DeepShadowMap buildDeepShadowMap(const RaycastSetup& s, const LightSpace& ls, const FeelerSetup& f,
                                 const DeepShadowParams& p, ivec3 res,
                                 const std::vector<float>* meshDepth = nullptr);

// Alpha of a polyline at light distance d.
VS_INLINE Real deepShadowAlpha(const glm::vec2* v, int count, Real d) {
  if (count == 0) return Real(0);
  if (d <= Real(v[0].x)) return Real(v[0].y);
  for (int k = 1; k < count; ++k)
    if (d < Real(v[k].x)) {
      Real w = (d - Real(v[k - 1].x)) / (Real(v[k].x) - Real(v[k - 1].x));
      return lerp(Real(v[k - 1].y), Real(v[k].y), w);
    }
  return Real(v[count - 1].y);
}

// `biasWorld` moves the lookup towards the light, out of the receiver's own surface shell.
VS_INLINE Real deepShadowLookup(const DeepShadowMap& map, const LightSpace& ls, Real biasWorld,
                                vec3 pWorld, int* layersUsed = nullptr) {
  // Step 1: the texel containing the point.
  vec2 xy = ls.mapFromWorld(pWorld, map.res);
  int i = std::clamp(int(std::floor(xy.x)), 0, map.res.x - 1);
  int j = std::clamp(int(std::floor(xy.y)), 0, map.res.y - 1);
  // Step 2: interpolate the polyline at the point's light distance.
  int count = map.countAt(i, j);
  if (layersUsed) *layersUsed = count;
  return Real(1) - deepShadowAlpha(map.texel(i, j), count, ls.lightDistance(pWorld) - biasWorld);
}

}  // namespace vs
