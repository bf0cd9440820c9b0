#include "parity.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <xmmintrin.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>

#include "base/clock.h"
#include "base/error.h"
#include "frame/pixel_driver.h"
#include "gpu_error.h"
#include "scene/camera.h"

namespace vs::gpu {
namespace {

// The channels held to the colour tolerances (all in [0,1]).
bool isUnitChannel(const std::string& c) {
  return c == "R" || c == "G" || c == "B" || c == "A" || c == "opacity" || c == "shadow";
}

// Techniques whose shadow factor is a transmittance along a sampled light path.
bool transmittanceShadow(Technique t) {
  return techniqueInfo(t).parity == ParityShadow::Transmittance;
}

// Techniques whose shadow factor is a count of binary tests (0/1, or k/pcf^2).
bool thresholdShadow(Technique t) {
  return techniqueInfo(t).parity == ParityShadow::ThresholdCount;
}

// Ends the march once `flag` is set: the re-march needs only whether a query touched a
// differing outcome.
struct StopWhen : NoMarchObserver {
  const bool& flag;
  bool done() const { return flag; }
};

// Records a pixel's march for the trace, sample by sample, as marchStep computed it.
struct TraceRecorder : NoMarchObserver {
  PixelTrace& out;
  void begin(const RayMarch& r) {
    out.hit = r.n > 0;
    out.tEntry = float(r.tEntry);
    out.sampleCount = r.n;
  }
  void sample(const MarchSample& m) {
    SampleTrace t;
    t.i = m.i;
    t.t = float(m.t);
    t.intensity = float(m.intensity);
    t.rgba = glm::vec4(m.rgba);
    t.alpha = float(m.alpha);
    t.shadow = float(m.shadow);
    t.layers = float(m.layers);
    t.dst = glm::vec4(m.dst);
    out.samples.push_back(t);
  }
  void end(const RayMarch& r) {
    out.end = r.i;
    out.endOpacity = float(r.dst.a);
  }
};

}  // namespace

ScopedFlushDenormals::ScopedFlushDenormals() : saved_(_mm_getcsr()) {
  _mm_setcsr(saved_ | 0x8040u);  // FTZ (bit 15) and DAZ (bit 6)
}
ScopedFlushDenormals::~ScopedFlushDenormals() { _mm_setcsr(saved_); }

ParityTolerance parseParityTolerance(const nlohmann::json& obj, const std::string& file,
                                     ParityTolerance base) {
  if (!obj.is_object()) throw InputError(file, "parity", "expected an object");
  ParityTolerance t = base;
  const std::pair<const char*, double*> keys[] = {{"abs_error", &t.absError},
                                                  {"max_share_over", &t.maxShareOver},
                                                  {"max_abs", &t.maxAbs},
                                                  {"max_mean_abs", &t.maxMeanAbs},
                                                  {"max_discrete_share", &t.maxDiscreteShare},
                                                  {"noise_ulps_per_sample", &t.noiseUlpsPerSample}};
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    double* target = nullptr;
    for (const auto& [k, p] : keys)
      if (it.key() == k) target = p;
    if (!target)
      throw InputError(file, "parity." + it.key(),
                       "unknown key (abs_error, max_share_over, max_abs, max_mean_abs, "
                       "max_discrete_share, noise_ulps_per_sample)");
    if (!it.value().is_number() || !(it.value().get<double>() >= 0.0))
      throw InputError(file, "parity." + it.key(), "expected a number >= 0");
    *target = it.value().get<double>();
  }
  return t;
}

ParityTolerance parityToleranceFor(const std::string& scene) {
  if (scene.rfind("builtin:", 0) == 0) {
    // The built-in scenes' tolerances. All hold to the defaults (README, "Parity", for the
    // measurements). `mixed` needed a larger share of discrete-event pixels while the pixels
    // reached by one mesh-depth texel's outcome counted there; that outcome now counts once,
    // as a texel of the shadow data. A row is where one would be loosened, with the
    // measurement that justifies it.
    static const std::map<std::string, ParityTolerance> table = {{"synthetic", ParityTolerance{}},
                                                                 {"balls", ParityTolerance{}},
                                                                 {"engine", ParityTolerance{}},
                                                                 {"cloud", ParityTolerance{}},
                                                                 {"mixed", ParityTolerance{}}};
    auto it = table.find(scene.substr(8));
    if (it == table.end()) throw InputError(scene, "", "no parity tolerance for this scene");
    return it->second;
  }
  const nlohmann::json doc = readJsonFile(scene);
  if (!doc.is_object()) throw InputError(scene, "", "a scene must be a JSON object");
  return doc.contains("parity") ? parseParityTolerance(doc["parity"], scene) : ParityTolerance{};
}

