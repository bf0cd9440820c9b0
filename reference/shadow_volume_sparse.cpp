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

struct Range {
  int lo = 0, hi = -1;  // inclusive
};

// Continuous coordinate u (centres at integers) at resolution `from` to resolution `to`.
double remap(double u, int from, int to) { return (u + 0.5) * double(to) / double(from) - 0.5; }

// Shadow cells fetched by samples of block k along one axis (dims d, res r).
Range blockCells(int k, int blocks, int blockSize, int d, int r, int reach) {
  const double eps = r == d ? 0.0 : kMapSlackCells;
  Range c;
  // The grid clamps positions outside it into its edge blocks: their cells run to the edges.
  c.lo = k == 0 ? 0 : int(std::floor(remap(double(k * blockSize), d, r) - eps));
  // Samples lie below (k + 1) B: the last base cell is ceil(u) - 1, the reach fetches past it.
  c.hi = k == blocks - 1
             ? r - 1
             : int(std::ceil(remap(double((k + 1) * blockSize), d, r) + eps)) - 1 + reach;
  c.lo = std::clamp(c.lo, 0, r - 1);
  c.hi = std::clamp(c.hi, 0, r - 1);
  return c;
}

// Volume trilinear cells (cell i between texels i and i + 1, n of them) whose positions fetch
// shadow cell c along one axis: positions u with c - 1 <= u < c + 1 at resolution r.
Range readerCells(int c, int r, int d, int n) {
  const double eps = r == d ? 0.0 : kMapSlackCells;
  Range v;
  v.lo = std::clamp(int(std::floor(remap(double(c - 1), r, d) - eps)), 0, n - 1);
  v.hi = std::clamp(int(std::ceil(remap(double(c + 1), r, d) + eps)) - 1, 0, n - 1);
  return v;
}

size_t at(ivec3 n, int x, int y, int z) {
  return size_t(x) + size_t(n.x) * (size_t(y) + size_t(n.y) * size_t(z));
}

// Whether a sample between texels (x..x+1, y..y+1, z..z+1) can have non-zero alpha.
uint8_t cellCanShow(const Volume& v, const TransferTable& t, int x, int y, int z) {
  float lo = 1e30f, hi = -1e30f;
  for (int dz = 0; dz < 2; ++dz)
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx) {
        const float s = v.at(std::min(x + dx, v.dims.x - 1), std::min(y + dy, v.dims.y - 1),
                             std::min(z + dz, v.dims.z - 1));
        lo = std::min(lo, s);
        hi = std::max(hi, s);
      }
  return t.maxAlphaOver(lo, hi) > 0.0f ? 1 : 0;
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

std::vector<uint8_t> cellsNonEmptyBlocksRead(const EmptySpaceGrid& g, ivec3 dims, ivec3 res,
                                             int reach) {
  std::vector<uint8_t> mask(size_t(res.x) * res.y * res.z, 0);
  std::vector<Range> axis[3];
  for (int a = 0; a < 3; ++a)
    for (int k = 0; k < g.blocks[a]; ++k)
      axis[a].push_back(blockCells(k, g.blocks[a], g.blockSize, dims[a], res[a], reach));
  // Serial: blocks' boxes overlap, and a byte written from two threads is a data race.
  for (int bz = 0; bz < g.blocks.z; ++bz)
    for (int by = 0; by < g.blocks.y; ++by)
      for (int bx = 0; bx < g.blocks.x; ++bx) {
        if (g.isEmpty(ivec3(bx, by, bz))) continue;
        const Range &rx = axis[0][size_t(bx)], &ry = axis[1][size_t(by)], &rz = axis[2][size_t(bz)];
        for (int z = rz.lo; z <= rz.hi; ++z)
          for (int y = ry.lo; y <= ry.hi; ++y)
            std::fill_n(mask.begin() + ptrdiff_t(at(res, rx.lo, y, z)), rx.hi - rx.lo + 1,
                        uint8_t(1));
      }
  return mask;
}

std::vector<uint8_t> cellsAlphaSamplesRead(const Volume& v, const TransferTable& t, ivec3 res) {
  const ivec3 n = glm::max(v.dims - 1, ivec3(1));  // trilinear cells per axis
  std::vector<uint8_t> show(size_t(n.x) * n.y * n.z);
  tbb::parallel_for(0, n.z, [&](int z) {
    for (int y = 0; y < n.y; ++y)
      for (int x = 0; x < n.x; ++x) show[at(n, x, y, z)] = cellCanShow(v, t, x, y, z);
  });
  ivec3 cur = n;
  for (int a = 0; a < 3; ++a) {
    std::vector<Range> ranges;
    for (int c = 0; c < res[a]; ++c) ranges.push_back(readerCells(c, res[a], v.dims[a], n[a]));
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
