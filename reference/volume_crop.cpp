// Cropping to the content box (see volume_crop.h).
#include "volume_crop.h"

#include <fmt/format.h>

#include <algorithm>

namespace vs {

const char* const kTransferCropLeftOut =
    "voxels the transfer function maps to alpha 0 are kept: the opaque feelers and the maps test "
    "their intensity against technique.tau, pre-integrated segments and gradients read them, so "
    "a window without them is not bitwise the whole volume";

namespace {

constexpr uint64_t kFloatBytes = 4;

std::string dimsText(ivec3 d) { return fmt::format("{}x{}x{}", d.x, d.y, d.z); }

VoxelBox storedBox(const RawGrid& grid) { return {grid.windowLo, grid.storedDims()}; }

}  // namespace

VoxelBox contentBox(const RawGrid& grid, glm::dvec2 window) {
  const IntensityWindow windowed(window);
  const float background = windowed(grid.outside);
  const ivec3 d = grid.storedDims();
  ivec3 lo(INT32_MAX), hi(INT32_MIN);
  size_t i = 0;
  for (int z = 0; z < d.z; ++z)
    for (int y = 0; y < d.y; ++y)
      for (int x = 0; x < d.x; ++x, ++i) {
        if (windowed(grid.values[i]) == background) continue;
        lo = glm::min(lo, ivec3(x, y, z));
        hi = glm::max(hi, ivec3(x, y, z));
      }
  if (lo.x > hi.x) return {};
  return {grid.windowLo + lo, hi - lo + 1};
}

VoxelBox growBox(const VoxelBox& box, int margin, const VoxelBox& bounds) {
  if (box.empty()) return {bounds.lo, ivec3(1)};
  const ivec3 lo = glm::max(box.lo - margin, bounds.lo);
  const ivec3 hi = glm::min(box.lo + box.dims - 1 + margin, bounds.lo + bounds.dims - 1);
  return {lo, hi - lo + 1};
}

Volume applyWindowTo(const RawGrid& grid, glm::dvec2 window, const VoxelBox& box) {
  checkWindow(window);
  const IntensityWindow windowed(window);
  Volume vol;
  vol.dims = grid.dims;
  vol.spacing = grid.spacing;
  vol.windowLo = box.lo;
  vol.windowDims = box.dims;
  vol.intensity.resize(box.voxels());
  const ivec3 sd = grid.storedDims(), o = box.lo - grid.windowLo;
  size_t i = 0;
  for (int z = 0; z < box.dims.z; ++z)
    for (int y = 0; y < box.dims.y; ++y) {
      const size_t row =
          size_t(o.x) + size_t(sd.x) * (size_t(o.y + y) + size_t(sd.y) * size_t(o.z + z));
      for (int x = 0; x < box.dims.x; ++x, ++i)
        vol.intensity[i] = windowed(grid.values[row + size_t(x)]);
    }
  return vol;
}

Volume cropToContent(const RawGrid& grid, glm::dvec2 window, VolumeCrop& crop, int margin) {
  checkWindow(window);
  const VoxelBox content = contentBox(grid, window);
  crop.fullDims = grid.dims;
  crop.window = growBox(content, margin, storedBox(grid));
  crop.fullBytes = VoxelBox{ivec3(0), grid.dims}.voxels() * kFloatBytes;
  crop.storedBytes = crop.window.voxels() * kFloatBytes;
  crop.applied = crop.window.dims != grid.dims;
  crop.reason = !crop.applied
                    ? "the content reaches every face of the box: nothing to crop"
                    : fmt::format(
                          "only the content box grown by {} voxel is stored ({} of {}): every "
                          "voxel outside it holds the value outside the data",
                          margin, dimsText(crop.window.dims), dimsText(grid.dims));
  return applyWindowTo(grid, window, crop.window);
}

std::vector<float> uncroppedIntensity(const Volume& v) {
  std::vector<float> out(v.voxelCount());
  size_t i = 0;
  for (int z = 0; z < v.dims.z; ++z)
    for (int y = 0; y < v.dims.y; ++y)
      for (int x = 0; x < v.dims.x; ++x, ++i) out[i] = v.at(x, y, z);
  return out;
}

}  // namespace vs
