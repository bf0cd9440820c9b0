#include "frame/renderer.h"

#include <tbb/blocked_range.h>
#include <tbb/combinable.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <atomic>

#include "base/clock.h"
#include "base/error.h"
#include "exact/exact_raycast.h"
#include "frame/memory_budget.h"
#include "frame/pixel_driver.h"
#include "frame/shadow_technique.h"
#include "scene/camera.h"

namespace vs {
namespace {

// Rays marched side by side by one thread (see castRays).
constexpr int kRayGroup = 4;

// The exact modes' error estimates, summed per thread.
struct ErrorSums {
  double colourMax = 0, colourSum = 0, shadowMax = 0, shadowSum = 0;
  uint64_t budgetPixels = 0;
  void add(double colourError, double firstShadowError) {
    colourMax = std::max(colourMax, colourError);
    colourSum += colourError;
    shadowMax = std::max(shadowMax, firstShadowError);
    shadowSum += firstShadowError;
  }
  void merge(const ErrorSums& x) {
    colourMax = std::max(colourMax, x.colourMax);
    colourSum += x.colourSum;
    shadowMax = std::max(shadowMax, x.shadowMax);
    shadowSum += x.shadowSum;
    budgetPixels += x.budgetPixels;
  }
};

void mergeCounters(RayCounters& total, const RayCounters& c) {
  total.evaluated += c.evaluated;
  total.skipped += c.skipped;
  total.shaded += c.shaded;
  total.meshHits += c.meshHits;
}

// The pixels of one tile, x fastest.
struct Tile {
  int x0 = 0, y0 = 0, width = 0, count = 0;
  int x(int q) const { return x0 + q % width; }
  int y(int q) const { return y0 + q / width; }
};

// Scratch of the SIMD march, one tile's rays, kept per thread.
struct TileScratch {
  std::vector<vec3> origins, directions;
  std::vector<PixelResult> results;
  std::vector<RayMarch> marches;
  std::vector<MeshShade> meshShades;
  void resize(int count) {
    for (auto* v : {&origins, &directions}) v->resize(size_t(count));
    results.resize(size_t(count));
    marches.resize(size_t(count));
    meshShades.resize(size_t(count));
  }
};

// One frame: what every pixel reads (plan, camera, uniforms, shadow data, the exact modes'
// setup), the tile loop, the pixel writer and the per-thread tallies merged into RenderStats.
class FrameRenderer {
 public:
  FrameRenderer(const PreparedScene& p, const RenderOptions& options, Image& img,
                RenderStats& stats);
  // Renders every tile on the options' threads.
  void renderTiles();
  // Merges the per-thread tallies into the stats and checks the image.
  void finish();

 private:
  void allocateImage();
  void takeShadowData();
  void prepareExact();
  Tile tileAt(size_t index) const;
  template <class ShadowFn>
  void renderTile(const Tile& t, ShadowFn& shadowFn, TileScratch& scratch, RayCounters& c);
  template <class ShadowFn>
  void renderTileSimd(const Tile& t, ShadowFn& shadowFn, TileScratch& scratch, RayCounters& c);
  template <class ShadowFn>
  void renderTileInGroups(const Tile& t, ShadowFn& shadowFn, RayCounters& c);
  template <class ShadowFn>
  PixelResult exactPixel(vec3 o, vec3 d, RayCounters& c, ShadowFn& shadowFn, double& colourError,
                         double& firstShadowError);
  Estimate exactShadowAt(glm::dvec3 q, double err);
  void writePixel(int x, int y, const PixelResult& r, double colourError, double firstShadowError);
  void tileDone();

