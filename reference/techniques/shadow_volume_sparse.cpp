#include "techniques/shadow_volume_sparse.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>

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

// Shadow volume planes per task. A task filters the texel planes and dilates the region cell
// planes its first plane reads once more (the task before it did too): an overhead of about
// (2 + 2w) / kPlanesPerTask at equal resolutions, against scratch of a few planes per thread.
constexpr int kPlanesPerTask = 16;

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

// The texels of trilinear cell c widened by w along a line of `len` texels, clamped to it.
Range cellWindow(int c, int w, int len) {
  return {std::max(c - w, 0), std::min(c + 1 + w, len - 1)};
}

// The texels whose ranges decide the mask: the stored window grown by the widening `w` and one
// more (clamped to the grid). Every texel beyond it reads as the window's clamped edge
// (Volume::at), so a cell farther out has the footprint of the region's outermost cell on that
// side, and a footprint cut at the region's face loses only copies of the face's texels.
VoxelRegion rangeRegion(const Volume& v, int w) {
  const ivec3 lo = glm::max(v.windowLo - w - 1, ivec3(0));
  const ivec3 hi = glm::min(v.windowLo + v.windowDims + w, v.dims - 1);
  return {lo, hi - lo + 1};
}

// The region's trilinear cells lo .. lo + dims - 2 (at least one per axis), counted from lo.
ivec3 regionCells(const VoxelRegion& r) { return glm::max(r.dims - 1, ivec3(1)); }

// readerCells of every shadow cell along one axis, as region cells: a volume cell outside the
// region's takes the nearest one, and the clamp is monotone, so a range stays a range.
std::vector<Range> regionReaders(int res, int dims, int regionLo, int cells, int reach) {
  const int n = std::max(dims - 1, 1);
  std::vector<Range> out(size_t(std::max(res, 0)));
  for (int c = 0; c < res; ++c) {
    const Range v = readerCells(c, res, dims, n, reach);
    if (v.lo <= v.hi)
      out[size_t(c)] = {std::clamp(v.lo - regionLo, 0, cells - 1),
                        std::clamp(v.hi - regionLo, 0, cells - 1)};
  }
  return out;
}

// lo[i] = min(lo[i], inLo[i]) and hi[i] = max(hi[i], inHi[i]) over a row (vectorized).
void minMaxInto(float* lo, float* hi, const float* inLo, const float* inHi, int n) {
  for (int i = 0; i < n; ++i) {
    lo[i] = std::min(lo[i], inLo[i]);
    hi[i] = std::max(hi[i], inHi[i]);
  }
}

// dst[i] |= src[i] over a row (vectorized).
void orInto(uint8_t* dst, const uint8_t* src, size_t n) {
  for (size_t i = 0; i < n; ++i) dst[i] |= src[i];
}

// dst = OR of the rows `rows` of `src` (rows of n bytes); 0 for an empty range.
void orRows(uint8_t* dst, const uint8_t* src, Range rows, size_t n) {
  std::fill(dst, dst + n, uint8_t(0));
  for (int k = rows.lo; k <= rows.hi; ++k) orInto(dst, src + size_t(k) * n, n);
}

// Texel row (y, z) of the region, read as Volume::at reads it (clamped into the window, which
// the region holds: copies of the window's edge texels outside it).
void readRow(const Volume& v, const VoxelRegion& r, int y, int z, float* out) {
  const ivec3 wLo = v.windowLo, wHi = v.windowLo + v.windowDims - 1;
  const size_t sy = size_t(std::clamp(r.lo.y + y, wLo.y, wHi.y) - wLo.y);
  const size_t sz = size_t(std::clamp(r.lo.z + z, wLo.z, wHi.z) - wLo.z);
  const float* src =
      v.intensity.data() + size_t(v.windowDims.x) * (sy + size_t(v.windowDims.y) * sz);
  const int x0 = wLo.x - r.lo.x, x1 = wHi.x - r.lo.x;  // the window's ends in the region
  std::fill(out, out + x0, src[0]);
  std::copy(src, src + (x1 - x0 + 1), out + x0);
  std::fill(out + x1 + 1, out + r.dims.x, src[x1 - x0]);
}

// lo[c], hi[c] for c < cells: the min and max of in[cellWindow(c, w, len)], one offset at a time
// so that each pass runs over contiguous elements.
void windowRow(const float* in, int len, int cells, int w, float* lo, float* hi) {
  std::copy(in, in + cells, lo);
  std::copy(in, in + cells, hi);
  for (int d = 1; d <= w + 1; ++d) minMaxInto(lo, hi, in + d, in + d, std::min(cells, len - d));
  for (int d = 1; d <= w; ++d) minMaxInto(lo + d, hi + d, in, in, cells - d);
}

