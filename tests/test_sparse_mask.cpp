// The sparse shadow volume's cell mask (cellsAlphaSamplesRead, cheap enough that a sparse build
// is never slower than a full one): the fast build (one pass over planes, rows along x, an O(1)
// alpha query) is bitwise the mask of the readable reference below (the straightforward build:
// whole-volume min/max filters along each axis, maxAlphaOver per texel, one dilation per axis)
// and of a brute force per cell from the header's contract, on random volumes, crops, tables,
// resolutions and reaches.
// A reference with a deliberate off-by-one differs on the same cases, so the comparison can fail.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include "base/clock.h"
#include "frame/render_plan.h"
#include "techniques/shadow_volume_sparse.h"
#include "test_util.h"

namespace vs::test {
namespace {

// Deliberate faults of the reference, to show the comparison catches each.
enum class Fault {
  None,
  ShortWindow,   // a cell's texel window one texel short on its far side (c - w .. c + w)
  ShortReaders,  // a shadow cell's readers one volume cell short on their far side
};

// --- The readable reference: the mask's former build, line for line -----------------------

constexpr double kMapSlackCells = 1.0 / 64.0;  // as in shadow_volume_sparse.cpp

struct Range {
  int lo = 0, hi = -1;
};

double remap(double u, int from, int to) { return (u + 0.5) * double(to) / double(from) - 0.5; }

Range readerCells(int c, int r, int d, int n, int reach, Fault fault) {
  const double eps = r == d ? 0.0 : kMapSlackCells;
  const int shorten = fault == Fault::ShortReaders ? 1 : 0;
  Range v;
  v.lo = std::clamp(int(std::floor(remap(double(c - reach), r, d) - eps)), 0, n - 1);
  v.hi = std::clamp(int(std::ceil(remap(double(c + 1), r, d) + eps)) - 1 - shorten, 0, n - 1);
  return v;
}

size_t at(ivec3 n, int x, int y, int z) {
  return size_t(x) + size_t(n.x) * (size_t(y) + size_t(n.y) * size_t(z));
}

// In place along `axis`: element c becomes the min and max of elements c - w .. c + 1 + w.
void windowRangeAxis(std::vector<float>& lo, std::vector<float>& hi, ivec3 d, int axis, int w,
                     Fault fault) {
  const int far = fault == Fault::ShortWindow ? w : 1 + w;
  const ivec3 other = axis == 0 ? ivec3(1, 2, 0) : axis == 1 ? ivec3(0, 2, 1) : ivec3(0, 1, 2);
  const int len = d[axis];
  for (int b = 0; b < d[other.y]; ++b)
    for (int a = 0; a < d[other.x]; ++a) {
      std::vector<float> lineLo(static_cast<size_t>(len)), lineHi(static_cast<size_t>(len));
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
        for (int k = std::max(c - w, 0); k <= std::min(c + far, len - 1); ++k) {
          l = std::min(l, lineLo[size_t(k)]);
          h = std::max(h, lineHi[size_t(k)]);
        }
        p[axis] = c;
        lo[at(d, p.x, p.y, p.z)] = l;
        hi[at(d, p.x, p.y, p.z)] = h;
      }
    }
}

std::vector<uint8_t> cellsThatCanShow(const Volume& v, const TransferTable& t, int w, Fault fault) {
  const ivec3 rLo = glm::max(v.windowLo - w - 1, ivec3(0));
  const ivec3 rHi = glm::min(v.windowLo + v.windowDims + w, v.dims - 1);
  const ivec3 rd = rHi - rLo + 1;
  std::vector<float> lo(size_t(rd.x) * rd.y * rd.z);
  for (int z = 0; z < rd.z; ++z)
    for (int y = 0; y < rd.y; ++y)
      for (int x = 0; x < rd.x; ++x) lo[at(rd, x, y, z)] = v.at(rLo.x + x, rLo.y + y, rLo.z + z);
  std::vector<float> hi = lo;
  for (int a = 0; a < 3; ++a) windowRangeAxis(lo, hi, rd, a, w, fault);
  const ivec3 n = glm::max(v.dims - 1, ivec3(1));
  const ivec3 cellHi = glm::max(rLo + rd - 2, rLo);
  std::vector<uint8_t> show(size_t(n.x) * n.y * n.z);
  for (int z = 0; z < n.z; ++z)
    for (int y = 0; y < n.y; ++y)
      for (int x = 0; x < n.x; ++x) {
        const ivec3 c = glm::clamp(ivec3(x, y, z), rLo, cellHi) - rLo;
        const size_t k = at(rd, c.x, c.y, c.z);
        show[at(n, x, y, z)] = t.maxAlphaOver(lo[k], hi[k]) > 0.0f ? 1 : 0;
      }
  return show;
}

std::vector<uint8_t> dilateAxis(const std::vector<uint8_t>& in, ivec3 nIn, int axis,
                                const std::vector<Range>& ranges, ivec3& nOut) {
  nOut = nIn;
  nOut[axis] = int(ranges.size());
  std::vector<uint8_t> out(size_t(nOut.x) * nOut.y * nOut.z, 0);
  for (int z = 0; z < nOut.z; ++z)
    for (int y = 0; y < nOut.y; ++y)
      for (int x = 0; x < nOut.x; ++x) {
        ivec3 o(x, y, z), i = o;
        const Range& r = ranges[size_t(o[axis])];
        uint8_t any = 0;
        for (i[axis] = r.lo; i[axis] <= r.hi && !any; ++i[axis]) any = in[at(nIn, i.x, i.y, i.z)];
        out[at(nOut, x, y, z)] = any;
      }
  return out;
}

std::vector<uint8_t> referenceMask(const Volume& v, const TransferTable& t, ivec3 res, int w,
                                   int reach, Fault fault = Fault::None) {
  std::vector<uint8_t> show = cellsThatCanShow(v, t, w, fault);
  ivec3 cur = glm::max(v.dims - 1, ivec3(1));
  for (int a = 0; a < 3; ++a) {
    std::vector<Range> ranges;
    for (int c = 0; c < res[a]; ++c)
      ranges.push_back(readerCells(c, res[a], v.dims[a], cur[a], reach, fault));
    ivec3 next;
    show = dilateAxis(show, cur, a, ranges, next);
    cur = next;
  }
  return show;
}

// --- Brute force from the header's contract: per cell, over the whole grid --------------

// 1 where some volume cell reading shadow cell c has a widened texel box (read through
// Volume::at over the whole grid, no region) whose value range can show.
std::vector<uint8_t> bruteForceMask(const Volume& v, const TransferTable& t, ivec3 res, int w,
                                    int reach) {
  const ivec3 n = glm::max(v.dims - 1, ivec3(1));
  std::vector<uint8_t> cellShows(size_t(n.x) * n.y * n.z);
  for (int z = 0; z < n.z; ++z)
    for (int y = 0; y < n.y; ++y)
      for (int x = 0; x < n.x; ++x) {
        float lo = v.at(x, y, z), hi = lo;
        const ivec3 c(x, y, z);
        const ivec3 b0 = glm::max(c - w, ivec3(0)), b1 = glm::min(c + 1 + w, v.dims - 1);
        for (int k = b0.z; k <= b1.z; ++k)
          for (int j = b0.y; j <= b1.y; ++j)
            for (int i = b0.x; i <= b1.x; ++i) {
              lo = std::min(lo, v.at(i, j, k));
              hi = std::max(hi, v.at(i, j, k));
            }
        cellShows[at(n, x, y, z)] = t.maxAlphaOver(lo, hi) > 0.0f;
      }
  std::vector<uint8_t> out(size_t(res.x) * res.y * res.z);
  for (int z = 0; z < res.z; ++z)
    for (int y = 0; y < res.y; ++y)
      for (int x = 0; x < res.x; ++x) {
        Range r[3];
        for (int a = 0; a < 3; ++a)
          r[a] = readerCells(ivec3(x, y, z)[a], res[a], v.dims[a], n[a], reach, Fault::None);
        bool any = false;
        for (int k = r[2].lo; k <= r[2].hi && !any; ++k)
          for (int j = r[1].lo; j <= r[1].hi && !any; ++j)
            for (int i = r[0].lo; i <= r[0].hi && !any; ++i) any = cellShows[at(n, i, j, k)];
        out[at(res, x, y, z)] = any;
      }
  return out;
}

// --- Random cases ----------------------------------------------------------------------

constexpr int kCases = 400;
constexpr int kMaxDims = 11;  // texels per axis: small enough for the brute force
// Some volumes are deeper than the fast build's planes per task (16), so that tasks meet.
constexpr int kDeepDims = 40;
constexpr double kDeep = 0.25;       // the share of such volumes
constexpr int kMaxTableSize = 300;   // entries; 1 and 2 are drawn too
constexpr double kEmptyTexel = 0.6;  // the share of texels of intensity 0
constexpr double kOnGrid = 0.3;      // the share of the others exactly on an entry's intensity
constexpr double kZeroTable = 0.15;  // the share of tables with alpha 0 everywhere
constexpr double kEqualRes = 0.4;    // the share of axes at the volume's resolution
constexpr double kWholeAxis = 0.3;   // the share of axes not cropped
const int kSegmentTexels[] = {0, 1, 2, 3};  // post-classified; steps 0.5, 1 and 2 (and more)
const int kReaches[] = {0, 1};              // the test-only 0 and kTrilinearReachCells

struct Case {
  Volume volume;
  TransferTable table;
  ivec3 res{1};
  int segmentTexels = 0, reach = kTrilinearReachCells;
};

int uniformInt(std::mt19937& g, int lo, int hi) {
  return std::uniform_int_distribution<>(lo, hi)(g);
}
bool chance(std::mt19937& g, double p) { return std::bernoulli_distribution(p)(g); }

TransferTable randomTable(std::mt19937& g) {
  TransferTable t;
  const int size = chance(g, 0.2) ? uniformInt(g, 1, 2) : uniformInt(g, 3, kMaxTableSize);
  t.entries.assign(size_t(size), glm::vec4(1.0f, 1.0f, 1.0f, 0.0f));
  if (chance(g, kZeroTable)) return t;
  // One or two runs of non-zero alpha, sometimes a single entry.
  for (int run = uniformInt(g, 1, 2); run > 0; --run) {
    const int first = uniformInt(g, 0, size - 1);
    const int last = chance(g, 0.3) ? first : uniformInt(g, first, size - 1);
    for (int j = first; j <= last; ++j) t.entries[size_t(j)].a = 0.5f;
  }
  return t;
}

float randomTexel(std::mt19937& g, int tableSize) {
  if (chance(g, kEmptyTexel)) return 0.0f;
  if (chance(g, kOnGrid) && tableSize > 1)
    return float(uniformInt(g, 0, tableSize - 1)) / float(tableSize - 1);
  return std::uniform_real_distribution<float>(0.0f, 1.0f)(g);
}

Case randomCase(std::mt19937& g) {
  Case c;
  c.table = randomTable(g);
  Volume& v = c.volume;
  const bool deep = chance(g, kDeep);
  for (int a = 0; a < 3; ++a) {
    v.dims[a] = uniformInt(g, 1, a == 2 && deep ? kDeepDims : kMaxDims);
    const bool whole = chance(g, kWholeAxis);
    v.windowLo[a] = whole ? 0 : uniformInt(g, 0, v.dims[a] - 1);
    v.windowDims[a] = whole ? v.dims[a] : uniformInt(g, 1, v.dims[a] - v.windowLo[a]);
    c.res[a] = chance(g, kEqualRes) ? v.dims[a] : uniformInt(g, 1, 2 * v.dims[a] + 1);
  }
  v.intensity.resize(v.storedVoxelCount());
  for (float& x : v.intensity) x = randomTexel(g, c.table.size());
  c.segmentTexels = kSegmentTexels[uniformInt(g, 0, 3)];
  c.reach = kReaches[uniformInt(g, 0, 1)];
  return c;
}

std::vector<Case> randomCases() {
  std::mt19937 g(20261215);
  std::vector<Case> cases;
  for (int k = 0; k < kCases; ++k) cases.push_back(randomCase(g));
  return cases;
}

std::vector<uint8_t> fastMask(const Case& c) {
  return cellsAlphaSamplesRead(c.volume, c.table, c.res, c.segmentTexels, c.reach);
}

std::string describe(const Case& c) {
  const Volume& v = c.volume;
  return "dims " + std::to_string(v.dims.x) + "x" + std::to_string(v.dims.y) + "x" +
         std::to_string(v.dims.z) + " window at " + std::to_string(v.windowLo.x) + "," +
         std::to_string(v.windowLo.y) + "," + std::to_string(v.windowLo.z) + " res " +
         std::to_string(c.res.x) + "x" + std::to_string(c.res.y) + "x" + std::to_string(c.res.z) +
         " table " + std::to_string(c.table.size()) + " segment " +
         std::to_string(c.segmentTexels) + " reach " + std::to_string(c.reach);
}

TEST(SparseMask, TheFastBuildIsBitwiseTheReadableReference) {
  size_t shown = 0, cells = 0;
  for (const Case& c : randomCases()) {
    const std::vector<uint8_t> fast = fastMask(c);
    ASSERT_EQ(fast, referenceMask(c.volume, c.table, c.res, c.segmentTexels, c.reach))
        << describe(c);
    shown += countCells(fast);
    cells += fast.size();
  }
  // The cases are neither all empty nor all full.
  EXPECT_GT(shown, cells / 10);
  EXPECT_LT(shown, cells * 9 / 10);
}

TEST(SparseMask, TheFastBuildIsTheBruteForcePerCellOverTheWholeGrid) {
  for (const Case& c : randomCases())
    ASSERT_EQ(fastMask(c), bruteForceMask(c.volume, c.table, c.res, c.segmentTexels, c.reach))
        << describe(c);
}

TEST(SparseMask, AnOffByOneReferenceDiffersOnTheSameCases) {
  for (Fault fault : {Fault::ShortWindow, Fault::ShortReaders}) {
    int differ = 0;
    for (const Case& c : randomCases())
      differ +=
          fastMask(c) != referenceMask(c.volume, c.table, c.res, c.segmentTexels, c.reach, fault);
    EXPECT_GT(differ, kCases / 10) << int(fault);
    std::printf("fault %d: %d of %d cases differ\n", int(fault), differ, kCases);
  }
}

TEST(SparseMask, OneThreadBuildsTheSameMaskAsMany) {
  const std::vector<Case> cases = randomCases();
  std::vector<std::vector<uint8_t>> many;
  for (const Case& c : cases) many.push_back(fastMask(c));
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  for (size_t k = 0; k < cases.size(); ++k)
    ASSERT_EQ(fastMask(cases[k]), many[k]) << describe(cases[k]);
}

TEST(SparseMask, TheNonZeroAlphaQueryIsMaxAlphaOverAboveZero) {
  std::mt19937 g(7);
  for (int k = 0; k < kCases; ++k) {
    const TransferTable t = randomTable(g);
    const NonZeroAlphaQuery q(t);
    for (int i = 0; i < kCases; ++i) {
      float lo = randomTexel(g, t.size()), hi = randomTexel(g, t.size());
      if (hi < lo) std::swap(lo, hi);
      ASSERT_EQ(q.over(lo, hi), t.maxAlphaOver(lo, hi) > 0.0f)
          << t.size() << " " << lo << " " << hi;
    }
  }
}

// The figures README "Sparse shadow volumes" quotes (heavy: run by hand with
// --gtest_also_run_disabled_tests --gtest_filter='SparseMask.DISABLED_*'): the mask of
// deep-shadow-map-cached on builtin:engine (its plan's resolution), timed three times, then the
// same against the single-threaded reference, post-classified and with the pre-integrated
// reaches of steps 0.5 and 2; prints one JSON line per reach.
TEST(SparseMask, DISABLED_EngineMaskTimeAndTheReferencesMask) {
  PreparedScene p = prepareScene(loadScene("builtin:engine"));
  p.scene.technique.name = "deep-shadow-map-cached";
  const RenderPlan plan = makeRenderPlan(p, Backend::Cpu, ShadowMode::Discrete);
  const ivec3 res = plan.shadowVolumeResolution;
  for (int w : {0, segmentReachTexels(0.5), segmentReachTexels(2.0)}) {
    std::vector<double> fastMs;
    std::vector<uint8_t> fast;
    for (int run = 0; run < 3; ++run) {
      const auto t0 = Clock::now();
      fast = cellsAlphaSamplesRead(p.volume, p.table, res, w);
      fastMs.push_back(msSince(t0));
    }
    const auto t0 = Clock::now();
    const std::vector<uint8_t> reference =
        referenceMask(p.volume, p.table, res, w, kTrilinearReachCells);
    const double referenceMs = msSince(t0);
    EXPECT_EQ(fast, reference) << "segment " << w;
    std::printf(
        "{\"segment_texels\": %d, \"fast_ms\": [%.1f, %.1f, %.1f], \"reference_ms\": %.1f, "
        "\"cells_built\": %zu, \"cells\": %zu}\n",
        w, fastMs[0], fastMs[1], fastMs[2], referenceMs, countCells(fast), fast.size());
  }
}

}  // namespace
}  // namespace vs::test
