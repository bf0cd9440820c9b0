#include "renderer.h"

#include <tbb/blocked_range.h>
#include <tbb/combinable.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <chrono>
#include <cmath>

#include "builtin_scenes.h"
#include "camera.h"
#include "error.h"
#include "exact_raycast.h"
#include "memory_budget.h"
#include "pixel_driver.h"
#include "shadow_technique.h"

namespace vs {
namespace {

// Rays marched side by side by one thread (see castRays).
constexpr int kRayGroup = 4;

// The parsed model name (scene.cpp admits only these three).
ShadingModel shadingModelOf(const ShadingDesc& d) {
  if (d.model == "emission-absorption") return ShadingModel::EmissionAbsorption;
  if (d.model == "single-scattering") return ShadingModel::SingleScattering;
  return ShadingModel::Phong;
}

double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

const std::vector<std::string>& frameChannels() {
  static const std::vector<std::string> names = {"R",
                                                 "G",
                                                 "B",
                                                 "A",
                                                 "depth",
                                                 "samples",
                                                 "opacity",
                                                 "shadow",
                                                 "light_distance",
                                                 "layers",
                                                 "mesh_triangle"};
  return names;
}

const std::vector<std::string>& exactChannels() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n = frameChannels();
    n.push_back("exact_error");
    n.push_back("shadow_error");
    return n;
  }();
  return names;
}

int Image::channelIndex(const std::string& name) const {
  for (size_t i = 0; i < channels.size(); ++i)
    if (channels[i] == name) return int(i);
  return -1;
}

PreparedScene prepareScene(const Scene& scene, CropTo cropTo) {
  auto t0 = std::chrono::steady_clock::now();
  VolumeSource src = scene.volume.source;
  src.cropToContent = scene.render.leaveOut;
  RawGrid grid = src.builtin.empty() ? loadRawGrid(src) : generateBuiltinVolume(src.builtin);
  double loadMs = msSince(t0);
  PreparedScene p = prepareScene(scene, std::move(grid), cropTo);
  p.loadMs = loadMs;
  return p;
}

std::optional<double> tauTestedBy(const Scene& scene) {
  if (!techniqueTakes(scene.technique.name, "tau")) return std::nullopt;
  return scene.technique.tau;
}

namespace {

// Why the volume is not cropped to the cells its transfer function can see; empty: it may be.
std::string whyNoTransferCrop(const Scene& scene, CropTo cropTo) {
  if (cropTo == CropTo::Content)
    return "the prepared volume serves other techniques and settings (a sweep or contact "
           "sheet): only the content is cropped";
  if (scene.transfer.preintegrated)
    return "pre-integrated segments read the intensity at both ends whatever its alpha: voxels "
           "of alpha 0 are kept";
  return "";
}

}  // namespace

PreparedScene prepareScene(const Scene& scene, RawGrid grid, CropTo cropTo) {
  PreparedScene p;
  p.scene = scene;
  auto t1 = std::chrono::steady_clock::now();
  if (scene.volume.spacing) grid.spacing = *scene.volume.spacing;
  p.window = scene.volume.window ? *scene.volume.window : defaultWindow(grid);
  p.table.entries = scene.transfer.buildTable();
  if (scene.render.leaveOut) {
    p.volume = cropToContent(grid, p.window, p.crop);
    p.crop.transferReason = whyNoTransferCrop(scene, cropTo);
    if (p.crop.transferReason.empty())
      p.volume = cropToSeen(p.volume, IntensityWindow(p.window)(grid.outside),
                            SeenRule{&p.table, tauTestedBy(scene)}, p.crop);
  } else {
    p.volume = applyWindow(grid, p.window);
    p.crop.reason = "render.leave_out is false";
    p.crop.fullDims = grid.dims;
    p.crop.window = {ivec3(0), grid.dims};
    p.crop.fullBytes = p.crop.storedBytes = p.volume.storedVoxelCount() * sizeof(float);
    p.crop.contentWindow = p.crop.window;
    p.crop.contentBytes = p.crop.storedBytes;
    p.crop.transferReason = "render.leave_out is false";
  }
  if (scene.transfer.preintegrated)
    p.preint = buildPreintegratedTable(p.table.entries,
                                       scene.render.stepVoxels / scene.render.referenceStepVoxels);
  if (scene.render.emptySpaceSkipping) p.skip = buildEmptySpaceGrid(p.volume, p.table);
  p.buildMs = msSince(t1);
  if (!scene.meshes.empty()) {
    auto t2 = std::chrono::steady_clock::now();
    p.meshes = std::make_shared<MeshScene>(loadMeshes(scene.meshes, scene.sourceName));
    p.meshBuildMs = msSince(t2);
  }
  return p;
}

