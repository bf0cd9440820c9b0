// @brief The CPU reference renderer: prepares a scene (volume, window, transfer table,
// empty-space grid) and renders frames over tiles with TBB. Every pixel is a pure function of
// the prepared scene, so the output is bitwise identical for any thread count.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "empty_space.h"
#include "mesh_scene.h"
#include "preintegrated_table.h"
#include "raycaster.h"
#include "render_plan.h"
#include "scene.h"
#include "shadow_technique.h"
#include "transfer_function.h"
#include "volume.h"
#include "volume_crop.h"

namespace vs {

struct PreparedScene {
  Scene scene;
  Volume volume;
  VolumeCrop crop;          // what was cropped (reference/volume_crop.h)
  glm::dvec2 window{0, 1};  // the window applied (resolved default if the scene gave none)
  TransferTable table;
  PreintegratedTable preint;  // empty unless transfer_function.preintegrated
  EmptySpaceGrid skip;        // empty when render.empty_space_skipping is off
  // The meshes' Embree scene; null (and no Embree device) when the scene lists no meshes.
  std::shared_ptr<const MeshScene> meshes;
  double loadMs = 0;       // reading or generating the volume
  double buildMs = 0;      // window, transfer table, empty-space grid
  double meshBuildMs = 0;  // reading the meshes and building their BVH
};

// How far prepareScene crops (render.leave_out true): to the cells the scene's transfer
// function and tau can see (reference/volume_crop.h, cropToSeen), or only to the content, for a
// prepared volume that callers render with other techniques, tau or classification (the sweep
// and the contact sheet swap the scene of one prepared volume).
enum class CropTo { Seen, Content };

// Loads the volume (file or built-in), applies spacing and window, crops it when
// render.leave_out is true (a VDB to its content before it is densified), builds the tables.
PreparedScene prepareScene(const Scene& scene, CropTo cropTo = CropTo::Seen);
// The same with the volume's data given (tests, callers that generate data in memory).
PreparedScene prepareScene(const Scene& scene, RawGrid grid, CropTo cropTo = CropTo::Seen);
// The intensity threshold the scene's technique tests (`technique.tau`), if it tests one.
std::optional<double> tauTestedBy(const Scene& scene);

// A float image with named channels, interleaved, row 0 at the top.
struct Image {
  int width = 0, height = 0;
  std::vector<std::string> channels;
  std::vector<float> pixels;
  float& at(int x, int y, int c) {
    return pixels[(size_t(y) * size_t(width) + size_t(x)) * channels.size() + size_t(c)];
  }
  float at(int x, int y, int c) const {
    return pixels[(size_t(y) * size_t(width) + size_t(x)) * channels.size() + size_t(c)];
  }
  int channelIndex(const std::string& name) const;  // -1 if absent
};

// The channels of a rendered frame, in order (the CPU and the GPU path write the same).
const std::vector<std::string>& frameChannels();
// The exact modes' channels: frameChannels() and then `exact_error` (the estimated absolute
// error of each colour channel and of A) and `shadow_error` (that of the shadow channel).
const std::vector<std::string>& exactChannels();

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

// Holds one technique's precomputed shadow data between frames, with the key it was built for:
// a frame reuses it unless the key changed (light, transfer function, threshold, volume,
// technique parameters, mode) or a rebuild is forced (the paper's RC column).
class ShadowCache {
 public:
  std::shared_ptr<const ShadowState> get(const PreparedScene& prepared, const RaycastSetup& setup,
                                         const RenderPlan& plan, bool forceRebuild, bool& built,
                                         const ProgressFn& progress = {});
  // The data of the last get() (null before one): what that frame rendered with.
  std::shared_ptr<const ShadowState> state() const { return state_; }

 private:
  std::string key_;
  std::shared_ptr<const ShadowState> state_;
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

// The uniform values of one frame.
RaycastSetup makeRaycastSetup(const PreparedScene& prepared);

// Renders channels R, G, B, A (premultiplied over the background), depth, samples, opacity,
// and at the first sample with non-zero opacity: shadow (S), light_distance, layers; and
// mesh_triangle, the mesh triangle the ray ended at (-1: none).
Image renderFrame(const PreparedScene& prepared, const RenderOptions& options, RenderStats& stats);
// The same into `image`, reusing its storage when the size matches (frame loops, benchmarks):
// every pixel is overwritten.
void renderFrameInto(const PreparedScene& prepared, const RenderOptions& options, Image& image,
                     RenderStats& stats);

// Throws NonFiniteError naming `who`, the number of non-finite values and the first one's pixel
// and channel, when any value of `image` is NaN or infinite: no NaN is ever written silently.
void requireFinite(const Image& image, const std::string& who);

}  // namespace vs
