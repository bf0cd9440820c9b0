#include "parity.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <xmmintrin.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <optional>

#include "base/clock.h"
#include "base/error.h"
#include "frame/pixel_driver.h"
#include "gpu_error.h"
#include "scene/camera.h"

namespace vs::gpu {
namespace {

// printf into a string of at most 255 characters, as the reports' messages are.
[[gnu::format(printf, 1, 2)]] std::string formatted(const char* format, ...) {
  char buf[256];
  va_list args;
  va_start(args, format);
  std::vsnprintf(buf, sizeof buf, format, args);
  va_end(args);
  return buf;
}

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
    // measurements); a mesh-depth texel's differing outcome counts once, as a texel of the
    // shadow data, not in the share of every pixel it reaches. A row is where one would be
    // loosened, with the measurement that justifies it.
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

namespace {

// The texels and cells of the shadow data whose discrete outcome differs between the sides.
struct DifferingOutcomes {
  std::vector<uint8_t> meshTexel;  // per mesh-depth texel, 1: its outcome differs (may be empty)
  std::vector<uint8_t> deepTexel;  // per deep-shadow texel, likewise
  size_t texels = 0;               // mesh-depth and deep-shadow texels marked
  bool shadowMapTexel = false;     // a shadow-map texel is not bitwise equal
  bool opaqueCells = false;        // the shadow volume's cells are outcomes, and both sides have it
  size_t opaqueCellEvents = 0;     // built cells whose outcome differs
  bool any() const { return texels != 0 || opaqueCellEvents != 0 || shadowMapTexel; }
};

// Per texel k < n, 1 where `differs(k)`; each counted into `count`.
template <class Differs>
std::vector<uint8_t> markTexels(size_t n, size_t& count, Differs differs) {
  std::vector<uint8_t> marks(n, 0);
  for (size_t k = 0; k < n; ++k)
    if (differs(k)) marks[k] = 1, ++count;
  return marks;
}

// A shadow map's lookup is a depth test per PCF texel: any texel not bitwise equal can tip it.
bool shadowMapTexelDiffers(const ShadowState& st, const GpuShadowData& gpu) {
  if (techniqueInfo(st.technique).map != MapData::ShadowMap ||
      gpu.shadowMap.size() != st.map.depth.size())
    return false;
  for (size_t k = 0; k < gpu.shadowMap.size(); ++k)
    if (std::memcmp(&st.map.depth[k], &gpu.shadowMap[k], sizeof(float)) != 0) return true;
  return false;
}

// Whether shadow-volume cell k was built and its opaque outcome differs.
bool opaqueCellDiffers(const ShadowState& st, const GpuShadowData& gpu, size_t k) {
  return st.volume.cellBuilt(k) && opaqueCellEventDiffers(st.volume.factor[k], gpu.shadowVolume[k]);
}

// The texels and cells of the technique's shadow data whose outcome differs.
DifferingOutcomes differingOutcomes(const PreparedScene& p, const ShadowState& st,
                                    const GpuShadowData& gpu) {
  DifferingOutcomes o;
  if (st.meshes && gpu.meshDepth.size() == st.meshMap.depth.size())
    o.meshTexel = markTexels(st.meshMap.depth.size(), o.texels, [&](size_t k) {
      return meshDepthEventDiffers(st.meshMap.depth[k], gpu.meshDepth[k]);
    });
  if (usesMap(st.technique) && !gpu.deepCount.empty() &&
      st.deepMap.count.size() == gpu.deepCount.size())
    o.deepTexel = markTexels(gpu.deepCount.size(), o.texels,
                             [&](size_t k) { return deepTexelEventDiffers(st.deepMap, gpu, k); });
  o.shadowMapTexel = shadowMapTexelDiffers(st, gpu);
  o.opaqueCells = shadowVolumeCellsAreOutcomes(st.technique, p.scene.technique.build) &&
                  gpu.shadowVolume.size() == st.volume.factor.size();
  if (o.opaqueCells)
    for (size_t k = 0; k < gpu.shadowVolume.size(); ++k)
      o.opaqueCellEvents += opaqueCellDiffers(st, gpu, k);
  return o;
}

// Whether a shadow query at a world point can answer differently with the GPU's shadow data.
struct QueryJudge {
  const ShadowState& st;
  const GpuShadowData& gpu;
  const RaycastSetup& s;
  const DifferingOutcomes& outcomes;
  ShadowMap gpuMesh, gpuMap;  // the GPU's maps, for the CPU's lookups
  std::vector<uint8_t> cell;  // cached techniques: per cell, 1 where its stored factor can differ

