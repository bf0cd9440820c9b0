// @brief The per-pixel parity oracle: the CPU reference (discrete mode) against the GPU path,
// channel by channel, with the pixels where a discrete event differs (first hit, termination
// step, an opaque shadow test, deep-shadow layers) counted apart, and for the worst pixels the
// first sample and stage where the two traces part (entry point, empty-space skipping, field
// value, transfer function, opacity correction, shadow lookup, compositing, termination).
//
// @warning A bug shared by both twins is invisible here: keep the closed-form and convergence
// tests of the reference beside this check.
#pragma once

#include <algorithm>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "gpu_renderer.h"

namespace vs::gpu {

// The noise envelope: off the discrete events the two sides run the same operations on the same
// inputs; the transcendentals (exp2, log2, pow) are the project's own on both sides, so what
// may remain is a driver's division, sqrt or fused multiply-add where the shaders' `precise`
// is ignored, a few ulp per operation. A pixel's difference then grows with the samples behind
// it: the primary march's (each composites one opacity-corrected sample) and, for the
// techniques whose shadow factor is a transmittance (rays, rays-cached, the deep shadow maps),
// the light path's (feeler or texel-ray samples, each another opacity correction), counted as
// the first contributing sample's light distance over the feeler step; and the work outside the
// march, a mesh hit's Phong shading (pow(x, shininess) multiplies x's relative error by the
// exponent, so it counts as 1 + shininess samples) and the final composite
// (kEnvelopeFixedSamples).
// kParityNoiseMeasuredUlps is the worst measured with this count on llvmpipe (`volshadow parity
// builtin:S --technique T --set parity.noise_ulps_per_sample=1e9 --json`, field `noise`): 0 on
// every technique of every built-in at 32x32 and 64x64 default settings (the feeler caches'
// cells at 32^3), and on `mixed` at 96x96 (all) and 128x128 (six), where every pixel off the
// discrete events is bitwise equal. Three times that would allow no difference at all, which no
// driver with its own division could meet, so the envelope is the larger of that and
// kParityNoiseFloorUlps: one ulp per sample, a floor that also covers a driver's own
// transcendentals (0.31 ulps per sample with llvmpipe's exp2/log2/pow in place of the
// project's). A planted error of 1e-4 in one pixel is caught up to 1,600 samples.
constexpr double kEnvelopeFixedSamples = 2;
constexpr double kParityNoiseMeasuredUlps = 0.0;
constexpr double kParityNoiseMarginFactor = 3.0;
constexpr double kParityNoiseFloorUlps = 1.0;
constexpr double kParityNoiseUlpsPerSample =
    std::max(kParityNoiseMarginFactor * kParityNoiseMeasuredUlps, kParityNoiseFloorUlps);
static_assert(kParityNoiseUlpsPerSample >= kParityNoiseMarginFactor * kParityNoiseMeasuredUlps,
              "the envelope keeps a margin over the measured noise");
constexpr double kFloatUlp = 1.0 / 16777216.0;  // 2^-24: half an ulp of 1, a float's unit roundoff

// Tolerances: data beside the scene (its `parity` object) or the built-in table.
struct ParityTolerance {
  double absError = 1e-3;           // `abs_error`: a value differing by more is over tolerance
  double maxShareOver = 0.0005;     // `max_share_over`: share of pixels over it (0.05%)
  double maxAbs = 1.0 / 255.0;      // `max_abs`: no pixel over this unless a discrete event
  double maxMeanAbs = 1e-4;         // `max_mean_abs`: mean abs difference of a channel
  double maxDiscreteShare = 0.001;  // `max_discrete_share`: discrete-event pixels (0.1%)
  // `noise_ulps_per_sample`: off the discrete events, a pixel may differ by at most this many
  // float ulps (2^-24) per sample its march evaluated (the noise envelope, README "Parity").
  double noiseUlpsPerSample = kParityNoiseUlpsPerSample;
};
// Reads a `parity` object strictly over `base` (unknown keys are errors naming `file`).
ParityTolerance parseParityTolerance(const nlohmann::json& obj, const std::string& file,
                                     ParityTolerance base = {});
// The tolerance of `builtin:<name>` (the table) or of a scene file (its `parity` object, else
// the defaults).
ParityTolerance parityToleranceFor(const std::string& sceneNameOrPath);

struct ChannelStats {
  std::string name;
  double maxAbs = 0, meanAbs = 0, rmse = 0, psnr = 0;  // psnr in dB for peak 1; inf: identical
  size_t over = 0;       // pixels off the discrete events with abs error > absError
  size_t differing = 0;  // pixels not bitwise equal
};

struct DiscreteCounts {
  size_t hit = 0;         // first hit (depth channel) differs
  size_t samples = 0;     // termination step (samples channel) differs
  size_t shadow = 0;      // an opaque technique's 0/1 (or PCF count) shadow test differs
  size_t layers = 0;      // deep shadow map layers differ
  size_t mesh = 0;        // the mesh triangle a ray ends at differs (rasterizer vs Embree at edges)
  size_t shadowData = 0;  // a shadow query read a texel or cell whose outcome differs (below)
  size_t primary = 0;     // pixels with an event of their own march (all but shadowData)
  size_t any = 0;         // pixels with at least one of these
};

// One sample of a pixel's march, as the CPU or the GPU trace records it.
struct SampleTrace {
  int i = 0;
  float t = 0, intensity = 0, alpha = 0, shadow = -1;
  float layers = -1;  // deep shadow map vertices at the first shaded sample's texel; -1: other
  glm::vec4 rgba{0}, dst{0};
};
struct PixelTrace {
  bool hit = false;
  float tEntry = 0;
  int sampleCount = 0;
  int end = 0;                       // the index after the last sample when the march ended
  float endOpacity = 0;              // opacity then
  float terminationOpacity = 1;      // the scene's early-termination threshold
  std::vector<SampleTrace> samples;  // evaluated samples only (empty-space jumps left out)
};

struct Localization {
  int px = 0, py = 0;
  std::string why;     // "largest colour difference", "discrete event: samples", ...
  bool found = false;  // a per-sample difference beyond float noise was found
  int sample = -1;     // its sample index (-1: before the first sample)
  std::string stage;   // mesh hit | entry point | empty-space skipping | field value | transfer
                      // function | opacity correction | shadow lookup | compositing | termination |
                      // march ended early
  std::string detail;  // the two values
  // Of the samples both traces evaluated at the same index, how many agree to the bit, per
  // stage: the measure of where float differences enter (transcendentals, division).
  int compared = 0;
  int bitwiseT = 0, bitwiseField = 0, bitwiseTransfer = 0, bitwiseAlpha = 0, bitwiseShadow = 0,
      bitwiseDst = 0;
};

// The technique's precomputed data, GPU against CPU (built from the same parameters).
struct ShadowDataDiff {
  std::string what;         // "shadow map", "deep shadow map", "shadow volume"
  size_t texels = 0;        // texels (cells) compared
  size_t differing = 0;     // not bitwise equal
  size_t eventDiffers = 0;  // a discrete outcome differs: hit / no hit, a polyline vertex
  double maxAbs = 0;        // largest difference of the values where both agree on the event
};
// `cellEvents` (per shadow-volume cell, may be empty): the cells whose outcome differs
// (ShadowDataEvents::cell), counted as events rather than in the values' difference.
std::vector<ShadowDataDiff> compareShadowData(const ShadowState& cpu, const GpuShadowData& gpu,
                                              const std::vector<uint8_t>& cellEvents = {});

struct ParityReport {
  int width = 0, height = 0;
  std::vector<ChannelStats> channels;
  DiscreteCounts discrete;
  std::vector<uint8_t> discreteMask;  // per pixel, 1: a discrete event differs
  double worstAbs = 0;                // largest colour difference off the discrete pixels
  int worstX = -1, worstY = -1;
  // Off the discrete events: the largest difference in ulps (2^-24) per evaluated sample, and
  // its pixel (the noise envelope's measure).
  double worstUlpsPerSample = 0;
  int noiseX = -1, noiseY = -1;
  std::vector<std::string> failures;  // empty: within tolerance
  std::vector<Localization> localized;
  std::vector<ShadowDataDiff> shadowData;
  bool pass() const { return failures.empty(); }
  nlohmann::json toJson() const;
};
// Adds a failure for shadow data (a map, a shadow volume) whose share of texels with a
// different discrete outcome is over `max_discrete_share`.
void checkShadowDataEvents(ParityReport& r, const ParityTolerance& tol);

// Whether a differing shadow-volume cell is a discrete outcome: the opaque feelers' cells are
// their threshold test, 0 or 1 (times the meshes' factor). The light sweep's opaque cells are
// not: each is its upstream slice's bilinear value times the segment's 0/1 test, and the offset's
// gather interpolates those, a continuous field compared as values, as the transmittance
// sweep's is. (On engine the two sides' opaque fields differ only where products approach the
// smallest normal float, by at most 4.8e-35; counted as outcomes they would fail 3.37% of cells.)
bool shadowVolumeCellsAreOutcomes(Technique technique, const std::string& build);

// Pixels whose march (or mesh hit) asked for a shadow that depends on shadow data whose
// discrete outcome differs between the CPU and the GPU: a mesh-depth-map texel (hit or not,
// which surface: at a mesh's light-space silhouette the rasterizer's 1/256-texel vertex snapping
// and Embree's exact test can disagree), a deep-shadow texel (its vertex count, or a vertex at
// another sample: the slope-window test tipped by float noise), a shadow-map depth test (PCF
// included), or an opaque shadow volume's cell where shadowVolumeCellsAreOutcomes (its
// threshold test). A query counts when its answer can change with the GPU's data; for a cached
// technique, when one of the 8 cells it blends was built from such a query or is such a cell.
// Empty when nothing differs.
struct ShadowDataEvents {
  std::vector<uint8_t> pixel;  // per pixel, 1: a query depends on a differing outcome
  std::vector<uint8_t> cell;   // per shadow-volume cell (cached techniques), 1: its outcome
};
ShadowDataEvents shadowDataEventPixels(const PreparedScene& p, const ShadowState& cpu,
                                       const GpuShadowData& gpu);

// `shadowDataEvents` (per pixel, may be empty) adds shadowDataEventPixels() to the discrete
// events.
// What the noise envelope counts besides the primary samples (kEnvelopeFixedSamples above).
struct EnvelopeCounts {
  double lightSamplesPerWorld = 0;  // feeler samples per world unit of light distance (0: the
                                    // shadow factor is not a sampled transmittance)
  double pixelSamples = kEnvelopeFixedSamples;  // per pixel: the composite, a mesh's shading
};
EnvelopeCounts envelopeCountsFor(const PreparedScene& p, const ShadowState& st);
ParityReport compareImages(const Image& cpu, const Image& gpu, const ParityTolerance& tol,
                           Technique technique, const std::vector<uint8_t>& shadowDataEvents = {},
                           const EnvelopeCounts& counts = {});
// Samples behind a pixel's value, the noise envelope's count.
double envelopeSamples(double primarySamples, double lightDistanceWorld, const EnvelopeCounts& c);
// Per pixel: black (equal) -> red -> yellow -> white at `scale` of colour difference;
// discrete-event pixels magenta.
Image differenceHeatMap(const Image& cpu, const Image& gpu, const ParityReport& report,
                        double scale);

// The CPU's march of pixel (px, py), recorded sample by sample through the renderer's own
// per-pixel driver (reference/frame/pixel_driver.h): each record is what marchStep computed, handed
// to an observer, nothing re-derived.
PixelTrace traceCpuPixel(const PreparedScene& prepared, const ShadowState& shadow,
                         double azimuthOffsetDeg, int px, int py);
PixelTrace toPixelTrace(const GpuTrace& gpu);
// The first sample and stage where two traces differ beyond float noise.
Localization compareTraces(const PixelTrace& cpu, const PixelTrace& gpu);

// Flushes denormals (FTZ and DAZ in MXCSR) on this thread while it lives, as llvmpipe runs its
// shaders; TBB arenas created meanwhile capture the setting for their worker threads (the
// implicit arena keeps what it was created with: run the work in a new arena).
class ScopedFlushDenormals {
 public:
  ScopedFlushDenormals();
  ~ScopedFlushDenormals();

 private:
  unsigned saved_;
};

// The CPU reference failed while rendering the scene (a GPU failure is a GpuError).
class ReferenceError : public std::runtime_error {
 public:
  explicit ReferenceError(const std::string& message) : std::runtime_error(message) {}
};

struct ParityRun {
  Image cpu, gpu;
  ParityReport report;
  double cpuMs = 0, gpuMs = 0;
};
// Renders the scene both ways, compares, and localizes up to `localizeCount` worst pixels.
// Throws GpuError when the GPU path fails, ReferenceError when the CPU render does.
ParityRun runParity(const PreparedScene& prepared, GpuRenderer& gpu, const ParityTolerance& tol,
                    int localizeCount, ShaderFault fault = ShaderFault::None);

}  // namespace vs::gpu
