// Cropping to the content box (see volume_crop.h).
#include "volume/volume_crop.h"

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>

namespace vs {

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
  crop.contentWindow = crop.window;
  crop.contentBytes = crop.storedBytes;
  crop.reason = !crop.applied
                    ? "the content reaches every face of the box: nothing to crop"
                    : fmt::format(
                          "only the content box grown by {} voxel is stored ({} of {}): every "
                          "voxel outside it holds the value outside the data",
                          margin, dimsText(crop.window.dims), dimsText(grid.dims));
  return applyWindowTo(grid, window, crop.window);
}

bool SeenRule::seen(float lo, float hi) const {
  if (table->maxAlphaOver(lo, hi) > 0.0f) return true;
  return tau && sampleUpperBound(lo, hi) >= *tau;
}

namespace {

// Corner indices of the cells along one axis that meet [lo, hi]: bases lo - 1 .. hi, each
// corner clamped into the box (clamp-to-edge makes the cells at a face 1 or 2 texels wide).
struct CellSpan {
  int first, last;
};
CellSpan cellSpan(int lo, int hi) { return {lo - 1, hi}; }

// The box of clamped corners of the seen cells with base z in [z0, z1).
VoxelBox seenBoxOfSlab(const Volume& v, const SeenRule& rule, int z0, int z1) {
  const ivec3 lo = v.windowLo, hi = v.windowLo + v.windowDims - 1, last = v.dims - 1;
  const CellSpan sx = cellSpan(lo.x, hi.x), sy = cellSpan(lo.y, hi.y);
  ivec3 boxLo(INT32_MAX), boxHi(INT32_MIN);
  for (int z = z0; z < z1; ++z)
    for (int y = sy.first; y <= sy.last; ++y)
      for (int x = sx.first; x <= sx.last; ++x) {
        const ivec3 c0 = glm::clamp(ivec3(x, y, z), ivec3(0), last);
        const ivec3 c1 = glm::clamp(ivec3(x, y, z) + 1, ivec3(0), last);
        float vmin = v.at(c0.x, c0.y, c0.z), vmax = vmin;
        for (int k = 0; k < 8; ++k) {
          const float s = v.at(k & 1 ? c1.x : c0.x, k & 2 ? c1.y : c0.y, k & 4 ? c1.z : c0.z);
          vmin = std::min(vmin, s);
          vmax = std::max(vmax, s);
        }
        if (!rule.seen(vmin, vmax)) continue;
        boxLo = glm::min(boxLo, c0);
        boxHi = glm::max(boxHi, c1);
      }
  if (boxLo.x > boxHi.x) return {};
  return {boxLo, boxHi - boxLo + 1};
}

VoxelBox unite(const VoxelBox& a, const VoxelBox& b) {
  if (a.empty()) return b;
  if (b.empty()) return a;
  const ivec3 lo = glm::min(a.lo, b.lo);
  const ivec3 hi = glm::max(a.lo + a.dims, b.lo + b.dims);
  return {lo, hi - lo};
}

}  // namespace

VoxelBox seenBox(const Volume& v, const SeenRule& rule) {
  const CellSpan sz = cellSpan(v.windowLo.z, v.windowLo.z + v.windowDims.z - 1);
  // A union of boxes does not depend on the order it is taken in: the same box for every split.
  return tbb::parallel_reduce(
      tbb::blocked_range<int>(sz.first, sz.last + 1), VoxelBox{},
      [&](const tbb::blocked_range<int>& r, VoxelBox box) {
        return unite(box, seenBoxOfSlab(v, rule, r.begin(), r.end()));
      },
      unite);
}

namespace {

// The window `box` of `v` (inside its stored window) as a volume of its own.
Volume windowOf(const Volume& v, const VoxelBox& box) {
  Volume out;
  out.dims = v.dims;
  out.spacing = v.spacing;
  out.windowLo = box.lo;
  out.windowDims = box.dims;
  out.intensity.resize(box.voxels());
  size_t i = 0;
  for (int z = 0; z < box.dims.z; ++z)
    for (int y = 0; y < box.dims.y; ++y)
      for (int x = 0; x < box.dims.x; ++x, ++i)
        out.intensity[i] = v.at(box.lo.x + x, box.lo.y + y, box.lo.z + z);
  return out;
}

}  // namespace

Volume cropToSeen(const Volume& content, float outside, const SeenRule& rule, VolumeCrop& crop,
                  int margin) {
  crop.transferTable = rule.table->entries;
  crop.transferTau = rule.tau;
  crop.transferAssumesPostClassified = true;
  // Every cell beyond the stored window holds the value outside the data; if the rule sees it,
  // the content window is all there is to crop.
  if (content.cropped() && rule.seen(outside, outside)) {
    crop.transferReason = "the value outside the data is visible (alpha > 0 or above tau)";
    return content;
  }
  const VoxelBox seen = seenBox(content, rule);
  // No cell seen: one texel, whose value no cell around it shows either.
  const VoxelBox window = seen.empty() ? VoxelBox{content.windowLo, ivec3(1)}
                                       : growBox(seen, margin, crop.contentWindow);
  if (window.dims == content.windowDims) {
    crop.transferReason = "every cell of the content box can be seen: nothing more to crop";
    return content;
  }
  crop.transferApplied = true;
  crop.applied = true;
  crop.window = window;
  crop.storedBytes = window.voxels() * kFloatBytes;
  crop.transferReason = fmt::format(
      "only the cells the transfer function{} can see, grown by {} voxel, are stored ({} of the "
      "content's {}): every sample elsewhere has alpha 0{}",
      rule.tau ? " and tau" : "", margin, dimsText(window.dims), dimsText(content.windowDims),
      rule.tau ? " and lies below tau" : "");
  crop.reason = fmt::format("cropped to {} of {}: the content box, then the cells seen",
                            dimsText(window.dims), dimsText(crop.fullDims));
  return windowOf(content, window);
}

std::string transferCropMismatch(const VolumeCrop& crop, const std::vector<glm::vec4>& table,
                                 bool preintegrated, std::optional<double> tau) {
  if (!crop.transferApplied) return "";
  if (table != crop.transferTable) return "another transfer table";
  if (preintegrated && crop.transferAssumesPostClassified) return "pre-integrated classification";
  if (tau && (!crop.transferTau || *tau < *crop.transferTau))
    return fmt::format("technique.tau {} (the crop kept cells for {})", *tau,
                       crop.transferTau ? fmt::format("{}", *crop.transferTau) : "none");
  return "";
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