nlohmann::json ParityReport::toJson() const {
  nlohmann::json ch = nlohmann::json::array();
  for (const ChannelStats& c : channels)
    ch.push_back({{"channel", c.name},
                  {"max_abs", c.maxAbs},
                  {"mean_abs", c.meanAbs},
                  {"rmse", c.rmse},
                  {"psnr_db", std::isinf(c.psnr) ? nlohmann::json("inf") : nlohmann::json(c.psnr)},
                  {"pixels_over_tolerance", c.over},
                  {"pixels_differing", c.differing}});
  nlohmann::json loc = nlohmann::json::array();
  for (const Localization& l : localized)
    loc.push_back({{"pixel", {l.px, l.py}},
                   {"why", l.why},
                   {"found", l.found},
                   {"sample", l.sample},
                   {"stage", l.stage},
                   {"detail", l.detail},
                   {"samples_compared", l.compared},
                   {"bitwise_equal",
                    {{"t", l.bitwiseT},
                     {"field", l.bitwiseField},
                     {"transfer", l.bitwiseTransfer},
                     {"alpha", l.bitwiseAlpha},
                     {"shadow", l.bitwiseShadow},
                     {"dst", l.bitwiseDst}}}});
  nlohmann::json data = nlohmann::json::array();
  for (const ShadowDataDiff& d : shadowData)
    data.push_back({{"what", d.what},
                    {"texels", d.texels},
                    {"differing", d.differing},
                    {"event_differs", d.eventDiffers},
                    {"max_abs", d.maxAbs}});
  return {{"width", width},
          {"height", height},
          {"shadow_data", data},
          {"pass", pass()},
          {"failures", failures},
          {"channels", ch},
          {"discrete_event_pixels",
           {{"first_hit", discrete.hit},
            {"samples", discrete.samples},
            {"shadow_test", discrete.shadow},
            {"layers", discrete.layers},
            {"mesh_triangle", discrete.mesh},
            {"shadow_data", discrete.shadowData},
            {"primary", discrete.primary},
            {"any", discrete.any}}},
          {"worst_non_discrete", {{"abs", worstAbs}, {"pixel", {worstX, worstY}}}},
          {"noise", {{"ulps_per_sample", worstUlpsPerSample}, {"pixel", {noiseX, noiseY}}}},
          {"localized", loc}};
}

// A mesh depth texel's outcome: hit or not, and which surface (another triangle's depth, not
// float noise of the same one's).
static bool meshDepthEventDiffers(float a, float b) {
  if ((a == kNoHit) != (b == kNoHit)) return true;
  return a != kNoHit && std::abs(a - b) > 1e-3f * std::max(1.0f, std::abs(a));
}

// A deep-shadow texel's outcome: its vertex count, or a vertex at another light distance (the
// distances are sample positions, so a different one is a segment break placed elsewhere by the
// slope-window test). Equal outcomes leave only the vertices' alphas, float noise.
static bool deepTexelEventDiffers(const DeepShadowMap& cpu, const GpuShadowData& gpu, size_t k) {
  const size_t texels = gpu.deepCount.size();
  const int count = cpu.count[k];
  if (float(count) != gpu.deepCount[k]) return true;
  for (int v = 0; v < count; ++v) {
    const glm::vec4& pair = gpu.deepLayers[size_t(v / 2) * texels + k];
    const float gpuDistance = v % 2 == 0 ? pair.x : pair.z;
    if (cpu.vertices[k * size_t(cpu.layers) + size_t(v)].x != gpuDistance) return true;
  }
  return false;
}

// An opaque shadow volume's cell is a threshold test (0 or 1 where no mesh blends in): any
// difference is an outcome, not noise.
static bool opaqueCellEventDiffers(float a, float b) { return a != b; }

bool shadowVolumeCellsAreOutcomes(Technique technique, const std::string& build) {
  return techniqueInfo(technique).parity == ParityShadow::ThresholdCells && build != "sweep";
}

