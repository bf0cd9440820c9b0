// @brief Cropping a volume to its content: the renderer stores only the box of voxels whose
// intensity differs from the value outside the data (a raw file's 0, a VDB's background), grown
// by one voxel, as a window of the whole grid (an integer voxel offset). The world box, the
// camera, the light space and every texel coordinate stay those of the whole grid; a fetch
// clamps its texel index into the window (common.h, VolumeTexture), and the border voxel it
// lands on holds the value outside, which is what the whole grid holds there: every fetch, and
// so every sample, gradient and empty-space decision, is bitwise that of the uncropped volume.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "volume.h"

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

// What prepareScene did to the volume, for the plan's volume_crop stage.
struct VolumeCrop {
  bool applied = false;  // the volume stores less than the whole grid
  std::string reason;    // why it was cropped, or why not
  ivec3 fullDims{0};
  VoxelBox window;           // the stored window
  uint64_t fullBytes = 0;    // the dense volume uncropped
  uint64_t storedBytes = 0;  // as stored
};

// The cropped volume (`margin` voxels beyond the content; anything but kCropMarginVoxels is for
// the tests that show a smaller crop changes pixels), and what was done in `crop`.
Volume cropToContent(const RawGrid& grid, glm::dvec2 window, VolumeCrop& crop,
                     int margin = kCropMarginVoxels);

// Every voxel of the whole grid, x fastest (the GPU's texture, whose fetch takes no window).
std::vector<float> uncroppedIntensity(const Volume& volume);

// Why the crop does not also drop voxels that the transfer function maps to alpha 0 (the
// plan reports it): their values are read by more than the alpha.
extern const char* const kTransferCropLeftOut;

}  // namespace vs
