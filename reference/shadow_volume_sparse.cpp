#include "shadow_volume_sparse.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace vs {
namespace {

// Where the shadow volume's resolution differs from the volume's, a sample's cell coordinate
// texCoord * res - 0.5 carries a float error of a few ulp: under 1/64 cell for res < 2^14.
// Equal resolutions compute the same float as the volume's coordinate, with no error.
constexpr double kMapSlackCells = 1.0 / 64.0;

// The float rounding of a step's per-axis length in texels, relative (a few ulp of it).
constexpr double kStepRoundingSlack = 1e-6;

struct Range {
  int lo = 0, hi = -1;  // inclusive
};

// A box of texels: lo .. lo + dims - 1.
struct VoxelRegion {
  ivec3 lo{0}, dims{0};
};

// Continuous coordinate u (centres at integers) at resolution `from` to resolution `to`.
double remap(double u, int from, int to) { return (u + 0.5) * double(to) / double(from) - 0.5; }

// Volume trilinear cells (cell i between texels i and i + 1, n of them) whose positions fetch
// shadow cell c along one axis: positions u with c - reach <= u < c + 1 at resolution r.
Range readerCells(int c, int r, int d, int n, int reach) {
  const double eps = r == d ? 0.0 : kMapSlackCells;
  Range v;
  v.lo = std::clamp(int(std::floor(remap(double(c - reach), r, d) - eps)), 0, n - 1);
  v.hi = std::clamp(int(std::ceil(remap(double(c + 1), r, d) + eps)) - 1, 0, n - 1);
  return v;
}

size_t at(ivec3 n, int x, int y, int z) {
  return size_t(x) + size_t(n.x) * (size_t(y) + size_t(n.y) * size_t(z));
}

// In place along `axis`: each line's element c becomes the min (lo) and max (hi) of the line's
// elements c - w .. c + 1 + w (clamped to the line): over three axes, the value range of the
// texels of trilinear cell c widened by w.
void windowRangeAxis(std::vector<float>& lo, std::vector<float>& hi, ivec3 d, int axis, int w) {
  const ivec3 other = axis == 0 ? ivec3(1, 2, 0) : axis == 1 ? ivec3(0, 2, 1) : ivec3(0, 1, 2);
  const int len = d[axis], lines1 = d[other.x], lines2 = d[other.y];
  tbb::parallel_for(0, lines2, [&](int b) {
    std::vector<float> lineLo(static_cast<size_t>(len)), lineHi(static_cast<size_t>(len));
    for (int a = 0; a < lines1; ++a) {
      ivec3 p(0);
      p[other.x] = a;
      p[other.y] = b;
      for (int k = 0; k < len; ++k) {
        p[axis] = k;
        lineLo[size_t(k)] = lo[at(d, p.x, p.y, p.z)];
        lineHi[size_t(k)] = hi[at(d, p.x, p.y, p.z)];
      }
      for (int c = 0; c < len; ++c) {
        float l = lineLo[size_t(c)], h = lineHi[size_t(c)];
        for (int k = std::max(c - w, 0); k <= std::min(c + 1 + w, len - 1); ++k) {
          l = std::min(l, lineLo[size_t(k)]);
          h = std::max(h, lineHi[size_t(k)]);
        }
        p[axis] = c;
        lo[at(d, p.x, p.y, p.z)] = l;
        hi[at(d, p.x, p.y, p.z)] = h;
      }
    }
  });
}

// 1 for each trilinear volume cell (n = dims - 1 per axis, at least 1) where a sample asking
// for S can lie.
// The texels whose ranges decide the mask: the stored window grown by the widening `w` and one
// more (clamped to the grid). Every texel beyond it reads as the window's clamped edge
// (Volume::at), so a cell farther out has the footprint of the region's outermost cell on that
// side, and a footprint cut at the region's face loses only copies of the face's texels.
VoxelRegion rangeRegion(const Volume& v, int w) {
  const ivec3 lo = glm::max(v.windowLo - w - 1, ivec3(0));
  const ivec3 hi = glm::min(v.windowLo + v.windowDims + w, v.dims - 1);
  return {lo, hi - lo + 1};
}

// The region's voxels, x fastest.
std::vector<float> regionVoxels(const Volume& v, const VoxelRegion& r) {
  std::vector<float> out(size_t(r.dims.x) * r.dims.y * r.dims.z);
  tbb::parallel_for(0, r.dims.z, [&](int z) {
    for (int y = 0; y < r.dims.y; ++y)
      for (int x = 0; x < r.dims.x; ++x)
        out[at(r.dims, x, y, z)] = v.at(r.lo.x + x, r.lo.y + y, r.lo.z + z);
  });
  return out;
}

std::vector<uint8_t> cellsThatCanShow(const Volume& v, const TransferTable& t, int w) {
  const VoxelRegion r = rangeRegion(v, w);
  std::vector<float> lo = regionVoxels(v, r), hi = lo;
  for (int a = 0; a < 3; ++a) windowRangeAxis(lo, hi, r.dims, a, w);
  const ivec3 n = glm::max(v.dims - 1, ivec3(1));
  // The region's cells are lo .. lo + dims - 2 (at least one): a cell outside takes the nearest.
  const ivec3 cellLo = r.lo, cellHi = glm::max(r.lo + r.dims - 2, r.lo);
  std::vector<uint8_t> regionShow(size_t(r.dims.x) * r.dims.y * r.dims.z);
  tbb::parallel_for(0, r.dims.z, [&](int z) {
    for (int y = 0; y < r.dims.y; ++y)
      for (int x = 0; x < r.dims.x; ++x) {
        const size_t k = at(r.dims, x, y, z);
        regionShow[k] = t.maxAlphaOver(lo[k], hi[k]) > 0.0f ? 1 : 0;
      }
  });
  std::vector<uint8_t> show(size_t(n.x) * n.y * n.z);
  tbb::parallel_for(0, n.z, [&](int z) {
    for (int y = 0; y < n.y; ++y)
      for (int x = 0; x < n.x; ++x) {
        const ivec3 c = glm::clamp(ivec3(x, y, z), cellLo, cellHi) - r.lo;
        show[at(n, x, y, z)] = regionShow[at(r.dims, c.x, c.y, c.z)];
      }
  });
  return show;
}

// One separable pass: out[.., c, ..] = OR of in[.., i, ..] over i in ranges[c] along `axis`.
std::vector<uint8_t> dilateAxis(const std::vector<uint8_t>& in, ivec3 nIn, int axis,
                                const std::vector<Range>& ranges, ivec3& nOut) {
  nOut = nIn;
  nOut[axis] = int(ranges.size());
  std::vector<uint8_t> out(size_t(nOut.x) * nOut.y * nOut.z, 0);
  tbb::parallel_for(0, nOut.z, [&](int z) {
    for (int y = 0; y < nOut.y; ++y)
      for (int x = 0; x < nOut.x; ++x) {
        ivec3 o(x, y, z), i = o;
        const Range& r = ranges[size_t(o[axis])];
        uint8_t any = 0;
        for (i[axis] = r.lo; i[axis] <= r.hi && !any; ++i[axis]) any = in[at(nIn, i.x, i.y, i.z)];
        out[at(nOut, x, y, z)] = any;
      }
  });
  return out;
}

}  // namespace

int segmentReachTexels(double stepVoxels) {
  return int(std::floor(stepVoxels * (1.0 + kStepRoundingSlack))) + 1;
}

std::vector<uint8_t> cellsAlphaSamplesRead(const Volume& v, const TransferTable& t, ivec3 res,
                                           int segmentTexels, int lookupReach) {
  std::vector<uint8_t> show = cellsThatCanShow(v, t, segmentTexels);
  ivec3 cur = glm::max(v.dims - 1, ivec3(1));
  for (int a = 0; a < 3; ++a) {
    std::vector<Range> ranges;
    for (int c = 0; c < res[a]; ++c)
      ranges.push_back(readerCells(c, res[a], v.dims[a], cur[a], lookupReach));
    ivec3 next;
    show = dilateAxis(show, cur, a, ranges, next);
    cur = next;
  }
  return show;
}

size_t countCells(const std::vector<uint8_t>& mask) {
  return size_t(std::count(mask.begin(), mask.end(), uint8_t(1)));
}

}  // namespace vs