ShadowDataEvents shadowDataEventPixels(const PreparedScene& p, const ShadowState& st,
                                       const GpuShadowData& gpu) {
  // Step 1: the texels and cells whose outcome differs.
  const ivec3 res = st.meshMap.res;
  std::vector<uint8_t> meshTexel;
  size_t differing = 0;
  if (st.meshes && gpu.meshDepth.size() == st.meshMap.depth.size()) {
    meshTexel.assign(st.meshMap.depth.size(), 0);
    for (size_t k = 0; k < meshTexel.size(); ++k)
      if (meshDepthEventDiffers(st.meshMap.depth[k], gpu.meshDepth[k]))
        meshTexel[k] = 1, ++differing;
  }
  std::vector<uint8_t> deepTexel;
  if (usesMap(st.technique) && !gpu.deepCount.empty() &&
      st.deepMap.count.size() == gpu.deepCount.size()) {
    deepTexel.assign(gpu.deepCount.size(), 0);
    for (size_t k = 0; k < deepTexel.size(); ++k)
      if (deepTexelEventDiffers(st.deepMap, gpu, k)) deepTexel[k] = 1, ++differing;
  }
  // A shadow map's lookup is a depth test per PCF texel: any texel not bitwise equal can tip it.
  bool mapTexels = false;
  if (techniqueInfo(st.technique).map == MapData::ShadowMap &&
      gpu.shadowMap.size() == st.map.depth.size())
    for (size_t k = 0; k < gpu.shadowMap.size() && !mapTexels; ++k)
      mapTexels = std::memcmp(&st.map.depth[k], &gpu.shadowMap[k], sizeof(float)) != 0;
  const bool opaqueCells = shadowVolumeCellsAreOutcomes(st.technique, p.scene.technique.build) &&
                           gpu.shadowVolume.size() == st.volume.factor.size();
  size_t opaqueCellEvents = 0;
  if (opaqueCells)
    for (size_t k = 0; k < gpu.shadowVolume.size(); ++k)
      opaqueCellEvents += st.volume.cellBuilt(k) &&
                          opaqueCellEventDiffers(st.volume.factor[k], gpu.shadowVolume[k]);
  if (differing == 0 && opaqueCellEvents == 0 && !mapTexels) return {};  // nothing can differ
  const RaycastSetup s = makeRaycastSetup(p);
  const LightSpace& ls = st.lightSpace;
  ShadowMap gpuMesh{st.meshMap.res, gpu.meshDepth}, gpuMap{st.map.res, gpu.shadowMap};
  auto texelOf = [&](vec3 q, ivec3 r) {
    vec2 xy = ls.mapFromWorld(q, r);
    int i = std::clamp(int(std::floor(xy.x)), 0, r.x - 1);
    int j = std::clamp(int(std::floor(xy.y)), 0, r.y - 1);
    return size_t(j) * size_t(r.x) + size_t(i);
  };
  auto meshDiffers = [&](vec3 q, Real bias) {
    return !meshTexel.empty() && meshTexel[texelOf(q, res)] != 0 &&
           meshShadowLookup(st.meshMap, ls, bias, q) != meshShadowLookup(gpuMesh, ls, bias, q);
  };
  // Step 2: whether the uncached factor at a point can differ because of those texels: the mesh
  // test with the CPU's map against the GPU's; for a deep shadow map also its texel's outcome;
  // the shadow map compares its lookups (PCF included).
  auto uncachedDiffers = [&](vec3 q) {
    switch (techniqueInfo(st.technique).lookup) {
      case ShadowLookup::ShadowMap:
        return shadowMapLookup(st.map, ls, st.pcf, st.biasWorld, q) !=
               shadowMapLookup(gpuMap, ls, st.pcf, st.biasWorld, q);
      case ShadowLookup::DeepShadowMap:
        return (!deepTexel.empty() && deepTexel[texelOf(q, st.deepMap.res)] != 0) ||
               meshDiffers(q, st.biasWorld);
      case ShadowLookup::One:
      case ShadowLookup::FeelerOpaque:
      case ShadowLookup::FeelerTransmittance:
        break;
    }
    return meshDiffers(q, st.feeler.offsetWorld);
  };
  // Cached techniques: the cells whose stored factor can differ, then the 8 cells a lookup
  // blends.
  std::vector<uint8_t> cell;
  const ivec3 cres = st.volume.res;
  if (isCached(st.technique)) {
    cell.assign(size_t(cres.x) * cres.y * cres.z, 0);
    tbb::parallel_for(0, cres.z, [&](int z) {
      for (int y = 0; y < cres.y; ++y)
        for (int x = 0; x < cres.x; ++x) {
          const size_t k = (size_t(z) * cres.y + y) * cres.x + x;
          cell[k] = uncachedDiffers(shadowCellWorld(s, cres, x, y, z)) ||
                    (opaqueCells && st.volume.cellBuilt(k) &&
                     opaqueCellEventDiffers(st.volume.factor[k], gpu.shadowVolume[k]));
        }
    });
  }
  auto queryDiffers = [&](vec3 q) {
    if (!isCached(st.technique) || !insideBox(s, q)) return uncachedDiffers(q);
    vec3 u = s.texFromWorld(q) * vec3(cres) - Real(0.5);
    ivec3 b = ivec3(glm::floor(u));
    for (int dz = 0; dz < 2; ++dz)
      for (int dy = 0; dy < 2; ++dy)
        for (int dx = 0; dx < 2; ++dx) {
          ivec3 c = glm::clamp(b + ivec3(dx, dy, dz), ivec3(0), cres - 1);
          if (cell[(size_t(c.z) * cres.y + c.y) * cres.x + c.x]) return true;
        }
    return false;
  };
  // Step 3: every pixel's shadow queries, by the reference's own march.
  const RenderDesc& rd = p.scene.render;
  const Camera camera = makeCamera(p.scene.camera, p.volume.extentWorld(), rd.width, rd.height);
  std::vector<uint8_t> mask(size_t(rd.width) * size_t(rd.height), 0);
  withShadowFunction(st, s, [&](auto shadowFn) {
    tbb::parallel_for(0, rd.height, [&](int y) {
      for (int x = 0; x < rd.width; ++x) {
        bool touched = false;
        auto watching = [&](vec3 q, int* layers) {
          touched = touched || queryDiffers(q);
          return shadowFn(q, layers);
        };
        vec3 o, d;
        camera.generateRay(x, y, o, d);
        RayCounters counters;
        drivePixel(s, p.meshes.get(), o, d, counters, watching, StopWhen{{}, touched});
        mask[size_t(y) * size_t(rd.width) + size_t(x)] = touched;
      }
    });
  });
  return {std::move(mask), std::move(cell)};
}