// What one thread reuses from plane to plane (no page faults after its first planes).
struct RangeScratch {
  std::vector<float> row;             // a texel row of the region
  std::vector<float> xLo, xHi;        // a texel plane filtered along x: cells.x by dims.y
  std::vector<float> ringLo, ringHi;  // 2 + 2w texel planes filtered along x and y
  std::vector<float> zLo, zHi;        // a row filtered along all three axes
  std::vector<uint8_t> show, showX;   // a plane of region cells; it dilated along x
  std::vector<uint8_t> dilated;       // the last readerPlanes cell planes dilated along x and y
};

// What one build of the mask reads: the volume, the table's query, the region and the readers.
struct MaskPass {
  const Volume& v;
  const NonZeroAlphaQuery alpha;
  int w;
  VoxelRegion r;
  ivec3 cells, res;
  std::vector<Range> readers[3]{};  // per axis: the region cells each shadow cell reads
  int slots = 0;                    // ring slots: windowPlanes(w)
  int readerPlanes = 1;             // the most region cell planes a shadow volume plane reads
  size_t cellPlane() const { return size_t(cells.x) * size_t(cells.y); }
  size_t resRow() const { return size_t(res.x); }
};

// Texel plane t of the region filtered along x and y into its ring slot: element (x, y) holds
// the min and max over texels cellWindow(x) x cellWindow(y) of the plane.
void filterPlane(const MaskPass& m, int t, RangeScratch& s) {
  const int X = m.r.dims.x, Y = m.r.dims.y, cx = m.cells.x;
  for (int y = 0; y < Y; ++y) {
    readRow(m.v, m.r, y, t, s.row.data());
    windowRow(s.row.data(), X, cx, m.w, &s.xLo[size_t(y) * cx], &s.xHi[size_t(y) * cx]);
  }
  const size_t slot = size_t(t % m.slots) * m.cellPlane();
  float* lo = &s.ringLo[slot];
  float* hi = &s.ringHi[slot];
  for (int c = 0; c < m.cells.y; ++c) {
    const Range k = cellWindow(c, m.w, Y);
    float* l = lo + size_t(c) * cx;
    float* h = hi + size_t(c) * cx;
    std::copy_n(&s.xLo[size_t(k.lo) * cx], cx, l);
    std::copy_n(&s.xHi[size_t(k.lo) * cx], cx, h);
    for (int j = k.lo + 1; j <= k.hi; ++j)
      minMaxInto(l, h, &s.xLo[size_t(j) * cx], &s.xHi[size_t(j) * cx], cx);
  }
}

// Cell plane z of the region: 1 where the value range of its widened cell can show, from the
// filtered texel planes `planes` in the ring.
void showPlane(const MaskPass& m, Range planes, RangeScratch& s) {
  const int cx = m.cells.x;
  for (int y = 0; y < m.cells.y; ++y) {
    const size_t row = size_t(y) * cx;
    const size_t first = size_t(planes.lo % m.slots) * m.cellPlane() + row;
    std::copy_n(&s.ringLo[first], cx, s.zLo.data());
    std::copy_n(&s.ringHi[first], cx, s.zHi.data());
    for (int t = planes.lo + 1; t <= planes.hi; ++t) {
      const size_t k = size_t(t % m.slots) * m.cellPlane() + row;
      minMaxInto(s.zLo.data(), s.zHi.data(), &s.ringLo[k], &s.ringHi[k], cx);
    }
    // Runs of equal ranges (empty space above all) ask once: the answer is a function of them.
    float lastLo = std::nanf(""), lastHi = lastLo;
    uint8_t lastShow = 0;
    for (int x = 0; x < cx; ++x) {
      if (s.zLo[size_t(x)] != lastLo || s.zHi[size_t(x)] != lastHi) {
        lastLo = s.zLo[size_t(x)];
        lastHi = s.zHi[size_t(x)];
        lastShow = m.alpha.over(lastLo, lastHi) ? 1 : 0;
      }
      s.show[row + size_t(x)] = lastShow;
    }
  }
}

// The shown plane dilated along x and y to the shadow volume's cells: out (res.x by res.y).
void dilatePlaneXY(const MaskPass& m, RangeScratch& s, uint8_t* out) {
  const int cx = m.cells.x;
  for (int y = 0; y < m.cells.y; ++y)
    for (int c = 0; c < m.res.x; ++c) {
      const Range& k = m.readers[0][size_t(c)];
      uint8_t any = 0;
      for (int i = k.lo; i <= k.hi; ++i) any |= s.show[size_t(y) * cx + size_t(i)];
      s.showX[size_t(y) * m.resRow() + size_t(c)] = any;
    }
  for (int c = 0; c < m.res.y; ++c)
    orRows(out + size_t(c) * m.resRow(), s.showX.data(), m.readers[1][size_t(c)], m.resRow());
}