  const PreparedScene& p_;
  const RenderOptions& options_;
  Image& img_;
  RenderStats& stats_;
  const RenderDesc& rd_;
  RenderPlan plan_;
  bool exactShadows_ = false;
  Camera camera_;
  RaycastSetup setup_;
  std::shared_ptr<const ShadowState> shadow_;
  uint64_t feelerSkippedBefore_ = 0;
  const MeshScene* meshes_ = nullptr;
  LaneShadow laneShadow_;  // the lanes' shadow paths (renderTiles)
  int tilesX_ = 0;
  size_t tileCount_ = 0;
  tbb::combinable<RayCounters> counters_;
  tbb::combinable<ErrorSums> errors_;
  std::atomic<size_t> tilesDone_{0};
  // The exact modes.
  ExactRaycastSetup exactSetup_;
  double colourPerShadow_ = 0, shadowError_ = 0;
  ExactForm exactForm_ = ExactForm::None;
  // Counted per call: an exact light path costs thousands of integrand evaluations, one
  // relaxed increment is nothing beside it.
  std::atomic<uint64_t> exactPaths_{0};
};

FrameRenderer::FrameRenderer(const PreparedScene& p, const RenderOptions& options, Image& img,
                             RenderStats& stats)
    : p_(p),
      options_(options),
      img_(img),
      stats_(stats),
      rd_(p.scene.render),
      plan_(makeRenderPlan(p, Backend::Cpu, options.mode)) {
  // Before any buffer of the frame or the shadow data is allocated: what the plan keeps.
  checkMemory(estimateRenderMemory(p.scene, memoryNeedsOf(plan_, p)), p.scene.sourceName);
  allocateImage();
  camera_ = namingFile(p.scene.sourceName, [&] {
    return makeCamera(p.scene.camera, p.volume.extentWorld(), rd_.width, rd_.height,
                      options.azimuthOffsetDeg);
  });
  setup_ = makeRaycastSetup(p);
  takeShadowData();
  prepareExact();
  meshes_ = p.meshes.get();
  const int tile = rd_.tileSize;
  tilesX_ = (rd_.width + tile - 1) / tile;
  tileCount_ = size_t(tilesX_) * size_t((rd_.height + tile - 1) / tile);
}

void FrameRenderer::allocateImage() {
  img_.width = rd_.width;
  img_.height = rd_.height;
  exactShadows_ = usesExactShadows(options_.mode);
  img_.channels = exactShadows_ ? exactChannels() : frameChannels();
  img_.pixels.resize(size_t(img_.width) * img_.height * img_.channels.size());
}

// Shadow data as the plan names it: reused from the cache when nothing it depends on changed.
void FrameRenderer::takeShadowData() {
  if (options_.cache) {
    shadow_ = options_.cache->get(p_, setup_, plan_, options_.recomputeShadows, stats_.shadowBuilt,
                                  options_.shadowProgress);
  } else {
    shadow_ = buildShadowState(p_, setup_, plan_, options_.shadowProgress);
    stats_.shadowBuilt = true;
  }
  stats_.shadowBuildMs = stats_.shadowBuilt ? shadow_->buildMs : 0.0;
  stats_.shadowBuiltWhat = shadow_->builtWhat;
  stats_.feelerSkippedInBuild = shadow_->feelerSkippedInBuild;
  stats_.texelsWithoutSamples = shadow_->texelsWithoutSamples;
  stats_.shadowCellsAll = shadow_->volume.factor.size();
  stats_.shadowCellsBuilt = shadow_->shadowCellsBuilt;
  stats_.shadowCellsReadable = shadow_->shadowCellsReadable;
  stats_.sweepSegmentsWithoutSamples = shadow_->sweepSegmentsWithoutSamples;
  feelerSkippedBefore_ = shadow_->feelerSkippedTotal();
}

void FrameRenderer::prepareExact() {
  exactSetup_.referenceStepWorld = p_.scene.render.referenceStepVoxels * p_.volume.minSpacing();
  exactSetup_.error = p_.scene.render.exactError;
  exactSetup_.kinks = &shadow_->exact.kinks;
  exactSetup_.stepShadow = hasStepShadow(shadow_->technique);
  // The shadow factors' requested error: on S, and small enough that the colour's share of it
  // (dc/dS times the opacity of the samples it shades) stays within the requested error.
  colourPerShadow_ = colourBounds(setup_).perShadow;
  shadowError_ = exactSetup_.error / std::max(1.0, colourPerShadow_);
  exactForm_ = exactFormOf(shadow_->technique);
}

Tile FrameRenderer::tileAt(size_t index) const {
  const int tile = rd_.tileSize;
  Tile t;
  t.x0 = int(index % size_t(tilesX_)) * tile;
  t.y0 = int(index / size_t(tilesX_)) * tile;
  const int x1 = std::min(t.x0 + tile, rd_.width), y1 = std::min(t.y0 + tile, rd_.height);
  t.width = x1 - t.x0;
  t.count = t.width * (y1 - t.y0);
  return t;
}

Estimate FrameRenderer::exactShadowAt(glm::dvec3 q, double err) {
  if (exactForm_ != ExactForm::None) exactPaths_.fetch_add(1, std::memory_order_relaxed);
  return exactShadow(*shadow_, setup_, q, err);
}

// The exact modes, ray by ray: the pixel with its colour's error bound (colourError) and the
// first contributing sample's exact shadow with that one's (firstShadowError).
template <class ShadowFn>
PixelResult FrameRenderer::exactPixel(vec3 o, vec3 d, RayCounters& c, ShadowFn& shadowFn,
                                      double& colourError, double& firstShadowError) {
  const MeshShade mesh = shadeMesh(meshes_, setup_, o, d, shadowFn);
  const double meshShadowError =
      mesh.stop.behind ? exactShadowAt(glm::dvec3(mesh.pWorld), shadowError_).error : 0.0;
  auto exactShadowFn = [&](glm::dvec3 q, double err) { return exactShadowAt(q, err); };
  PixelResult r;
  if (options_.mode == ShadowMode::Exact) {
    // The continuous integral with the technique's exact shadow.
    ExactPixel e = castRayExact(setup_, exactSetup_, o, d, exactShadowFn, mesh.stop);
    r = e.result;
    colourError = e.error;
    if (e.budgetSpent) ++errors_.local().budgetPixels;
    c.evaluated += uint64_t(r.samples);
  } else {
    // The discrete march keeping the largest error of its shadow factors: the colour's error
    // is at most that times dc/dS times the opacity.
    double worst = 0;
    auto S = [&](vec3 q, int*) {
      Estimate e = exactShadowAt(glm::dvec3(q), shadowError_);
      worst = std::max(worst, e.error);
      return Real(e.value);
    };
    r = castRay(setup_, o, d, c, S, mesh.stop);
    colourError = worst * colourPerShadow_ * double(r.opacity);
  }
  if (r.depth >= 0) {
    // The first sample's exact S with its own estimate (the shadow channel); the discrete
    // march has already placed the sample.
    if (options_.mode == ShadowMode::Exact) r.firstWorld = o + r.depth * d;
    Estimate e = exactShadowAt(glm::dvec3(r.firstWorld), shadowError_);
    r.shadowFirst = Real(e.value);
    firstShadowError = e.error;
  }
  // The mesh behind the volume: its shadow's error seen through what is left.
  colourError += (1 - double(r.opacity)) * colourPerShadow_ * meshShadowError;
  // A mesh seen through empty space is the pixel's first contributing sample.
  if (r.depth < 0 && mesh.stop.behind) firstShadowError = meshShadowError;
  finishPixel(mesh, r, c);
  return r;
}

// One pixel's channels, in the frame's channel table (frame_channels.h).
void FrameRenderer::writePixel(int x, int y, const PixelResult& r, double colourError,
                               double firstShadowError) {
  float* px = &img_.at(x, y, 0);
  auto put = [px](FrameChannel c, float v) { px[size_t(c)] = v; };
  put(FrameChannel::R, float(r.rgba.r));
  put(FrameChannel::G, float(r.rgba.g));
  put(FrameChannel::B, float(r.rgba.b));
  put(FrameChannel::A, float(r.rgba.a));
  put(FrameChannel::Depth, float(r.depth));
  put(FrameChannel::Samples, float(r.samples));
  put(FrameChannel::Opacity, float(r.opacity));
  put(FrameChannel::Shadow, float(r.shadowFirst));
  put(FrameChannel::LightDistance,
      r.depth >= 0 ? float(shadow_->lightSpace.lightDistance(r.firstWorld)) : -1.0f);
  put(FrameChannel::Layers, float(r.layersFirst));
  put(FrameChannel::MeshTriangle, float(r.meshTriangle));
  if (!exactShadows_) return;
  px[size_t(ExactChannel::ExactError)] = float(colourError);
  px[size_t(ExactChannel::ShadowError)] = float(firstShadowError);
  errors_.local().add(colourError, firstShadowError);
}

void FrameRenderer::tileDone() {
  const size_t done = ++tilesDone_;
  if (options_.progress) options_.progress(done, tileCount_);
}

// The whole tile through the SIMD lanes (a lane whose ray ends takes the next).
template <class ShadowFn>
void FrameRenderer::renderTileSimd(const Tile& t, ShadowFn& shadowFn, TileScratch& s,
                                   RayCounters& c) {
  s.resize(t.count);
  for (int q = 0; q < t.count; ++q)
    camera_.generateRay(t.x(q), t.y(q), s.origins[size_t(q)], s.directions[size_t(q)]);
  drivePixelsSimd(setup_, meshes_, s.origins.data(), s.directions.data(), t.count, s.results.data(),
                  s.marches.data(), s.meshShades.data(), c, shadowFn, laneShadow_);
  for (int q = 0; q < t.count; ++q) writePixel(t.x(q), t.y(q), s.results[size_t(q)], 0.0, 0.0);
}

// The tile's pixels in groups of kRayGroup rays marched side by side.
template <class ShadowFn>
void FrameRenderer::renderTileInGroups(const Tile& t, ShadowFn& shadowFn, RayCounters& c) {
  for (int first = 0; first < t.count; first += kRayGroup) {
    vec3 o[kRayGroup], d[kRayGroup];
    PixelResult r[kRayGroup];
    const int group = std::min(kRayGroup, t.count - first);
    for (int k = 0; k < kRayGroup; ++k) {
      const int q = first + std::min(k, group - 1);  // a short group repeats its last ray
      camera_.generateRay(t.x(q), t.y(q), o[k], d[k]);
    }
    double colourError[kRayGroup] = {}, firstShadowError[kRayGroup] = {};
    // The discrete march through the one per-pixel driver (meshes, march, finish).
    if (!exactShadows_ && group == kRayGroup) {
      drivePixels<kRayGroup>(setup_, meshes_, o, d, r, c, shadowFn);
    } else if (!exactShadows_) {
      // A short group: its rays alone.
      for (int k = 0; k < group; ++k) r[k] = drivePixel(setup_, meshes_, o[k], d[k], c, shadowFn);
    } else {
      for (int k = 0; k < group; ++k)
        r[k] = exactPixel(o[k], d[k], c, shadowFn, colourError[k], firstShadowError[k]);
    }
    for (int k = 0; k < group; ++k)
      writePixel(t.x(first + k), t.y(first + k), r[k], colourError[k], firstShadowError[k]);
  }
}

// The SIMD march where the plan says it runs (simdMarchPath), else the scalar one.
template <class ShadowFn>
void FrameRenderer::renderTile(const Tile& t, ShadowFn& shadowFn, TileScratch& scratch,
                               RayCounters& c) {
  if (plan_.simdMarch)
    renderTileSimd(t, shadowFn, scratch, c);
  else
    renderTileInGroups(t, shadowFn, c);
  tileDone();
}

void FrameRenderer::renderTiles() {
  const std::optional<PlainFeeler> plainFeeler = plainFeelerOf(*shadow_);
  const std::optional<PlainDeepMap> plainDeepMap = plainDeepMapOf(*shadow_);
  laneShadow_ = LaneShadow{plainFeeler ? &*plainFeeler : nullptr,
                           plainDeepMap ? &*plainDeepMap : nullptr, unshadowedOf(*shadow_)};
  auto t0 = Clock::now();
  tbb::task_arena arena(options_.threads > 0 ? options_.threads : tbb::task_arena::automatic);
  stats_.threads = arena.max_concurrency();
  withShadowFunction(
      *shadow_, setup_,
      [&](auto shadowFn) {
        arena.execute([&] {
          tbb::parallel_for(tbb::blocked_range<size_t>(0, tileCount_, 1), [&](const auto& range) {
            RayCounters& c = counters_.local();
            TileScratch scratch;
            for (size_t ti = range.begin(); ti != range.end(); ++ti)
              renderTile(tileAt(ti), shadowFn, scratch, c);
          });
        });
      },
      shadowError_);
  stats_.renderMs = msSince(t0);
}

void FrameRenderer::finish() {
  stats_.feelerSkippedInFrame = shadow_->feelerSkippedTotal() - feelerSkippedBefore_;
  stats_.rays = uint64_t(rd_.width) * uint64_t(rd_.height);
  RayCounters total;
  counters_.combine_each([&](const RayCounters& c) { mergeCounters(total, c); });
  stats_.meshHits = total.meshHits;
  stats_.samplesEvaluated = total.evaluated;
  stats_.samplesSkipped = total.skipped;
  stats_.samplesShaded = total.shaded;
  // Sums over pixels in any order: the mean may differ in its last bits between thread
  // counts; the images never do.
  ErrorSums e;
  errors_.combine_each([&](const ErrorSums& x) { e.merge(x); });
  stats_.exactErrorMax = e.colourMax;
  stats_.exactErrorMean = stats_.rays ? e.colourSum / double(stats_.rays) : 0.0;
  stats_.exactBudgetPixels = e.budgetPixels;
  (exactForm_ == ExactForm::Opaque ? stats_.exactOpaquePaths : stats_.exactTransmittancePaths) =
      exactPaths_.load();
  stats_.shadowErrorMax = e.shadowMax;
  stats_.shadowErrorMean = stats_.rays ? e.shadowSum / double(stats_.rays) : 0.0;
  recordMeasurements(plan_, p_, stats_);
  stats_.plan = std::move(plan_);
  requireFinite(img_, "the CPU reference");
}

}  // namespace

Image renderFrame(const PreparedScene& p, const RenderOptions& options, RenderStats& stats) {
  Image img;
  renderFrameInto(p, options, img, stats);
  return img;
}

void renderFrameInto(const PreparedScene& p, const RenderOptions& options, Image& img,
                     RenderStats& stats) {
  FrameRenderer frame(p, options, img, stats);
  frame.renderTiles();
  frame.finish();
}

}  // namespace vs