double envelopeSamples(double primarySamples, double lightDistanceWorld, const EnvelopeCounts& c) {
  return std::max(primarySamples, 0.0) +
         std::max(lightDistanceWorld, 0.0) * c.lightSamplesPerWorld + c.pixelSamples;
}

EnvelopeCounts envelopeCountsFor(const PreparedScene& p, const ShadowState& st) {
  EnvelopeCounts c;
  if (transmittanceShadow(st.technique)) c.lightSamplesPerWorld = 1.0 / double(st.feeler.stepWorld);
  if (p.meshes) c.pixelSamples += 1.0 + p.scene.shading.shininess;
  return c;
}

ParityReport compareImages(const Image& cpu, const Image& gpu, const ParityTolerance& tol,
                           Technique technique, const std::vector<uint8_t>& shadowDataEvents,
                           const EnvelopeCounts& counts) {
  if (cpu.width != gpu.width || cpu.height != gpu.height || cpu.channels != gpu.channels)
    throw GpuError("the GPU image's size or channels differ from the reference's");
  ParityReport r;
  r.width = cpu.width;
  r.height = cpu.height;
  const size_t pixels = size_t(cpu.width) * cpu.height;
  const int depthC = cpu.channelIndex("depth"), samplesC = cpu.channelIndex("samples"),
            shadowC = cpu.channelIndex("shadow"), layersC = cpu.channelIndex("layers"),
            meshC = cpu.channelIndex("mesh_triangle"), lightC = cpu.channelIndex("light_distance");
  // Step 1: the discrete events, per pixel.
  r.discreteMask.assign(pixels, 0);
  for (int y = 0; y < cpu.height; ++y)
    for (int x = 0; x < cpu.width; ++x) {
      float dc = cpu.at(x, y, depthC), dg = gpu.at(x, y, depthC);
      bool hit = (dc >= 0) != (dg >= 0) || std::abs(dc - dg) > 1e-4f * std::max(1.0f, std::abs(dc));
      bool samples = cpu.at(x, y, samplesC) != gpu.at(x, y, samplesC);
      bool shadow = thresholdShadow(technique) &&
                    std::abs(cpu.at(x, y, shadowC) - gpu.at(x, y, shadowC)) > 1e-6f;
      bool layers = cpu.at(x, y, layersC) != gpu.at(x, y, layersC);
      bool mesh = cpu.at(x, y, meshC) != gpu.at(x, y, meshC);
      bool shadowData = !shadowDataEvents.empty() && shadowDataEvents[size_t(y) * cpu.width + x];
      r.discrete.hit += hit;
      r.discrete.mesh += mesh;
      r.discrete.shadowData += shadowData;
      r.discrete.samples += samples;
      r.discrete.shadow += shadow;
      r.discrete.layers += layers;
      r.discrete.primary += hit || samples || shadow || layers || mesh;
      if (hit || samples || shadow || layers || mesh || shadowData) {
        ++r.discrete.any;
        r.discreteMask[size_t(y) * cpu.width + x] = 1;
      }
    }
  // Step 2: error statistics per channel, over every pixel.
  for (size_t c = 0; c < cpu.channels.size(); ++c) {
    ChannelStats s;
    s.name = cpu.channels[c];
    double sum = 0, sumSq = 0;
    for (int y = 0; y < cpu.height; ++y)
      for (int x = 0; x < cpu.width; ++x) {
        float a = cpu.at(x, y, int(c)), b = gpu.at(x, y, int(c));
        double d = std::abs(double(a) - double(b));
        if (a != b) ++s.differing;
        sum += d;
        sumSq += d * d;
        s.maxAbs = std::max(s.maxAbs, d);
        // The coarse net counts the pixels no discrete event explains: an event's pixels are
        // bounded by its own share (max_discrete_share), once where it arises.
        const bool event = r.discreteMask[size_t(y) * cpu.width + x];
        if (d > tol.absError && !event) ++s.over;
        if (!isUnitChannel(s.name) || event) continue;
        if (d > r.worstAbs) {
          r.worstAbs = d;
          r.worstX = x;
          r.worstY = y;
        }
        const double ulps =
            d / (kFloatUlp * envelopeSamples(cpu.at(x, y, samplesC), cpu.at(x, y, lightC), counts));
        if (ulps > r.worstUlpsPerSample) {
          r.worstUlpsPerSample = ulps;
          r.noiseX = x;
          r.noiseY = y;
        }
      }
    s.meanAbs = sum / double(pixels);
    s.rmse = std::sqrt(sumSq / double(pixels));
    s.psnr = s.rmse > 0 ? 20.0 * std::log10(1.0 / s.rmse) : std::numeric_limits<double>::infinity();
    r.channels.push_back(s);
  }
  // Step 3: the tolerances.
  char buf[256];
  for (const ChannelStats& s : r.channels) {
    if (!isUnitChannel(s.name)) continue;
    double share = double(s.over) / double(pixels);
    if (share > tol.maxShareOver) {
      std::snprintf(buf, sizeof buf, "%s: %.4f%% of pixels over %.3g (allowed %.4f%%)",
                    s.name.c_str(), 100 * share, tol.absError, 100 * tol.maxShareOver);
      r.failures.push_back(buf);
    }
    if (s.meanAbs > tol.maxMeanAbs) {
      std::snprintf(buf, sizeof buf, "%s: mean abs %.3g (allowed %.3g)", s.name.c_str(), s.meanAbs,
                    tol.maxMeanAbs);
      r.failures.push_back(buf);
    }
  }
  if (r.worstAbs > tol.maxAbs) {
    std::snprintf(buf, sizeof buf,
                  "pixel (%d, %d) differs by %.3g off any discrete event (allowed %.3g)", r.worstX,
                  r.worstY, r.worstAbs, tol.maxAbs);
    r.failures.push_back(buf);
  }
  if (r.worstUlpsPerSample > tol.noiseUlpsPerSample) {
    std::snprintf(buf, sizeof buf,
                  "pixel (%d, %d) off any discrete event differs by %.3g ulps per sample, beyond "
                  "the float-noise envelope (allowed %.3g)",
                  r.noiseX, r.noiseY, r.worstUlpsPerSample, tol.noiseUlpsPerSample);
    r.failures.push_back(buf);
  }
  // Each discrete outcome is counted once, where it arises: the primary march's per pixel here,
  // the shadow data's per texel (checkShadowDataEvents); a texel's outcome that reaches many
  // pixels through a map's or a shadow volume's interpolation is still one event.
  double discreteShare = double(r.discrete.primary) / double(pixels);
  if (discreteShare > tol.maxDiscreteShare) {
    std::snprintf(buf, sizeof buf,
                  "%.4f%% pixels with a discrete event of their march (allowed %.4f%%)",
                  100 * discreteShare, 100 * tol.maxDiscreteShare);
    r.failures.push_back(buf);
  }
  return r;
}

