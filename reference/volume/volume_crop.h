// @brief Cropping a volume to its content: the renderer stores only the box of voxels whose
// intensity differs from the value outside the data (a raw file's 0, a VDB's background), grown
// by one voxel, as a window of the whole grid (an integer voxel offset). The world box, the
// camera, the light space and every texel coordinate stay those of the whole grid; a fetch
// clamps its texel index into the window (common.h, VolumeTexture), and the border voxel it
// lands on holds the value outside, which is what the whole grid holds there: every fetch, and
// so every sample, gradient and empty-space decision, is bitwise that of the uncropped volume.
// A second crop (cropToSeen) keeps only the cells the transfer function and tau can see.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "volume/transfer_function.h"
#include "volume/volume.h"

namespace vs {

// The border that makes a clamped fetch exact: one layer of the outside value on each face of
// the content box that lies inside the grid (a fetch beyond the window lands on it).
constexpr int kCropMarginVoxels = 1;

// A box of voxels of a grid: lo .. lo + dims - 1.
struct VoxelBox {
  ivec3 lo{0};
  ivec3 dims{0};
  bool empty() const { return dims.x <= 0 || dims.y <= 0 || dims.z <= 0; }
  uint64_t voxels() const {
    return empty() ? 0 : uint64_t(dims.x) * uint64_t(dims.y) * uint64_t(dims.z);
  }
};

// The smallest box of `grid`'s stored voxels whose intensity under `window` differs from that
// of `grid.outside` (whole-grid indices); empty when none does.
VoxelBox contentBox(const RawGrid& grid, glm::dvec2 window);

// `box` grown by `margin` voxels on every side and clipped to `bounds`; an empty box becomes
// the one voxel at bounds.lo (its value is then the outside value, as is every voxel's).
VoxelBox growBox(const VoxelBox& box, int margin, const VoxelBox& bounds);

// applyWindow over the voxels of `box` alone (inside the grid's stored window): the volume
// stores that window of the whole grid.
Volume applyWindowTo(const RawGrid& grid, glm::dvec2 window, const VoxelBox& box);

// What the transfer crop keeps: the cells (2x2x2 texels, clamped at the box) whose values some
// consumer of the volume responds to. A sample interpolates one cell's texels, so its value lies
// in that cell's range up to rounding; a cell is seen when the transfer table can give alpha > 0
// on its range (TransferTable::maxAlphaOver, which carries the rounding slack) or, when the
// technique tests intensity against `tau` (the opaque feelers, the maps' first hits), when its
// range reaches tau (sampleUpperBound).
struct SeenRule {
  const TransferTable* table = nullptr;
  std::optional<double> tau;
  bool seen(float lo, float hi) const;
};

// What prepareScene did to the volume, for the plan's volume_crop stage.
struct VolumeCrop {
  bool applied = false;  // the volume stores less than the whole grid
  std::string reason;    // why it was cropped, or why not
  ivec3 fullDims{0};
  VoxelBox window;           // the stored window
  uint64_t fullBytes = 0;    // the dense volume uncropped
  uint64_t storedBytes = 0;  // as stored
  // The transfer crop (cropToSeen): whether it ran, why or why not, the content window it
  // started from, and what a scene rendered on this volume must keep for it to hold.
  bool transferApplied = false;
  std::string transferReason;
  VoxelBox contentWindow;
  uint64_t contentBytes = 0;
  bool transferAssumesPostClassified = false;
  std::optional<double> transferTau;     // the tau it kept; none: it kept no cell for tau
  std::vector<glm::vec4> transferTable;  // the table whose alpha it kept
};

// The cropped volume (`margin` voxels beyond the content; anything but kCropMarginVoxels is for
// the tests that show a smaller crop changes pixels), and what was done in `crop`.
Volume cropToContent(const RawGrid& grid, glm::dvec2 window, VolumeCrop& crop,
                     int margin = kCropMarginVoxels);

// The bounding box of the texels of every cell of `v` that `rule` sees (whole-grid indices); empty
// when no cell is seen. Only cells that meet `v`'s stored window are visited: every other cell
// holds the value outside the data alone, which the caller checks once.
VoxelBox seenBox(const Volume& v, const SeenRule& rule);

// The volume cropped further to the cells `rule` sees, grown by `margin`, inside its stored
// window. Exact for every path that reads a sample's intensity only through `rule`'s tests (the
// transfer alpha and tau) and a shaded sample's 4x4x4 gradient footprint: a seen cell's sample
// reads texels of the seen box, its footprint reaches one texel further, which the margin keeps;
// a fetch clamped into the window reads the border layer, texels of cells that are not seen, so
// its value has alpha 0 and lies below tau, as the unclamped value of the unseen cell it stands
// for. Pre-integrated segments read the intensities at both ends of a segment whatever their
// alpha, so the caller leaves it out for them. Updates `crop`.
// `outside` is the (windowed) value outside the data, which every cell beyond the content's
// window holds.
Volume cropToSeen(const Volume& content, float outside, const SeenRule& rule, VolumeCrop& crop,
                  int margin = kCropMarginVoxels);

// Whether a scene may be rendered on a volume cropped for another: the same table, post-classified
// if the crop assumed it, and a tau at least the crop's (a larger tau sees fewer cells). Empty
// when it may; else what differs.
std::string transferCropMismatch(const VolumeCrop& crop, const std::vector<glm::vec4>& table,
                                 bool preintegrated, std::optional<double> tau);

// Every voxel of the whole grid, x fastest (the GPU's texture, whose fetch takes no window).
std::vector<float> uncroppedIntensity(const Volume& volume);

}  // namespace vs