// Texel planes in one cell's window (cellWindow): the ring's slots.
int windowPlanes(int w) { return 2 + 2 * w; }

RangeScratch makeScratch(const MaskPass& m) {
  RangeScratch s;
  const size_t xPlane = size_t(m.cells.x) * size_t(m.r.dims.y);
  s.row.resize(size_t(m.r.dims.x));
  s.xLo.resize(xPlane);
  s.xHi.resize(xPlane);
  s.ringLo.resize(size_t(m.slots) * m.cellPlane());
  s.ringHi.resize(size_t(m.slots) * m.cellPlane());
  s.zLo.resize(size_t(m.cells.x));
  s.zHi.resize(size_t(m.cells.x));
  s.show.resize(m.cellPlane());
  s.showX.resize(m.resRow() * size_t(m.cells.y));
  s.dilated.resize(size_t(m.readerPlanes) * m.resRow() * size_t(m.res.y));
  return s;
}

// The most elements of one range (at least 1).
int longest(const std::vector<Range>& ranges) {
  int n = 1;
  for (const Range& k : ranges) n = std::max(n, k.hi - k.lo + 1);
  return n;
}

// Region cell plane z dilated along x and y into its slot of the ring `dilated`, from the texel
// planes the ring of filtered planes holds or `nextTexel` filters next.
void dilatedCellPlane(const MaskPass& m, int z, int& nextTexel, RangeScratch& s) {
  const Range planes = cellWindow(z, m.w, m.r.dims.z);
  for (; nextTexel <= planes.hi; ++nextTexel) filterPlane(m, nextTexel, s);
  showPlane(m, planes, s);
  const size_t plane = m.resRow() * size_t(m.res.y);
  dilatePlaneXY(m, s, &s.dilated[size_t(z % m.readerPlanes) * plane]);
}

// Shadow volume planes zs of `out` (0 on entry): each the OR of the dilated region cell planes
// its readers name. The readers' ends rise with the plane (remap and the clamps are monotone),
// so each task walks the region's cell planes once, in order, and a plane's readers are the
// ring's last ones.
void maskPlanes(const MaskPass& m, tbb::blocked_range<int> zs, RangeScratch& s, uint8_t* out) {
  const size_t plane = m.resRow() * size_t(m.res.y);
  const std::vector<Range>& readers = m.readers[2];
  int nextCell = -1, nextTexel = 0;
  for (int c = zs.begin(); c < zs.end(); ++c) {
    const Range k = readers[size_t(c)];
    uint8_t* dst = out + size_t(c) * plane;  // all 0 (a fresh vector)
    if (k.lo > k.hi) continue;
    if (nextCell < 0) {  // the task's first plane with readers
      nextCell = k.lo;
      nextTexel = cellWindow(k.lo, m.w, m.r.dims.z).lo;
    }
    for (; nextCell <= k.hi; ++nextCell) dilatedCellPlane(m, nextCell, nextTexel, s);
    for (int z = k.lo; z <= k.hi; ++z)
      orInto(dst, &s.dilated[size_t(z % m.readerPlanes) * plane], plane);
  }
}

}  // namespace

int segmentReachTexels(double stepVoxels) {
  return int(std::floor(stepVoxels * (1.0 + kStepRoundingSlack))) + 1;
}

// Separable throughout: the value range of a widened cell is the min and max over a box, and
// the cells a shadow cell's readers can show are an OR over a box of region cells. Rows run
// along x over contiguous memory, and only a window of planes per thread is held as floats.
std::vector<uint8_t> cellsAlphaSamplesRead(const Volume& v, const TransferTable& t, ivec3 res,
                                           int segmentTexels, int lookupReach) {
  const VoxelRegion r = rangeRegion(v, segmentTexels);
  MaskPass m{v, NonZeroAlphaQuery(t), segmentTexels, r, regionCells(r), res};
  m.slots = windowPlanes(segmentTexels);
  for (int a = 0; a < 3; ++a)
    m.readers[a] = regionReaders(res[a], v.dims[a], r.lo[a], m.cells[a], lookupReach);
  m.readerPlanes = longest(m.readers[2]);
  std::vector<uint8_t> show(m.resRow() * size_t(res.y) * size_t(std::max(res.z, 0)));
  tbb::enumerable_thread_specific<RangeScratch> scratch([&] { return makeScratch(m); });
  tbb::parallel_for(
      tbb::blocked_range<int>(0, std::max(res.z, 0), kPlanesPerTask),
      [&](const tbb::blocked_range<int>& zs) { maskPlanes(m, zs, scratch.local(), show.data()); },
      tbb::simple_partitioner());
  return show;
}

size_t countCells(const std::vector<uint8_t>& mask) {
  return size_t(std::count(mask.begin(), mask.end(), uint8_t(1)));
}

}  // namespace vs