void checkShadowDataEvents(ParityReport& r, const ParityTolerance& tol) {
  for (const ShadowDataDiff& d : r.shadowData) {
    const double share = d.texels ? double(d.eventDiffers) / double(d.texels) : 0.0;
    if (share <= tol.maxDiscreteShare) continue;
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "%s: %.4f%% of its texels with a different outcome (allowed %.4f%%)",
                  d.what.c_str(), 100 * share, 100 * tol.maxDiscreteShare);
    r.failures.push_back(buf);
  }
}

Image differenceHeatMap(const Image& cpu, const Image& gpu, const ParityReport& report,
                        double scale) {
  Image h;
  h.width = cpu.width;
  h.height = cpu.height;
  h.channels = {"R", "G", "B", "A"};
  h.pixels.assign(size_t(h.width) * h.height * 4, 1.0f);
  for (int y = 0; y < h.height; ++y)
    for (int x = 0; x < h.width; ++x) {
      float* px = &h.at(x, y, 0);
      if (report.discreteMask[size_t(y) * h.width + x]) {
        px[0] = 1, px[1] = 0, px[2] = 1;
        continue;
      }
      double d = 0;
      for (int c = 0; c < 4; ++c)
        d = std::max(d, double(std::abs(cpu.at(x, y, c) - gpu.at(x, y, c))));
      float v = float(std::clamp(d / scale, 0.0, 1.0)) * 3.0f;  // black-red-yellow-white
      px[0] = std::clamp(v, 0.0f, 1.0f);
      px[1] = std::clamp(v - 1.0f, 0.0f, 1.0f);
      px[2] = std::clamp(v - 2.0f, 0.0f, 1.0f);
    }
  return h;
}

PixelTrace traceCpuPixel(const PreparedScene& p, const ShadowState& st, double azimuthOffsetDeg,
                         int px, int py) {
  const RenderDesc& rd = p.scene.render;
  const Camera camera =
      makeCamera(p.scene.camera, p.volume.extentWorld(), rd.width, rd.height, azimuthOffsetDeg);
  const RaycastSetup s = makeRaycastSetup(p);
  PixelTrace out;
  out.terminationOpacity = float(s.terminationOpacity);
  withShadowFunction(st, s, [&](auto shadowFn) {
    vec3 o, d;
    camera.generateRay(px, py, o, d);
    RayCounters counters;
    drivePixel(s, p.meshes.get(), o, d, counters, shadowFn, TraceRecorder{{}, out});
  });
  return out;
}