RaycastSetup makeRaycastSetup(const PreparedScene& p) {
  const Scene& sc = p.scene;
  const Volume& v = p.volume;
  RaycastSetup s;
  // A volume cropped to what one scene can see (cropToSeen) serves only scenes that see as little.
  const std::string mismatch =
      transferCropMismatch(p.crop, p.table.entries, sc.transfer.preintegrated, tauTestedBy(sc));
  if (!mismatch.empty())
    throw std::logic_error("volume cropped to the cells another scene sees (" + mismatch +
                           "): prepare it with CropTo::Content");
  s.volume = makeVolumeTexture(v.intensity.data(), v.dims, v.windowLo, v.windowDims);
  s.transfer.texels = p.table.entries.data();
  s.transfer.size = p.table.size();
  if (p.preint.valid()) {
    // The table is built for one segment length (prepareScene): a scene whose step changed
    // since must be prepared again.
    if (p.preint.stepRatio != sc.render.stepVoxels / sc.render.referenceStepVoxels)
      throw std::logic_error("pre-integrated table built for another render.step");
    s.preint.texels = p.preint.entries.data();
    s.preint.size = p.preint.size;
  }
  s.boxMinWorld = vec3(v.boxMinWorld());
  s.boxMaxWorld = vec3(v.boxMaxWorld());
  s.invExtentWorld = Real(1) / (s.boxMaxWorld - s.boxMinWorld);
  s.dimsReal = vec3(v.dims);
  s.spacingWorld = vec3(v.spacing);
  s.stepWorld = Real(sc.render.stepVoxels * v.minSpacing());
  s.stepRatio = Real(sc.render.stepVoxels / sc.render.referenceStepVoxels);
  s.terminationOpacity = Real(sc.render.terminationOpacity);
  s.phong = {Real(sc.shading.ambient),   Real(sc.shading.diffuse), Real(sc.shading.specular),
             Real(sc.shading.shininess), sc.shading.enabled,       shadingModelOf(sc.shading),
             Real(sc.shading.anisotropy)};
  s.light.directional = sc.light.type == "directional";
  s.light.toLightWorld = vec3(glm::normalize(sc.light.direction));
  s.light.positionWorld = vec3(sc.light.position);
  s.light.radiance = vec3(sc.light.color * sc.light.intensity);
  glm::dvec4 bg = sc.render.background;
  s.background = vec4(bg.r * bg.a, bg.g * bg.a, bg.b * bg.a, bg.a);
  s.skip = p.skip.valid() ? &p.skip : nullptr;
  return s;
}

Image renderFrame(const PreparedScene& p, const RenderOptions& options, RenderStats& stats) {
  Image img;
  renderFrameInto(p, options, img, stats);
  return img;
}

std::shared_ptr<const ShadowState> ShadowCache::get(const PreparedScene& p,
                                                    const RaycastSetup& setup,
                                                    const RenderPlan& plan, bool forceRebuild,
                                                    bool& built, const ProgressFn& progress) {
  // Data built for the scene's technique, or none when the plan left the shadow out.
  std::string key = shadowCacheKey(p.scene, plan.mode) + (plan.shadowLeftOut ? " left out" : "");
  built = forceRebuild || !state_ || key != key_;
  if (built) {
    state_ = buildShadowState(p, setup, plan, progress);
    key_ = std::move(key);
  }
  return state_;
}

