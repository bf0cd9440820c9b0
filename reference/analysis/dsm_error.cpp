#include "analysis/dsm_error.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>

#include "base/error.h"
#include "analysis/polyline_error.h"
#include "frame/shadow_technique.h"

namespace vs {

const std::vector<std::string>& dsmMapChannels() {
  static const std::vector<std::string> channels = {"linf_sampled", "l1_sampled",  "linf_exact",
                                                    "l1_exact",     "vertices",    "samples",
                                                    "layer_cut",    "segment_cut", "exact_bound"};
  return channels;
}

namespace {

// The compressions of the K table, in its order.
constexpr DeepCompression kTableMethods[] = {DeepCompression::Greedy, DeepCompression::Avsm,
                                             DeepCompression::OpacitySlices};
constexpr int kTableMethodCount = 3;

// One measurement: L-infinity and L1 against the sampled and the exact function.
struct Measure {
  float linf = 0, l1 = 0, linfExact = 0, l1Exact = 0;
};

struct TexelResult {
  int samples = 0;
  Measure own;
  int ownCount = 0;
  bool layerCut = false, segmentCut = false, floorTexel = false;
  double exactBound = 0;
  std::vector<Measure> table;  // [method * kMax + K - 1], then uncompressed
  std::vector<double> floor;   // K = 1..kMax, on floor texels only
};

// The frame's map setup: every parameter of the scene's deep shadow map, nothing built.
struct MapSetup {
  RaycastSetup raycast;
  std::shared_ptr<ShadowState> state;
  ivec3 res{0};
  std::vector<float> meshDepth;  // empty: no meshes
  const std::vector<float>* meshDepthOrNull() const {
    return meshDepth.empty() ? nullptr : &meshDepth;
  }
};

MapSetup mapSetup(const PreparedScene& p) {
  MapSetup m;
  m.raycast = makeRaycastSetup(p);
  m.state = buildShadowState(p, m.raycast, ShadowMode::Exact);
  if (techniqueInfo(m.state->technique).map != MapData::DeepShadowMap)
    throw InputError(p.scene.sourceName, "technique.name",
                     "dsm-error measures a deep shadow map (deep-shadow-map or "
                     "deep-shadow-map-cached), got '" +
                         p.scene.technique.name + "'");
  m.state->lightSpace = namingFile(p.scene.sourceName,
                                   [&] { return sceneLightSpace(p, m.raycast, /*forMaps=*/true); });
  const int r = p.scene.technique.mapResolution;
  m.res = ivec3(r, r, 1);
  if (p.meshes) m.meshDepth = buildMeshDepthMap(*p.meshes, m.state->lightSpace, m.res).depth;
  return m;
}

// The least stride whose subsample has at most kFloorTexelsMax texels.
int defaultFloorStride(ivec3 res) {
  auto perAxis = [](int n, int s) { return n / s + (n % s > s / 2 ? 1 : 0); };
  int s = 1;
  while (int64_t(perAxis(res.x, s)) * perAxis(res.y, s) > kFloorTexelsMax) ++s;
  return s;
}

// The exact alpha at every sample, and its error bound (see the file's top in dsm_error.h).
std::vector<double> exactAlphaAtSamples(const RaycastSetup& s, const ShadowState& st,
                                        const TexelSamples& in, double error, double& bound) {
  const int n = in.size();
  std::vector<double> out(static_cast<size_t>(n));
  const glm::dvec3 origin(in.span.originWorld), dir(in.span.dirWorld);
  const double step = double(st.feeler.stepWorld);
  double transmittance = 1;
  bound = 0;
  for (int k = 0; k < n; ++k) {
    out[size_t(k)] = 1.0 - transmittance;
    if (k + 1 == n) break;
    Estimate e = exactTransmittance(s, st.exact, origin + double(in.t[size_t(k)]) * dir, dir, step,
                                    error / double(n));
    transmittance *= e.value;
    bound += e.error;
  }
  return out;
}

Measure measure(const glm::vec2* v, int count, const TexelSamples& in,
                const std::vector<double>& sampled, const std::vector<double>& exact, double step) {
  PolylineError a = polylineError(v, count, in.t, sampled, step);
  PolylineError b = polylineError(v, count, in.t, exact, step);
  return {float(a.linf), float(a.l1), float(b.linf), float(b.l1)};
}

struct Setups {
  CompressionSetup own, uncompressed;
  std::vector<CompressionSetup> table;  // [method * kMax + K - 1]
  int capacity = 0;
};

Setups compressionSetups(const MapSetup& m, const DsmErrorOptions& o) {
  const ShadowState& st = *m.state;
  auto setup = [&](DeepCompression c) {
    DeepShadowParams p = st.deep;
    p.compression = c;
    return compressionSetup(m.raycast, st.lightSpace, st.feeler, p, m.res, m.meshDepthOrNull());
  };
  Setups r;
  r.own = setup(st.deep.compression);
  r.uncompressed = setup(DeepCompression::Uncompressed);
  const CompressionSetup slices = setup(DeepCompression::OpacitySlices);
  r.capacity = std::max(compressionCapacity(r.own), compressionCapacity(r.uncompressed));
  for (DeepCompression c : kTableMethods)
    for (int k = 1; k <= o.kMax; ++k) {
      CompressionSetup cs = c == DeepCompression::OpacitySlices ? slices : setup(c);
      cs.params.compression = c;
      cs.params.layers = k;
      r.capacity = std::max(r.capacity, compressionCapacity(cs));
      r.table.push_back(cs);
    }
  return r;
}

TexelResult analyseTexel(const MapSetup& m, const Setups& setups, const DsmErrorOptions& o, int i,
                         int j, bool floorTexel, TexelSamples& samples,
                         std::vector<glm::vec2>& buffer) {
  const ShadowState& st = *m.state;
  TexelResult r;
  const size_t texel = size_t(j) * size_t(m.res.x) + size_t(i);
  collectTexelSamples(m.raycast, st.lightSpace, st.feeler, m.res, i, j,
                      m.meshDepth.empty() ? kNoStop : Real(m.meshDepth[texel]), samples);
  r.samples = samples.size();
  if (r.samples == 0) return r;
  const double step = double(st.feeler.stepWorld);
  const std::vector<double> sampled(samples.alpha.begin(), samples.alpha.end());
  const std::vector<double> exact =
      exactAlphaAtSamples(m.raycast, st, samples, o.exactError, r.exactBound);
  CompressedTexel own = compressTexel(samples, setups.own, buffer.data());
  r.own = measure(buffer.data(), own.count, samples, sampled, exact, step);
  r.ownCount = own.count, r.layerCut = own.layerCut, r.segmentCut = own.segmentCut;
  for (const CompressionSetup& cs : setups.table) {
    int count = compressTexel(samples, cs, buffer.data()).count;
    r.table.push_back(measure(buffer.data(), count, samples, sampled, exact, step));
  }
  int count = compressTexel(samples, setups.uncompressed, buffer.data()).count;
  r.table.push_back(measure(buffer.data(), count, samples, sampled, exact, step));
  r.floorTexel = floorTexel;
  if (floorTexel) r.floor = optimalLinfFloor(samples, o.kMax);
  return r;
}

// Mean, 99th percentile (nearest rank) and max of `v` (0 when empty).
void summarise(std::vector<double> v, double& mean, double& p99, double& max) {
  mean = p99 = max = 0;
  if (v.empty()) return;
  double sum = 0;
  for (double x : v) sum += x;  // in texel order: the same sum whatever the thread count
  mean = sum / double(v.size());
  std::sort(v.begin(), v.end());
  max = v.back();
  p99 = v[size_t(std::ceil(0.99 * double(v.size()))) - 1];
}

template <class Get>
DsmMethodRow methodRow(const std::string& method, int k, const std::vector<TexelResult>& texels,
                       Get&& get) {
  DsmMethodRow row;
  row.method = method, row.k = k;
  std::vector<double> linf, l1, linfExact, l1Exact, floorLinf;
  for (const TexelResult& t : texels) {
    if (t.samples == 0) continue;
    Measure m = get(t);
    linf.push_back(m.linf), l1.push_back(m.l1);
    linfExact.push_back(m.linfExact), l1Exact.push_back(m.l1Exact);
    if (t.floorTexel) floorLinf.push_back(m.linf);
  }
  row.texels = int(linf.size());
  double unused = 0;
  summarise(linf, row.linfMean, row.linfP99, row.linfMax);
  summarise(l1, row.l1Mean, unused, unused);
  summarise(linfExact, row.linfExactMean, unused, row.linfExactMax);
  summarise(l1Exact, row.l1ExactMean, unused, unused);
  summarise(floorLinf, row.floorTexelsLinfMean, unused, row.floorTexelsLinfMax);
  return row;
}

DsmMethodRow floorRow(int k, const std::vector<TexelResult>& texels) {
  DsmMethodRow row;
  row.method = "optimal", row.k = k;
  std::vector<double> linf;
  for (const TexelResult& t : texels)
    if (t.samples > 0 && t.floorTexel) linf.push_back(t.floor[size_t(k - 1)]);
  row.texels = int(linf.size());
  summarise(linf, row.linfMean, row.linfP99, row.linfMax);
  row.floorTexelsLinfMean = row.linfMean, row.floorTexelsLinfMax = row.linfMax;
  return row;
}

Image texelMaps(ivec3 res, const std::vector<TexelResult>& texels) {
  Image img;
  img.width = res.x, img.height = res.y;
  img.channels = dsmMapChannels();
  img.pixels.assign(size_t(res.x) * size_t(res.y) * img.channels.size(), 0.0f);
  for (int j = 0; j < res.y; ++j)
    for (int i = 0; i < res.x; ++i) {
      const TexelResult& t = texels[size_t(j) * size_t(res.x) + size_t(i)];
      const float values[] = {
          t.own.linf,         t.own.l1,         t.own.linfExact,   t.own.l1Exact,
          float(t.ownCount),  float(t.samples), float(t.layerCut), float(t.segmentCut),
          float(t.exactBound)};
      for (size_t c = 0; c < img.channels.size(); ++c) img.at(i, res.y - 1 - j, int(c)) = values[c];
    }
  return img;
}

}  // namespace

DsmErrorReport analyseDeepShadowError(const PreparedScene& p, const DsmErrorOptions& o) {
  const MapSetup m = mapSetup(p);
  const Setups setups = compressionSetups(m, o);
  const int stride = o.floorStride > 0 ? o.floorStride : defaultFloorStride(m.res);
  std::vector<TexelResult> texels(size_t(m.res.x) * size_t(m.res.y));
  std::atomic<size_t> rowsDone{0};
  tbb::parallel_for(0, m.res.y, [&](int j) {
    TexelSamples samples;
    std::vector<glm::vec2> buffer(size_t(setups.capacity));
    for (int i = 0; i < m.res.x; ++i) {
      const bool floorTexel = i % stride == stride / 2 && j % stride == stride / 2;
      texels[size_t(j) * size_t(m.res.x) + size_t(i)] =
          analyseTexel(m, setups, o, i, j, floorTexel, samples, buffer);
    }
    if (o.progress) o.progress(++rowsDone, size_t(m.res.y));
  });

  DsmErrorReport r;
  r.width = m.res.x, r.height = m.res.y;
  r.floorStride = stride;
  r.maps = texelMaps(m.res, texels);
  const DeepShadowParams& own = m.state->deep;
  r.own = methodRow(deepCompressionName(own.compression), own.layers, texels,
                    [](const TexelResult& t) { return t.own; });
  for (int c = 0; c < kTableMethodCount; ++c)
    for (int k = 1; k <= o.kMax; ++k) {
      const size_t index = size_t(c * o.kMax + k - 1);
      r.rows.push_back(methodRow(deepCompressionName(kTableMethods[c]), k, texels,
                                 [&](const TexelResult& t) { return t.table[index]; }));
    }
  for (int k = 1; k <= o.kMax; ++k) r.rows.push_back(floorRow(k, texels));
  const size_t last = size_t(kTableMethodCount * o.kMax);
  r.rows.push_back(methodRow("uncompressed", compressionCapacity(setups.uncompressed), texels,
                             [&](const TexelResult& t) { return t.table[last]; }));
  double samplesSum = 0;
  for (const TexelResult& t : texels) {
    if (t.samples == 0) continue;
    ++r.texelsMeasured;
    r.layerCutTexels += t.layerCut, r.segmentCutTexels += t.segmentCut;
    r.floorTexels += t.floorTexel;
    samplesSum += t.samples;
    r.samplesMax = std::max(r.samplesMax, t.samples);
    r.exactBoundMax = std::max(r.exactBoundMax, t.exactBound);
  }
  r.samplesMean = r.texelsMeasured ? samplesSum / r.texelsMeasured : 0;
  return r;
}

}  // namespace vs