PixelTrace toPixelTrace(const GpuTrace& g) {
  PixelTrace t;
  t.hit = g.hit;
  t.tEntry = g.tEntry;
  t.sampleCount = g.sampleCount;
  t.end = g.end;
  t.endOpacity = g.endOpacity;
  for (const TraceRecord& r : g.records) {
    SampleTrace s;
    s.i = int(r.sample.x);
    s.t = r.sample.y;
    s.intensity = r.sample.z;
    s.alpha = r.sample.w;
    s.rgba = r.rgba;
    s.shadow = r.shadow.x;
    s.layers = r.shadow.y;
    s.dst = r.dst;
    t.samples.push_back(s);
  }
  return t;
}

Localization compareTraces(const PixelTrace& cpu, const PixelTrace& gpu) {
  Localization l;
  // Step 1: bitwise agreement per stage over the samples both evaluated.
  for (size_t k = 0; k < std::min(cpu.samples.size(), gpu.samples.size()); ++k) {
    const SampleTrace &a = cpu.samples[k], &b = gpu.samples[k];
    if (a.i != b.i) break;
    ++l.compared;
    l.bitwiseT += std::memcmp(&a.t, &b.t, sizeof a.t) == 0;
    l.bitwiseField += std::memcmp(&a.intensity, &b.intensity, sizeof a.intensity) == 0;
    l.bitwiseTransfer += std::memcmp(&a.rgba, &b.rgba, sizeof a.rgba) == 0;
    l.bitwiseAlpha += std::memcmp(&a.alpha, &b.alpha, sizeof a.alpha) == 0;
    l.bitwiseShadow += std::memcmp(&a.shadow, &b.shadow, sizeof a.shadow) == 0;
    l.bitwiseDst += std::memcmp(&a.dst, &b.dst, sizeof a.dst) == 0;
  }
  // Step 2: the first sample and stage beyond float noise.
  char buf[256];
  auto differs = [](float a, float b, float tol) {
    return std::abs(a - b) > tol * std::max(1.0f, std::max(std::abs(a), std::abs(b)));
  };
  auto differs4 = [&](glm::vec4 a, glm::vec4 b, float tol) {
    return differs(a.x, b.x, tol) || differs(a.y, b.y, tol) || differs(a.z, b.z, tol) ||
           differs(a.w, b.w, tol);
  };
  auto pair4 = [](glm::vec4 a, glm::vec4 b) {
    char text[160];
    std::snprintf(text, sizeof text, "cpu (%.6g %.6g %.6g %.6g), gpu (%.6g %.6g %.6g %.6g)", a.x,
                  a.y, a.z, a.w, b.x, b.y, b.z, b.w);
    return std::string(text);
  };
  auto found = [&](int sample, const char* stage, const std::string& detail) {
    l.found = true;
    l.sample = sample;
    l.stage = stage;
    l.detail = detail;
    return l;
  };
  // Float noise: a few ulp of a value in [0,1] (1e-5) and of a world distance (relative 2e-6);
  // the accumulated colour the noise envelope (below).
  if (cpu.hit != gpu.hit || cpu.sampleCount != gpu.sampleCount ||
      differs(cpu.tEntry, gpu.tEntry, 2e-6f)) {
    std::snprintf(buf, sizeof buf, "cpu hit %d tEntry %.9g n %d, gpu hit %d tEntry %.9g n %d",
                  int(cpu.hit), cpu.tEntry, cpu.sampleCount, int(gpu.hit), gpu.tEntry,
                  gpu.sampleCount);
    return found(-1, "entry point", buf);
  }
  const size_t n = std::min(cpu.samples.size(), gpu.samples.size());
  double carried = 0;  // sum of the opacity and shadow differences up to the sample
  for (size_t k = 0; k < n; ++k) {
    const SampleTrace &a = cpu.samples[k], &b = gpu.samples[k];
    if (a.i != b.i) {
      std::snprintf(buf, sizeof buf, "next evaluated sample: cpu %d, gpu %d", a.i, b.i);
      return found(std::min(a.i, b.i), "empty-space skipping", buf);
    }
    if (differs(a.t, b.t, 2e-6f)) {
      std::snprintf(buf, sizeof buf, "t: cpu %.9g, gpu %.9g", a.t, b.t);
      return found(a.i, "entry point", buf);
    }
    if (differs(a.intensity, b.intensity, 1e-5f)) {
      std::snprintf(buf, sizeof buf, "field value: cpu %.9g, gpu %.9g", a.intensity, b.intensity);
      return found(a.i, "field value", buf);
    }
    if (differs4(a.rgba, b.rgba, 1e-5f))
      return found(a.i, "transfer function", "rgba: " + pair4(a.rgba, b.rgba));
    if (differs(a.alpha, b.alpha, 1e-5f)) {
      std::snprintf(buf, sizeof buf, "alpha: cpu %.9g, gpu %.9g (tf alpha %.9g)", a.alpha, b.alpha,
                    a.rgba.a);
      return found(a.i, "opacity correction", buf);
    }
    if (a.layers != b.layers) {
      std::snprintf(buf, sizeof buf, "deep shadow map vertices at the texel: cpu %g, gpu %g",
                    a.layers, b.layers);
      return found(a.i, "shadow lookup", buf);
    }
    if (differs(a.shadow, b.shadow, 1e-5f)) {
      std::snprintf(buf, sizeof buf, "shadow factor: cpu %.9g, gpu %.9g", a.shadow, b.shadow);
      return found(a.i, "shadow lookup", buf);
    }
    // The accumulated colour carries the noise of every sample before it: the envelope's
    // rounding, plus the opacity and shadow differences seen so far (each already judged
    // noise above), which reach the colour with a weight of at most 1.
    carried += double(std::abs(a.alpha - b.alpha)) + double(std::abs(a.shadow - b.shadow));
    const float dstNoise = float(kParityNoiseUlpsPerSample * kFloatUlp *
                                     envelopeSamples(a.i + 1, 0, EnvelopeCounts{}) +
                                 carried);
    if (glm::any(glm::greaterThan(glm::abs(a.dst - b.dst), glm::vec4(dstNoise))))
      return found(a.i, "compositing", "dst: " + pair4(a.dst, b.dst));
  }
  if (cpu.samples.size() != gpu.samples.size()) {
    const bool cpuShorter = cpu.samples.size() < gpu.samples.size();
    const PixelTrace& shorter = cpuShorter ? cpu : gpu;
    const auto& longer = cpuShorter ? gpu.samples : cpu.samples;
    // The shorter march either reached the termination opacity first (float noise tipping a
    // threshold) or stopped with samples left and opacity to spare (a cut-short loop).
    const bool terminated = shorter.endOpacity >= cpu.terminationOpacity;
    std::snprintf(buf, sizeof buf,
                  "cpu evaluates %zu samples, gpu %zu; the %s march ends before sample %d of %d "
                  "at opacity %.6g",
                  cpu.samples.size(), gpu.samples.size(), cpuShorter ? "cpu" : "gpu", shorter.end,
                  shorter.sampleCount, shorter.endOpacity);
    return found(longer[n].i, terminated ? "termination" : "march ended early", buf);
  }
  l.detail = "no per-sample difference beyond float noise";
  return l;
}