void renderFrameInto(const PreparedScene& p, const RenderOptions& options, Image& img,
                     RenderStats& stats) {
  const RenderDesc& rd = p.scene.render;
  RenderPlan plan = makeRenderPlan(p, Backend::Cpu, options.mode);
  // Before any buffer of the frame or the shadow data is allocated: what the plan keeps.
  checkMemory(estimateRenderMemory(p.scene, memoryNeedsOf(plan, p)), p.scene.sourceName);
  img.width = rd.width;
  img.height = rd.height;
  const bool exactShadows = usesExactShadows(options.mode);
  img.channels = exactShadows ? exactChannels() : frameChannels();
  img.pixels.resize(size_t(img.width) * img.height * img.channels.size());
  const Camera camera = namingFile(p.scene.sourceName, [&] {
    return makeCamera(p.scene.camera, p.volume.extentWorld(), rd.width, rd.height,
                      options.azimuthOffsetDeg);
  });
  const RaycastSetup setup = makeRaycastSetup(p);

  // Shadow data as the plan names it: reused from the cache when nothing it depends on changed.
  std::shared_ptr<const ShadowState> shadow;
  if (options.cache) {
    shadow = options.cache->get(p, setup, plan, options.recomputeShadows, stats.shadowBuilt,
                                options.shadowProgress);
  } else {
    shadow = buildShadowState(p, setup, plan, options.shadowProgress);
    stats.shadowBuilt = true;
  }
  stats.shadowBuildMs = stats.shadowBuilt ? shadow->buildMs : 0.0;
  stats.shadowBuiltWhat = shadow->builtWhat;
  stats.feelerSkippedInBuild = shadow->feelerSkippedInBuild;
  stats.texelsWithoutSamples = shadow->texelsWithoutSamples;
  stats.shadowCellsAll = shadow->volume.factor.size();
  stats.shadowCellsBuilt = shadow->shadowCellsBuilt;
  stats.shadowCellsReadable = shadow->shadowCellsReadable;
  stats.sweepSegmentsWithoutSamples = shadow->sweepSegmentsWithoutSamples;
  const uint64_t feelerSkippedBefore = shadow->feelerSkippedTotal();

  const int tile = rd.tileSize;
  const int tilesX = (rd.width + tile - 1) / tile, tilesY = (rd.height + tile - 1) / tile;
  const size_t tileCount = size_t(tilesX) * tilesY;
  tbb::combinable<RayCounters> counters;
  struct ErrorSums {
    double colourMax = 0, colourSum = 0, shadowMax = 0, shadowSum = 0;
    uint64_t budgetPixels = 0;
  };
  tbb::combinable<ErrorSums> errors;
  std::atomic<size_t> tilesDone{0};
  const LightSpace& lightSpace = shadow->lightSpace;
  ExactRaycastSetup exactSetup;
  exactSetup.referenceStepWorld = p.scene.render.referenceStepVoxels * p.volume.minSpacing();
  exactSetup.error = p.scene.render.exactError;
  exactSetup.kinks = &shadow->exact.kinks;
  exactSetup.stepShadow = hasStepShadow(shadow->technique);
  // The shadow factors' requested error: on S, and small enough that the colour's share of it
  // (dc/dS times the opacity of the samples it shades) stays within the requested error.
  const double colourPerShadow = colourBounds(setup).perShadow;
  const double shadowError = exactSetup.error / std::max(1.0, colourPerShadow);
  // Counted per call: an exact light path costs thousands of integrand evaluations, one
  // relaxed increment is nothing beside it.
  std::atomic<uint64_t> exactPaths{0};
  const ExactForm exactForm = exactFormOf(shadow->technique);
  auto exactShadowAt = [&](glm::dvec3 q, double err) {
    if (exactForm != ExactForm::None) exactPaths.fetch_add(1, std::memory_order_relaxed);
    return exactShadow(*shadow, setup, q, err);
  };

  const MeshScene* meshes = p.meshes.get();
  // The exact modes, ray by ray: the pixel with its colour's error bound (colourError) and the
  // first contributing sample's exact shadow with that one's (firstShadowError).
  auto exactPixel = [&](vec3 o, vec3 d, RayCounters& c, auto& shadowFn, double& colourError,
                        double& firstShadowError) {
    const MeshShade mesh = shadeMesh(meshes, setup, o, d, shadowFn);
    const double meshShadowError =
        mesh.stop.behind ? exactShadowAt(glm::dvec3(mesh.pWorld), shadowError).error : 0.0;
    PixelResult r;
    if (options.mode == ShadowMode::Exact) {
      // The continuous integral with the technique's exact shadow.
      ExactPixel e = castRayExact(setup, exactSetup, o, d, exactShadowAt, mesh.stop);
      r = e.result;
      colourError = e.error;
      if (e.budgetSpent) ++errors.local().budgetPixels;
      c.evaluated += uint64_t(r.samples);
    } else {
      // The discrete march keeping the largest error of its shadow factors: the colour's error
      // is at most that times dc/dS times the opacity.
      double worst = 0;
      auto S = [&](vec3 q, int*) {
        Estimate e = exactShadowAt(glm::dvec3(q), shadowError);
        worst = std::max(worst, e.error);
        return Real(e.value);
      };
      r = castRay(setup, o, d, c, S, mesh.stop);
      colourError = worst * colourPerShadow * double(r.opacity);
    }
    if (r.depth >= 0) {
      // The first sample's exact S with its own estimate (the shadow channel); the discrete
      // march has already placed the sample.
      if (options.mode == ShadowMode::Exact) r.firstWorld = o + r.depth * d;
      Estimate e = exactShadowAt(glm::dvec3(r.firstWorld), shadowError);
      r.shadowFirst = Real(e.value);
      firstShadowError = e.error;
    }
    // The mesh behind the volume: its shadow's error seen through what is left.
    colourError += (1 - double(r.opacity)) * colourPerShadow * meshShadowError;
    // A mesh seen through empty space is the pixel's first contributing sample.
    if (r.depth < 0 && mesh.stop.behind) firstShadowError = meshShadowError;
    finishPixel(mesh, r, c);
    return r;
  };

  // The SIMD march where the plan says it runs (simdMarchPath), else the scalar one.
  const bool simd = plan.simdMarch;
  const std::optional<PlainFeeler> plainFeeler = plainFeelerOf(*shadow);
  const std::optional<PlainDeepMap> plainDeepMap = plainDeepMapOf(*shadow);
  const LaneShadow laneShadow{plainFeeler ? &*plainFeeler : nullptr,
                              plainDeepMap ? &*plainDeepMap : nullptr, unshadowedOf(*shadow)};
  auto t0 = std::chrono::steady_clock::now();
  tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
  stats.threads = arena.max_concurrency();
  withShadowFunction(
      *shadow, setup,
      [&](auto shadowFn) {
        arena.execute([&] {
          tbb::parallel_for(tbb::blocked_range<size_t>(0, tileCount, 1), [&](const auto& range) {
            RayCounters& c = counters.local();
            // Scratch of the SIMD march, one tile's rays.
            std::vector<vec3> to, td;
            std::vector<PixelResult> tr;
            std::vector<RayMarch> tm;
            std::vector<MeshShade> ts;
            for (size_t ti = range.begin(); ti != range.end(); ++ti) {
              int x0 = int(ti % size_t(tilesX)) * tile, y0 = int(ti / size_t(tilesX)) * tile;
              int x1 = std::min(x0 + tile, rd.width), y1 = std::min(y0 + tile, rd.height);
              const int tw = x1 - x0, count = tw * (y1 - y0);
              auto write = [&](int q, const PixelResult& r, double colourError,
                               double firstShadowError) {
                float* px = &img.at(x0 + q % tw, y0 + q / tw, 0);
                px[0] = float(r.rgba.r);
                px[1] = float(r.rgba.g);
                px[2] = float(r.rgba.b);
                px[3] = float(r.rgba.a);
                px[4] = float(r.depth);
                px[5] = float(r.samples);
                px[6] = float(r.opacity);
                px[7] = float(r.shadowFirst);
                px[8] = r.depth >= 0 ? float(lightSpace.lightDistance(r.firstWorld)) : -1.0f;
                px[9] = float(r.layersFirst);
                px[10] = float(r.meshTriangle);
                if (exactShadows) {
                  px[11] = float(colourError);
                  px[12] = float(firstShadowError);
                  ErrorSums& es = errors.local();
                  es.colourMax = std::max(es.colourMax, colourError);
                  es.colourSum += colourError;
                  es.shadowMax = std::max(es.shadowMax, firstShadowError);
                  es.shadowSum += firstShadowError;
                }
              };
              if (simd) {
                // The whole tile through the SIMD lanes (a lane whose ray ends takes the next).
                for (auto* v : {&to, &td}) v->resize(size_t(count));
                tr.resize(size_t(count));
                tm.resize(size_t(count));
                ts.resize(size_t(count));
                for (int q = 0; q < count; ++q)
                  camera.generateRay(x0 + q % tw, y0 + q / tw, to[size_t(q)], td[size_t(q)]);
                drivePixelsSimd(setup, meshes, to.data(), td.data(), count, tr.data(), tm.data(),
                                ts.data(), c, shadowFn, laneShadow);
                for (int q = 0; q < count; ++q) write(q, tr[size_t(q)], 0.0, 0.0);
                size_t done = ++tilesDone;
                if (options.progress) options.progress(done, tileCount);
                continue;
              }
              // The tile's pixels in groups of kRayGroup rays marched side by side.
              for (int first = 0; first < count; first += kRayGroup) {
                vec3 o[kRayGroup], d[kRayGroup];
                PixelResult r[kRayGroup];
                const int group = std::min(kRayGroup, count - first);
                for (int k = 0; k < kRayGroup; ++k) {
                  int q = first + std::min(k, group - 1);  // a short group repeats its last ray
                  camera.generateRay(x0 + q % tw, y0 + q / tw, o[k], d[k]);
                }
                double colourError[kRayGroup] = {}, firstShadowError[kRayGroup] = {};
                // The discrete march through the one per-pixel driver (meshes, march, finish).
                if (!exactShadows && group == kRayGroup) {
                  drivePixels<kRayGroup>(setup, meshes, o, d, r, c, shadowFn);
                } else if (!exactShadows) {
                  // A short group: its rays alone.
                  for (int k = 0; k < group; ++k)
                    r[k] = drivePixel(setup, meshes, o[k], d[k], c, shadowFn);
                } else {
                  for (int k = 0; k < group; ++k)
                    r[k] = exactPixel(o[k], d[k], c, shadowFn, colourError[k], firstShadowError[k]);
                }
                for (int k = 0; k < group; ++k)
                  write(first + k, r[k], colourError[k], firstShadowError[k]);
              }
              size_t done = ++tilesDone;
              if (options.progress) options.progress(done, tileCount);
            }
          });
        });
      },
      shadowError);
  stats.renderMs = msSince(t0);
  stats.feelerSkippedInFrame = shadow->feelerSkippedTotal() - feelerSkippedBefore;
  stats.rays = uint64_t(rd.width) * uint64_t(rd.height);
  RayCounters total;
  counters.combine_each([&](const RayCounters& c) {
    total.evaluated += c.evaluated;
    total.skipped += c.skipped;
    total.shaded += c.shaded;
    total.meshHits += c.meshHits;
  });
  stats.meshHits = total.meshHits;
  stats.samplesEvaluated = total.evaluated;
  stats.samplesSkipped = total.skipped;
  stats.samplesShaded = total.shaded;
  // Sums over pixels in any order: the mean may differ in its last bits between thread
  // counts; the images never do.
  ErrorSums e;
  errors.combine_each([&](const ErrorSums& x) {
    e.colourMax = std::max(e.colourMax, x.colourMax);
    e.colourSum += x.colourSum;
    e.shadowMax = std::max(e.shadowMax, x.shadowMax);
    e.shadowSum += x.shadowSum;
    e.budgetPixels += x.budgetPixels;
  });
  stats.exactErrorMax = e.colourMax;
  stats.exactErrorMean = stats.rays ? e.colourSum / double(stats.rays) : 0.0;
  stats.exactBudgetPixels = e.budgetPixels;
  (exactForm == ExactForm::Opaque ? stats.exactOpaquePaths : stats.exactTransmittancePaths) =
      exactPaths.load();
  stats.shadowErrorMax = e.shadowMax;
  stats.shadowErrorMean = stats.rays ? e.shadowSum / double(stats.rays) : 0.0;
  recordMeasurements(plan, p, stats);
  stats.plan = std::move(plan);
  requireFinite(img, "the CPU reference");
}

void requireFinite(const Image& image, const std::string& who) {
  size_t bad = 0, first = 0;
  for (size_t k = 0; k < image.pixels.size(); ++k)
    if (!std::isfinite(image.pixels[k]) && bad++ == 0) first = k;
  if (bad == 0) return;
  const size_t channels = image.channels.size(), pixel = first / channels;
  throw NonFiniteError(who + " produced " + std::to_string(bad) +
                       " non-finite values; the first is channel " +
                       image.channels[first % channels] + " of pixel (" +
                       std::to_string(pixel % size_t(image.width)) + ", " +
                       std::to_string(pixel / size_t(image.width)) + "); nothing was written");
}

}  // namespace vs