  size_t texelOf(vec3 qWorld, ivec3 res) const {
    vec2 xy = st.lightSpace.mapFromWorld(qWorld, res);
    int i = std::clamp(int(std::floor(xy.x)), 0, res.x - 1);
    int j = std::clamp(int(std::floor(xy.y)), 0, res.y - 1);
    return size_t(j) * size_t(res.x) + size_t(i);
  }
  // The mesh test with the CPU's map against the GPU's, where the texel's outcome differs.
  bool meshDiffers(vec3 qWorld, Real biasWorld) const {
    const LightSpace& ls = st.lightSpace;
    return !outcomes.meshTexel.empty() &&
           outcomes.meshTexel[texelOf(qWorld, st.meshMap.res)] != 0 &&
           meshShadowLookup(st.meshMap, ls, biasWorld, qWorld) !=
               meshShadowLookup(gpuMesh, ls, biasWorld, qWorld);
  }
  // The uncached factor: the mesh test; for a deep shadow map also its texel's outcome; the
  // shadow map compares its lookups (PCF included).
  bool uncachedDiffers(vec3 qWorld) const {
    switch (techniqueInfo(st.technique).lookup) {
      case ShadowLookup::ShadowMap:
        return shadowMapLookup(st.map, st.lightSpace, st.pcf, st.biasWorld, qWorld) !=
               shadowMapLookup(gpuMap, st.lightSpace, st.pcf, st.biasWorld, qWorld);
      case ShadowLookup::DeepShadowMap:
        return (!outcomes.deepTexel.empty() &&
                outcomes.deepTexel[texelOf(qWorld, st.deepMap.res)] != 0) ||
               meshDiffers(qWorld, st.biasWorld);
      case ShadowLookup::One:
      case ShadowLookup::FeelerOpaque:
      case ShadowLookup::FeelerTransmittance:
        break;
    }
    return meshDiffers(qWorld, st.feeler.offsetWorld);
  }
  // Cached techniques: the cells built from a differing query or holding a differing outcome.
  void markCells() {
    if (!isCached(st.technique)) return;
    const ivec3 res = st.volume.res;
    cell.assign(size_t(res.x) * res.y * res.z, 0);
    tbb::parallel_for(0, res.z, [&](int z) {
      for (int y = 0; y < res.y; ++y)
        for (int x = 0; x < res.x; ++x) {
          const size_t k = (size_t(z) * res.y + y) * res.x + x;
          cell[k] = uncachedDiffers(shadowCellWorld(s, res, x, y, z)) ||
                    (outcomes.opaqueCells && opaqueCellDiffers(st, gpu, k));
        }
    });
  }
  // A cached lookup differs when one of the 8 cells it blends can.
  bool queryDiffers(vec3 qWorld) const {
    if (!isCached(st.technique) || !insideBox(s, qWorld)) return uncachedDiffers(qWorld);
    const ivec3 res = st.volume.res;
    vec3 u = s.texFromWorld(qWorld) * vec3(res) - Real(0.5);
    ivec3 b = ivec3(glm::floor(u));
    for (int dz = 0; dz < 2; ++dz)
      for (int dy = 0; dy < 2; ++dy)
        for (int dx = 0; dx < 2; ++dx) {
          ivec3 c = glm::clamp(b + ivec3(dx, dy, dz), ivec3(0), res - 1);
          if (cell[(size_t(c.z) * res.y + c.y) * res.x + c.x]) return true;
        }
    return false;
  }
};

// Per pixel, 1 where the reference's own march asks a shadow query the judge finds can differ.
std::vector<uint8_t> pixelsWithDifferingQueries(const PreparedScene& p, const QueryJudge& judge) {
  const RenderDesc& rd = p.scene.render;
  const Camera camera = makeCamera(p.scene.camera, p.volume.extentWorld(), rd.width, rd.height);
  std::vector<uint8_t> mask(size_t(rd.width) * size_t(rd.height), 0);
  withShadowFunction(judge.st, judge.s, [&](auto shadowFn) {
    tbb::parallel_for(0, rd.height, [&](int y) {
      for (int x = 0; x < rd.width; ++x) {
        bool touched = false;
        auto watching = [&](vec3 q, int* layers) {
          touched = touched || judge.queryDiffers(q);
          return shadowFn(q, layers);
        };
        vec3 o, d;
        camera.generateRay(x, y, o, d);
        RayCounters counters;
        drivePixel(judge.s, p.meshes.get(), o, d, counters, watching, StopWhen{{}, touched});
        mask[size_t(y) * size_t(rd.width) + size_t(x)] = touched;
      }
    });
  });
  return mask;
}

}  // namespace

ShadowDataEvents shadowDataEventPixels(const PreparedScene& p, const ShadowState& st,
                                       const GpuShadowData& gpu) {
  const DifferingOutcomes outcomes = differingOutcomes(p, st, gpu);
  if (!outcomes.any()) return {};  // nothing can differ
  const RaycastSetup s = makeRaycastSetup(p);
  QueryJudge judge{st,
                   gpu,
                   s,
                   outcomes,
                   ShadowMap{st.meshMap.res, gpu.meshDepth},
                   ShadowMap{st.map.res, gpu.shadowMap},
                   {}};
  judge.markCells();
  std::vector<uint8_t> pixel = pixelsWithDifferingQueries(p, judge);
  return {std::move(pixel), std::move(judge.cell)};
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

namespace {

// The channels the discrete events and the noise envelope read.
struct EventChannels {
  int depth, samples, shadow, layers, mesh, light;
  explicit EventChannels(const Image& im)
      : depth(im.channelIndex("depth")),
        samples(im.channelIndex("samples")),
        shadow(im.channelIndex("shadow")),
        layers(im.channelIndex("layers")),
        mesh(im.channelIndex("mesh_triangle")),
        light(im.channelIndex("light_distance")) {}
};

// Which discrete events differ at one pixel.
struct PixelEvents {
  bool hit, samples, shadow, layers, mesh, shadowData;
  bool primary() const { return hit || samples || shadow || layers || mesh; }
  bool any() const { return primary() || shadowData; }
};

PixelEvents pixelEvents(const Image& cpu, const Image& gpu, const EventChannels& ch,
                        Technique technique, const std::vector<uint8_t>& shadowDataEvents, int x,
                        int y) {
  PixelEvents e;
  float dc = cpu.at(x, y, ch.depth), dg = gpu.at(x, y, ch.depth);
  e.hit = (dc >= 0) != (dg >= 0) || std::abs(dc - dg) > 1e-4f * std::max(1.0f, std::abs(dc));
  e.samples = cpu.at(x, y, ch.samples) != gpu.at(x, y, ch.samples);
  e.shadow = thresholdShadow(technique) &&
             std::abs(cpu.at(x, y, ch.shadow) - gpu.at(x, y, ch.shadow)) > 1e-6f;
  e.layers = cpu.at(x, y, ch.layers) != gpu.at(x, y, ch.layers);
  e.mesh = cpu.at(x, y, ch.mesh) != gpu.at(x, y, ch.mesh);
  e.shadowData = !shadowDataEvents.empty() && shadowDataEvents[size_t(y) * cpu.width + x];
  return e;
}

void countEvents(const PixelEvents& e, DiscreteCounts& d) {
  d.hit += e.hit;
  d.mesh += e.mesh;
  d.shadowData += e.shadowData;
  d.samples += e.samples;
  d.shadow += e.shadow;
  d.layers += e.layers;
  d.primary += e.primary();
  d.any += e.any();
}

// Counts the discrete events and marks the pixels with any (r.discreteMask).
void classifyPixels(const Image& cpu, const Image& gpu, const EventChannels& ch,
                    Technique technique, const std::vector<uint8_t>& shadowDataEvents,
                    ParityReport& r) {
  r.discreteMask.assign(size_t(cpu.width) * cpu.height, 0);
  for (int y = 0; y < cpu.height; ++y)
    for (int x = 0; x < cpu.width; ++x) {
      const PixelEvents e = pixelEvents(cpu, gpu, ch, technique, shadowDataEvents, x, y);
      countEvents(e, r.discrete);
      if (e.any()) r.discreteMask[size_t(y) * cpu.width + x] = 1;
    }
}

double absDifference(const Image& cpu, const Image& gpu, int x, int y, int c) {
  return std::abs(double(cpu.at(x, y, c)) - double(gpu.at(x, y, c)));
}

// Error statistics of channel c over every pixel.
ChannelStats channelStats(const Image& cpu, const Image& gpu, int c, const ParityTolerance& tol,
                          const std::vector<uint8_t>& discreteMask) {
  ChannelStats s;
  s.name = cpu.channels[size_t(c)];
  double sum = 0, sumSq = 0;
  for (int y = 0; y < cpu.height; ++y)
    for (int x = 0; x < cpu.width; ++x) {
      if (cpu.at(x, y, c) != gpu.at(x, y, c)) ++s.differing;
      const double d = absDifference(cpu, gpu, x, y, c);
      sum += d;
      sumSq += d * d;
      s.maxAbs = std::max(s.maxAbs, d);
      // The coarse net counts the pixels no discrete event explains: an event's pixels are
      // bounded by its own share (max_discrete_share), once where it arises.
      if (d > tol.absError && !discreteMask[size_t(y) * cpu.width + x]) ++s.over;
    }
  const double pixels = double(size_t(cpu.width) * cpu.height);
  s.meanAbs = sum / pixels;
  s.rmse = std::sqrt(sumSq / pixels);
  s.psnr = s.rmse > 0 ? 20.0 * std::log10(1.0 / s.rmse) : std::numeric_limits<double>::infinity();
  return s;
}

// Off the discrete events, over the unit channels: the largest colour difference and the
// largest in ulps per sample of the noise envelope, the first in channel, row, column order.
void findWorstPixels(const Image& cpu, const Image& gpu, const EventChannels& ch,
                     const EnvelopeCounts& counts, ParityReport& r) {
  for (size_t c = 0; c < cpu.channels.size(); ++c) {
    if (!isUnitChannel(cpu.channels[c])) continue;
    for (int y = 0; y < cpu.height; ++y)
      for (int x = 0; x < cpu.width; ++x) {
        if (r.discreteMask[size_t(y) * cpu.width + x]) continue;
        const double d = absDifference(cpu, gpu, x, y, int(c));
        if (d > r.worstAbs) {
          r.worstAbs = d;
          r.worstX = x;
          r.worstY = y;
        }
        const double ulps = d / (kFloatUlp * envelopeSamples(cpu.at(x, y, ch.samples),
                                                             cpu.at(x, y, ch.light), counts));
        if (ulps > r.worstUlpsPerSample) {
          r.worstUlpsPerSample = ulps;
          r.noiseX = x;
          r.noiseY = y;
        }
      }
  }
}

// The per-channel tolerances of the unit channels: the share of pixels over abs_error, the
// mean difference.
void checkChannels(const ParityTolerance& tol, size_t pixels, ParityReport& r) {
  for (const ChannelStats& s : r.channels) {
    if (!isUnitChannel(s.name)) continue;
    double share = double(s.over) / double(pixels);
    if (share > tol.maxShareOver)
      r.failures.push_back(formatted("%s: %.4f%% of pixels over %.3g (allowed %.4f%%)",
                                     s.name.c_str(), 100 * share, tol.absError,
                                     100 * tol.maxShareOver));
    if (s.meanAbs > tol.maxMeanAbs)
      r.failures.push_back(
          formatted("%s: mean abs %.3g (allowed %.3g)", s.name.c_str(), s.meanAbs, tol.maxMeanAbs));
  }
}

// The worst pixels off the discrete events against max_abs and the noise envelope.
void checkWorstPixels(const ParityTolerance& tol, ParityReport& r) {
  if (r.worstAbs > tol.maxAbs)
    r.failures.push_back(
        formatted("pixel (%d, %d) differs by %.3g off any discrete event (allowed %.3g)", r.worstX,
                  r.worstY, r.worstAbs, tol.maxAbs));
  if (r.worstUlpsPerSample > tol.noiseUlpsPerSample)
    r.failures.push_back(
        formatted("pixel (%d, %d) off any discrete event differs by %.3g ulps per sample, beyond "
                  "the float-noise envelope (allowed %.3g)",
                  r.noiseX, r.noiseY, r.worstUlpsPerSample, tol.noiseUlpsPerSample));
}

// Each discrete outcome is counted once, where it arises: the primary march's per pixel here,
// the shadow data's per texel (checkShadowDataEvents); a texel's outcome that reaches many
// pixels through a map's or a shadow volume's interpolation is still one event.
void checkDiscreteShare(const ParityTolerance& tol, size_t pixels, ParityReport& r) {
  double discreteShare = double(r.discrete.primary) / double(pixels);
  if (discreteShare > tol.maxDiscreteShare)
    r.failures.push_back(
        formatted("%.4f%% pixels with a discrete event of their march (allowed %.4f%%)",
                  100 * discreteShare, 100 * tol.maxDiscreteShare));
}

}  // namespace

ParityReport compareImages(const Image& cpu, const Image& gpu, const ParityTolerance& tol,
                           Technique technique, const std::vector<uint8_t>& shadowDataEvents,
                           const EnvelopeCounts& counts) {
  if (cpu.width != gpu.width || cpu.height != gpu.height || cpu.channels != gpu.channels)
    throw GpuError("the GPU image's size or channels differ from the reference's");
  ParityReport r;
  r.width = cpu.width;
  r.height = cpu.height;
  const size_t pixels = size_t(cpu.width) * cpu.height;
  const EventChannels ch(cpu);
  classifyPixels(cpu, gpu, ch, technique, shadowDataEvents, r);
  for (size_t c = 0; c < cpu.channels.size(); ++c)
    r.channels.push_back(channelStats(cpu, gpu, int(c), tol, r.discreteMask));
  findWorstPixels(cpu, gpu, ch, counts, r);
  checkChannels(tol, pixels, r);
  checkWorstPixels(tol, r);
  checkDiscreteShare(tol, pixels, r);
  return r;
}

void checkShadowDataEvents(ParityReport& r, const ParityTolerance& tol) {
  for (const ShadowDataDiff& d : r.shadowData) {
    const double share = d.texels ? double(d.eventDiffers) / double(d.texels) : 0.0;
    if (share <= tol.maxDiscreteShare) continue;
    r.failures.push_back(
        formatted("%s: %.4f%% of its texels with a different outcome (allowed %.4f%%)",
                  d.what.c_str(), 100 * share, 100 * tol.maxDiscreteShare));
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

namespace {

// Of the samples both traces evaluated at the same index, how many agree to the bit per stage.
void countBitwiseStages(const PixelTrace& cpu, const PixelTrace& gpu, Localization& l) {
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
}

// Float noise: a few ulp of a value in [0,1] and of a world distance (relative); the
// accumulated colour has the noise envelope (compositingDifference).
constexpr float kUnitNoise = 1e-5f;
constexpr float kDistanceNoise = 2e-6f;

bool differsBeyond(float a, float b, float tol) {
  return std::abs(a - b) > tol * std::max(1.0f, std::max(std::abs(a), std::abs(b)));
}
bool differsBeyond(glm::vec4 a, glm::vec4 b, float tol) {
  return differsBeyond(a.x, b.x, tol) || differsBeyond(a.y, b.y, tol) ||
         differsBeyond(a.z, b.z, tol) || differsBeyond(a.w, b.w, tol);
}
std::string pair4(glm::vec4 a, glm::vec4 b) {
  return formatted("cpu (%.6g %.6g %.6g %.6g), gpu (%.6g %.6g %.6g %.6g)", a.x, a.y, a.z, a.w, b.x,
                   b.y, b.z, b.w);
}

// Where two traces part: the sample (-1: before the first), the stage, the two values.
struct TraceDifference {
  int sample;
  const char* stage;
  std::string detail;
};
using MaybeDifference = std::optional<TraceDifference>;

MaybeDifference entryDifference(const PixelTrace& cpu, const PixelTrace& gpu) {
  if (cpu.hit == gpu.hit && cpu.sampleCount == gpu.sampleCount &&
      !differsBeyond(cpu.tEntry, gpu.tEntry, kDistanceNoise))
    return std::nullopt;
  return TraceDifference{
      -1, "entry point",
      formatted("cpu hit %d tEntry %.9g n %d, gpu hit %d tEntry %.9g n %d", int(cpu.hit),
                cpu.tEntry, cpu.sampleCount, int(gpu.hit), gpu.tEntry, gpu.sampleCount)};
}

// The first stage of one sample, up to the shadow lookup, beyond float noise.
MaybeDifference stageDifference(const SampleTrace& a, const SampleTrace& b) {
  if (a.i != b.i)
    return TraceDifference{std::min(a.i, b.i), "empty-space skipping",
                           formatted("next evaluated sample: cpu %d, gpu %d", a.i, b.i)};
  if (differsBeyond(a.t, b.t, kDistanceNoise))
    return TraceDifference{a.i, "entry point", formatted("t: cpu %.9g, gpu %.9g", a.t, b.t)};
  if (differsBeyond(a.intensity, b.intensity, kUnitNoise))
    return TraceDifference{a.i, "field value",
                           formatted("field value: cpu %.9g, gpu %.9g", a.intensity, b.intensity)};
  if (differsBeyond(a.rgba, b.rgba, kUnitNoise))
    return TraceDifference{a.i, "transfer function", "rgba: " + pair4(a.rgba, b.rgba)};
  if (differsBeyond(a.alpha, b.alpha, kUnitNoise))
    return TraceDifference{
        a.i, "opacity correction",
        formatted("alpha: cpu %.9g, gpu %.9g (tf alpha %.9g)", a.alpha, b.alpha, a.rgba.a)};
  if (a.layers != b.layers)
    return TraceDifference{
        a.i, "shadow lookup",
        formatted("deep shadow map vertices at the texel: cpu %g, gpu %g", a.layers, b.layers)};
  if (differsBeyond(a.shadow, b.shadow, kUnitNoise))
    return TraceDifference{a.i, "shadow lookup",
                           formatted("shadow factor: cpu %.9g, gpu %.9g", a.shadow, b.shadow)};
  return std::nullopt;
}

// The accumulated colour carries the noise of every sample before it: the envelope's rounding,
// plus the opacity and shadow differences seen so far (`carried`, this sample's added; each
// already judged noise), which reach the colour with a weight of at most 1.
MaybeDifference compositingDifference(const SampleTrace& a, const SampleTrace& b, double& carried) {
  carried += double(std::abs(a.alpha - b.alpha)) + double(std::abs(a.shadow - b.shadow));
  const float dstNoise =
      float(kParityNoiseUlpsPerSample * kFloatUlp * envelopeSamples(a.i + 1, 0, EnvelopeCounts{}) +
            carried);
  if (glm::any(glm::greaterThan(glm::abs(a.dst - b.dst), glm::vec4(dstNoise))))
    return TraceDifference{a.i, "compositing", "dst: " + pair4(a.dst, b.dst)};
  return std::nullopt;
}

// The first sample both traces evaluated that parts beyond float noise.
MaybeDifference sampleDifference(const PixelTrace& cpu, const PixelTrace& gpu) {
  const size_t n = std::min(cpu.samples.size(), gpu.samples.size());
  double carried = 0;  // sum of the opacity and shadow differences up to the sample
  for (size_t k = 0; k < n; ++k) {
    const SampleTrace &a = cpu.samples[k], &b = gpu.samples[k];
    if (MaybeDifference d = stageDifference(a, b)) return d;
    if (MaybeDifference d = compositingDifference(a, b, carried)) return d;
  }
  return std::nullopt;
}

// The shorter march either reached the termination opacity first (float noise tipping a
// threshold) or stopped with samples left and opacity to spare (a cut-short loop).
MaybeDifference lengthDifference(const PixelTrace& cpu, const PixelTrace& gpu) {
  if (cpu.samples.size() == gpu.samples.size()) return std::nullopt;
  const size_t n = std::min(cpu.samples.size(), gpu.samples.size());
  const bool cpuShorter = cpu.samples.size() < gpu.samples.size();
  const PixelTrace& shorter = cpuShorter ? cpu : gpu;
  const auto& longer = cpuShorter ? gpu.samples : cpu.samples;
  const bool terminated = shorter.endOpacity >= cpu.terminationOpacity;
  return TraceDifference{
      longer[n].i, terminated ? "termination" : "march ended early",
      formatted("cpu evaluates %zu samples, gpu %zu; the %s march ends before sample %d of %d "
                "at opacity %.6g",
                cpu.samples.size(), gpu.samples.size(), cpuShorter ? "cpu" : "gpu", shorter.end,
                shorter.sampleCount, shorter.endOpacity)};
}

}  // namespace

Localization compareTraces(const PixelTrace& cpu, const PixelTrace& gpu) {
  Localization l;
  countBitwiseStages(cpu, gpu, l);
  MaybeDifference d = entryDifference(cpu, gpu);
  if (!d) d = sampleDifference(cpu, gpu);
  if (!d) d = lengthDifference(cpu, gpu);
  if (!d) {
    l.detail = "no per-sample difference beyond float noise";
    return l;
  }
  l.found = true;
  l.sample = d->sample;
  l.stage = d->stage;
  l.detail = d->detail;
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

namespace {

// The reference's render into run.cpu and the shadow data it built, kept by a cache for the
// oracle to inspect. Throws ReferenceError when it fails (an InputError passes through).
std::shared_ptr<const ShadowState> renderReference(const PreparedScene& p, tbb::task_arena& arena,
                                                   ParityRun& run) {
  std::shared_ptr<const ShadowState> cpuShadow;
  try {
    arena.execute([&] {
      auto t0 = Clock::now();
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
  return cpuShadow;
}

// A pixel to trace and why it was picked.
struct LocalizePick {
  int x, y;
  const char* why;
};

// Up to `localizeCount` pixels: the largest colour difference off the discrete events, then the
// discrete-event pixels by their largest colour difference (ties by pixel index).
std::vector<LocalizePick> localizePicks(const ParityRun& run, int localizeCount) {
  const ParityReport& r = run.report;
  const size_t width = size_t(run.cpu.width);
  std::vector<LocalizePick> picks;
  if (r.worstAbs > 0)
    picks.push_back({r.worstX, r.worstY, "largest colour difference off the discrete events"});
  std::vector<std::pair<double, size_t>> discrete;  // (-difference, pixel index)
  for (size_t i = 0; i < r.discreteMask.size(); ++i)
    if (r.discreteMask[i]) {
      int x = int(i % width), y = int(i / width);
      double d = 0;
      for (int c = 0; c < 4; ++c)
        d = std::max(d, double(std::abs(run.cpu.at(x, y, c) - run.gpu.at(x, y, c))));
      discrete.push_back({-d, i});
    }
  std::sort(discrete.begin(), discrete.end());
  for (const auto& [negD, i] : discrete) {
    if (int(picks.size()) >= localizeCount) break;
    picks.push_back({int(i % width), int(i / width), "discrete event"});
  }
  if (int(picks.size()) > localizeCount) picks.resize(size_t(std::max(localizeCount, 0)));
  return picks;
}

// Before any sample: which mesh triangle the ray ends at (Embree on the CPU, the rasterizer on
// the GPU; they can differ on a triangle's edge).
void checkMeshHit(const ParityRun& run, int x, int y, Localization& l) {
  const int meshC = run.cpu.channelIndex("mesh_triangle");
  const float triC = run.cpu.at(x, y, meshC), triG = run.gpu.at(x, y, meshC);
  if (triC == triG) return;
  l.found = true;
  l.sample = -1;
  l.stage = "mesh hit";
  l.detail = "cpu triangle " + std::to_string(int(triC)) + ", gpu triangle " +
             std::to_string(int(triG)) + " (-1: none)";
}

// Off the discrete events the two marches run the same arithmetic on the same inputs, so
// traces that part beyond float noise at any stage are a wrong shader, whatever the size of
// the colour difference it leaves.
void checkOffEventTrace(const Localization& l, ParityRun& run) {
  const size_t pixel = size_t(l.py) * size_t(run.cpu.width) + size_t(l.px);
  if (!l.found || run.report.discreteMask[pixel]) return;
  run.report.failures.push_back("pixel (" + std::to_string(l.px) + ", " + std::to_string(l.py) +
                                ") off the discrete events: the traces part at sample " +
                                std::to_string(l.sample) + ", stage " + l.stage + ": " + l.detail);
}

}  // namespace

ParityRun runParity(const PreparedScene& p, GpuRenderer& gpu, const ParityTolerance& tol,
                    int localizeCount, ShaderFault fault) {
  ParityRun run;
  // The reference, denormals flushed. A TBB arena captures the FP settings of the thread that
  // creates it and its tasks run with them, so an arena made here carries FTZ/DAZ to every
  // worker; the shadow data built inside it (the implicit arena would keep the settings it was
  // created with) and the renderer's own arena inherit them.
  ScopedFlushDenormals ftz;
  tbb::task_arena arena;
  const std::shared_ptr<const ShadowState> cpuShadow = renderReference(p, arena, run);
  auto t1 = Clock::now();
  GpuFrameStats gst;
  gpu.renderFrame(p, 0.0, run.gpu, gst, fault);
  run.gpuMs = msSince(t1);
  // Compare, then localize the worst pixels.
  const GpuShadowData gpuData = gpu.lastShadowData();
  ShadowDataEvents events;
  arena.execute([&] { events = shadowDataEventPixels(p, *cpuShadow, gpuData); });
  run.report = compareImages(run.cpu, run.gpu, tol, cpuShadow->technique, events.pixel,
                             envelopeCountsFor(p, *cpuShadow));
  run.report.shadowData = compareShadowData(*cpuShadow, gpuData, events.cell);
  checkShadowDataEvents(run.report, tol);
  for (const LocalizePick& pick : localizePicks(run, localizeCount)) {
    PixelTrace c;
    arena.execute([&] { c = traceCpuPixel(p, *cpuShadow, 0.0, pick.x, pick.y); });
    PixelTrace g = toPixelTrace(gpu.tracePixel(p, 0.0, pick.x, pick.y, fault, true));
    Localization l = compareTraces(c, g);
    checkMeshHit(run, pick.x, pick.y, l);
    l.px = pick.x;
    l.py = pick.y;
    l.why = pick.why;
    checkOffEventTrace(l, run);
    run.report.localized.push_back(l);
  }
  return run;
}

}  // namespace vs::gpu