std::vector<ShadowDataDiff> compareShadowData(const ShadowState& cpu, const GpuShadowData& gpu,
                                              const std::vector<uint8_t>& cellEvents) {
  std::vector<ShadowDataDiff> out;
  auto bitsDiffer = [](float a, float b) { return std::memcmp(&a, &b, sizeof a) != 0; };
  // A depth map texel by texel: bitwise, the discrete outcome, the values where it agrees.
  auto compareDepths = [&](const char* what, const std::vector<float>& c,
                           const std::vector<float>& g, auto eventDiffers) {
    if (g.empty() || c.size() != g.size()) return;
    ShadowDataDiff d{what};
    for (size_t k = 0; k < g.size(); ++k) {
      float a = c[k], b = g[k];
      ++d.texels;
      d.differing += bitsDiffer(a, b);
      if (eventDiffers(a, b))
        ++d.eventDiffers;
      else if (a != kNoHit)
        d.maxAbs = std::max(d.maxAbs, double(std::abs(a - b)));
    }
    out.push_back(d);
  };
  compareDepths("mesh depth map", cpu.meshMap.depth, gpu.meshDepth, meshDepthEventDiffers);
  compareDepths("shadow map", cpu.map.depth, gpu.shadowMap,
                [](float a, float b) { return (a == kNoHit) != (b == kNoHit); });
  const size_t texels = size_t(gpu.mapRes) * size_t(gpu.mapRes);
  if (!gpu.deepCount.empty() && cpu.deepMap.count.size() == texels) {
    ShadowDataDiff d{"deep shadow map"};
    for (size_t k = 0; k < texels; ++k) {
      ++d.texels;
      const bool event = deepTexelEventDiffers(cpu.deepMap, gpu, k);
      bool differs = event;
      for (int v = 0; v < cpu.deepMap.count[k] && !event; ++v) {
        glm::vec2 a = cpu.deepMap.vertices[k * size_t(cpu.deepMap.layers) + size_t(v)];
        const glm::vec4& pair = gpu.deepLayers[size_t(v / 2) * texels + k];
        glm::vec2 b = v % 2 == 0 ? glm::vec2(pair.x, pair.y) : glm::vec2(pair.z, pair.w);
        differs = differs || bitsDiffer(a.y, b.y);
        d.maxAbs = std::max(d.maxAbs, double(std::abs(a.y - b.y)));
      }
      d.eventDiffers += event;
      d.differing += differs;
    }
    out.push_back(d);
  }
  if (!gpu.shadowVolume.empty() && cpu.volume.factor.size() == gpu.shadowVolume.size()) {
    ShadowDataDiff d{"shadow volume"};
    // A sparse CPU build leaves out cells no sample fetches: only the built ones compare.
    for (size_t k = 0; k < gpu.shadowVolume.size(); ++k) {
      if (!cpu.volume.cellBuilt(k)) continue;
      float a = cpu.volume.factor[k], b = gpu.shadowVolume[k];
      ++d.texels;
      d.differing += bitsDiffer(a, b);
      if (k < cellEvents.size() && cellEvents[k])
        d.eventDiffers += a != b;
      else
        d.maxAbs = std::max(d.maxAbs, double(std::abs(a - b)));
    }
    out.push_back(d);
  }
  return out;
}

