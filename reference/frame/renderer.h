// @brief The CPU reference renderer: renders frames of a prepared scene over tiles with TBB.
// Every pixel is a pure function of the prepared scene, so the output is bitwise identical for
// any thread count.
#pragma once

#include <functional>
#include <string>

#include "base/image.h"
#include "frame/frame_channels.h"
#include "frame/prepared_scene.h"
#include "frame/render_plan.h"

namespace vs {

struct RenderStats {
  double renderMs = 0;
  int threads = 0;
  uint64_t rays = 0;
  uint64_t samplesEvaluated = 0;  // samples fetched and classified
  uint64_t samplesSkipped = 0;    // sample positions in empty blocks, never fetched
  uint64_t samplesShaded = 0;     // samples with non-zero alpha
  uint64_t meshHits = 0;          // primary rays that ended at a mesh
  bool shadowBuilt = false;       // the technique's data was built (not reused) for this frame
  double shadowBuildMs = 0;       // time building it (0 when reused)
  std::string shadowBuiltWhat;    // "shadow map", "deep shadow map + shadow volume", ...
  // Feeler sample positions jumped in empty blocks: building the data, and in the frame's march.
  uint64_t feelerSkippedInBuild = 0, feelerSkippedInFrame = 0;
  uint64_t texelsWithoutSamples = 0;  // map texels answered without a sample (threshold jumps)
  // Shadow volume cells: in all, computed, and readable by a sample of non-zero alpha.
  uint64_t shadowCellsAll = 0, shadowCellsBuilt = 0, shadowCellsReadable = 0;
  uint64_t sweepSegmentsWithoutSamples = 0;  // the light sweep's segments answered without a fetch
  // Exact modes: the a-posteriori error estimates over the pixels (max and mean).
  double exactErrorMax = 0, exactErrorMean = 0, shadowErrorMax = 0, shadowErrorMean = 0;
  // Exact mode, 0/1 shadows: pixels whose refinement budget ran out before their bound met the
  // requested error (their estimate says how far it is).
  uint64_t exactBudgetPixels = 0;
  // Exact modes: the exact light paths integrated (the technique's exact form: transmittance for
  // the semi-transparent ones, the field's crossings of tau for the opaque ones); 0 of both when
  // the plan leaves the shadow out, and only the technique's own kind otherwise.
  uint64_t exactTransmittancePaths = 0, exactOpaquePaths = 0;
  // The plan the frame executed, with its measured times and counters.
  RenderPlan plan;
  // Fetched samples per second (what the CPU actually evaluated).
  double samplesPerSecond() const {
    return renderMs > 0 ? double(samplesEvaluated) / (renderMs * 1e-3) : 0.0;
  }
  // Ray sample positions per second: the samples of the discrete algorithm (t0 + i * dt up to
  // termination), whether fetched or resolved by empty-space skipping without a fetch. This is
  // the rate a raycaster without skipping would need to match.
  double positionsPerSecond() const {
    return renderMs > 0 ? double(samplesEvaluated + samplesSkipped) / (renderMs * 1e-3) : 0.0;
  }
};

struct RenderOptions {
  int threads = 0;              // 0: all hardware threads
  double azimuthOffsetDeg = 0;  // turns the camera's orbit (frame animations)
  ShadowMode mode = ShadowMode::Discrete;
  ShadowCache* cache = nullptr;   // null: shadow data is built for this frame alone
  bool recomputeShadows = false;  // rebuild cached data even when its key is unchanged
  // Called after each slice of a shadow-volume build with (slices done, slices in all).
  ProgressFn shadowProgress;
  // Called after each tile with (tiles done, tiles in all), from worker threads.
  std::function<void(size_t, size_t)> progress;
};

// Renders channels R, G, B, A (premultiplied over the background), depth, samples, opacity,
// and at the first sample with non-zero opacity: shadow (S), light_distance, layers; and
// mesh_triangle, the mesh triangle the ray ended at (-1: none).
Image renderFrame(const PreparedScene& prepared, const RenderOptions& options, RenderStats& stats);
// The same into `image`, reusing its storage when the size matches (frame loops, benchmarks):
// every pixel is overwritten.
void renderFrameInto(const PreparedScene& prepared, const RenderOptions& options, Image& image,
                     RenderStats& stats);

}  // namespace vs