ParityRun runParity(const PreparedScene& p, GpuRenderer& gpu, const ParityTolerance& tol,
                    int localizeCount, ShaderFault fault) {
  ParityRun run;
  // Step 1: the reference, denormals flushed. A TBB arena captures the FP settings of the
  // thread that creates it and its tasks run with them, so an arena made here carries FTZ/DAZ
  // to every worker; the shadow data built inside it (the implicit arena would keep the
  // settings it was created with) and the renderer's own arena inherit them.
  ScopedFlushDenormals ftz;
  tbb::task_arena arena;
  std::shared_ptr<const ShadowState> cpuShadow;
  try {
    arena.execute([&] {
      auto t0 = Clock::now();
      // The render's own shadow data, kept by a cache, is what the oracle inspects below.
      ShadowCache cache;
      RenderOptions opt;
      opt.cache = &cache;
      RenderStats st;
      renderFrameInto(p, opt, run.cpu, st);
      run.cpuMs = msSince(t0);
      cpuShadow = cache.state();
    });
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw ReferenceError(e.what());
  }
  // Step 2: the GPU path.
  auto t1 = Clock::now();
  GpuFrameStats gst;
  gpu.renderFrame(p, 0.0, run.gpu, gst, fault);
  run.gpuMs = msSince(t1);
  // Step 3: compare, then localize the worst pixels: the largest colour difference off the
  // discrete events, then discrete-event pixels by their colour difference.
  const Technique technique = cpuShadow->technique;
  const GpuShadowData gpuData = gpu.lastShadowData();
  ShadowDataEvents events;
  arena.execute([&] { events = shadowDataEventPixels(p, *cpuShadow, gpuData); });
  run.report = compareImages(run.cpu, run.gpu, tol, technique, events.pixel,
                             envelopeCountsFor(p, *cpuShadow));
  run.report.shadowData = compareShadowData(*cpuShadow, gpuData, events.cell);
  checkShadowDataEvents(run.report, tol);
  std::vector<std::pair<int, int>> picks;
  std::vector<std::string> why;
  if (run.report.worstAbs > 0) {
    picks.push_back({run.report.worstX, run.report.worstY});
    why.push_back("largest colour difference off the discrete events");
  }
  std::vector<std::pair<double, size_t>> discrete;
  for (size_t i = 0; i < run.report.discreteMask.size(); ++i)
    if (run.report.discreteMask[i]) {
      int x = int(i % size_t(run.cpu.width)), y = int(i / size_t(run.cpu.width));
      double d = 0;
      for (int c = 0; c < 4; ++c)
        d = std::max(d, double(std::abs(run.cpu.at(x, y, c) - run.gpu.at(x, y, c))));
      discrete.push_back({-d, i});
    }
  std::sort(discrete.begin(), discrete.end());
  for (const auto& [negD, i] : discrete) {
    if (int(picks.size()) >= localizeCount) break;
    picks.push_back({int(i % size_t(run.cpu.width)), int(i / size_t(run.cpu.width))});
    why.push_back("discrete event");
  }
  if (int(picks.size()) > localizeCount) picks.resize(size_t(std::max(localizeCount, 0)));
  for (size_t k = 0; k < picks.size(); ++k) {
    auto [x, y] = picks[k];
    PixelTrace c;
    arena.execute([&] { c = traceCpuPixel(p, *cpuShadow, 0.0, x, y); });
    PixelTrace g = toPixelTrace(gpu.tracePixel(p, 0.0, x, y, fault, true));
    Localization l = compareTraces(c, g);
    // Before any sample: which mesh triangle the ray ends at (Embree on the CPU, the
    // rasterizer on the GPU; they can differ on a triangle's edge).
    const int meshC = run.cpu.channelIndex("mesh_triangle");
    const float triC = run.cpu.at(x, y, meshC), triG = run.gpu.at(x, y, meshC);
    if (triC != triG) {
      l.found = true;
      l.sample = -1;
      l.stage = "mesh hit";
      l.detail = "cpu triangle " + std::to_string(int(triC)) + ", gpu triangle " +
                 std::to_string(int(triG)) + " (-1: none)";
    }
    l.px = x;
    l.py = y;
    l.why = why[k];
    // Off the discrete events the two marches run the same arithmetic on the same inputs, so
    // traces that part beyond float noise at any stage are a wrong shader, whatever the size
    // of the colour difference it leaves.
    if (l.found && !run.report.discreteMask[size_t(y) * size_t(run.cpu.width) + size_t(x)])
      run.report.failures.push_back("pixel (" + std::to_string(x) + ", " + std::to_string(y) +
                                    ") off the discrete events: the traces part at sample " +
                                    std::to_string(l.sample) + ", stage " + l.stage + ": " +
                                    l.detail);
    run.report.localized.push_back(l);
  }
  return run;
}

}  // namespace vs::gpu
