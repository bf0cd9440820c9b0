// Empty-space skipping under the transfer table's convention (entries at j / (N - 1)): a block
// is empty exactly when no lookup inside it can return a non-zero alpha, and a transfer function
// that is 0 at intensity 0 makes blocks of empty voxels empty.
#include <random>

#include "test_util.h"
#include "volume/empty_space.h"
#include "volume/volume_crop.h"

namespace vs::test {
namespace {

// Intensity 0 outside a ball of radius 0.3 of the box, rising to 1 at its centre.
float ballField(ivec3 dims, int x, int y, int z) {
  const glm::dvec3 c = glm::dvec3(dims) * 0.5;
  const double r = glm::length((glm::dvec3(x, y, z) + 0.5 - c) / glm::dvec3(dims));
  return float(std::max(0.0, 1.0 - r / 0.3));
}

// An orthographic view wider than the 32-voxel box (world units).
constexpr double kWideView = 48.0;

// The common ramp: alpha 0 at intensity 0, rising linearly.
Scene rampScene(int pixels) {
  Scene s = headOnScene(0.0, pixels);
  s.camera.orthoWidth = kWideView;  // rays through the empty corners too
  s.transfer.keys = {{0.0, {1, 1, 1, 0.0}}, {1.0, {1, 1, 1, 0.8}}};
  return s;
}

TEST(EmptySpace, ARampFromZeroAlphaAtZeroIntensitySkipsTheEmptyVoxelsBlocks) {
  const ivec3 dims(32);
  RawGrid grid = makeGrid(dims, [&](int x, int y, int z) { return ballField(dims, x, y, z); });
  Scene s = rampScene(24);
  PreparedScene skipping = prepareScene(s, grid);
  // The corners of the box hold only zeros: those blocks must be empty.
  ASSERT_TRUE(skipping.skip.valid());
  EXPECT_GT(skipping.skip.emptyCount(), 0u);
  EXPECT_LT(skipping.skip.emptyCount(), skipping.skip.empty.size());  // the ball is not empty
  EXPECT_TRUE(skipping.skip.isEmpty(ivec3(0)));
  RenderStats a, b;
  Image withSkip = renderPrepared(skipping, ShadowMode::Discrete, 0, &a);
  s.render.emptySpaceSkipping = false;
  Image without = renderPrepared(prepareScene(s, grid), ShadowMode::Discrete, 0, &b);
  EXPECT_GT(a.samplesSkipped, 0u);
  EXPECT_EQ(a.samplesEvaluated + a.samplesSkipped, b.samplesEvaluated);
  EXPECT_TRUE(imagesIdentical(withSkip, without, "ramp_from_zero_skipping"));
}

// Every lookup of every sample position inside (and up to one texel around) a block marked
// empty returns alpha 0: the brute-force oracle of buildEmptySpaceGrid's range query.
void expectEmptyBlocksReadZeroAlpha(const TransferFunction& tf, const RawGrid& grid,
                                    size_t& emptyBlocks) {
  Volume v = applyWindow(grid, {0.0, 1.0});
  TransferTable table;
  table.entries = tf.buildTable();
  EmptySpaceGrid g = buildEmptySpaceGrid(v, table);
  VolumeTexture tex = makeVolumeTexture(v.intensity.data(), v.dims);
  TransferTexture tt{table.entries.data(), table.size()};
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  constexpr int kProbesPerBlock = 200;
  for (int bz = 0; bz < g.blocks.z; ++bz)
    for (int by = 0; by < g.blocks.y; ++by)
      for (int bx = 0; bx < g.blocks.x; ++bx) {
        const ivec3 b(bx, by, bz);
        if (!g.isEmpty(b)) continue;
        ++emptyBlocks;
        for (int k = 0; k < kProbesPerBlock; ++k) {
          // Continuous texel coordinate in [kB - 1, (k+1)B + 1), as texCoord.
          glm::dvec3 u = glm::dvec3(b * g.blockSize - 1) +
                         glm::dvec3(unit(rng), unit(rng), unit(rng)) * double(g.blockSize + 2);
          vec3 texCoord = vec3((u + 0.5) / glm::dvec3(v.dims));
          Real a = sampleTransfer(tt, sampleVolume(tex, texCoord)).a;
          ASSERT_EQ(a, Real(0)) << "block " << bx << "," << by << "," << bz;
        }
      }
}

// Each block's widened value range by brute force: the minimum and maximum of Volume::at over
// texels [kB - 1, (k+1)B + 1] clamped into the volume (at clamps into the stored window).
std::pair<float, float> widenedRangeByBruteForce(const Volume& v, ivec3 b, int blockSize) {
  float lo = 1e30f, hi = -1e30f;
  for (int z = b.z * blockSize - 1; z <= (b.z + 1) * blockSize + 1; ++z)
    for (int y = b.y * blockSize - 1; y <= (b.y + 1) * blockSize + 1; ++y)
      for (int x = b.x * blockSize - 1; x <= (b.x + 1) * blockSize + 1; ++x) {
        const ivec3 t = glm::clamp(ivec3(x, y, z), ivec3(0), v.dims - 1);
        const float s = v.at(t.x, t.y, t.z);
        lo = std::min(lo, s);
        hi = std::max(hi, s);
      }
  return {lo, hi};
}

// The grids marked from the kept block ranges (the threshold grid of the opaque feelers and
// the deep shadow map, built in O(blocks)) mark what the brute-force ranges mark, on random
// volumes, tables and tau, whole and cropped to their content.
TEST(EmptySpace, GridsMarkedFromTheKeptBlockRangesMatchTheBruteForceRanges) {
  std::mt19937 rng(59);
  std::uniform_int_distribution<int> side(3, 30);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int blocksChecked = 0, belowTau = 0, empty = 0;
  for (int c = 0; c < 12; ++c) {
    const ivec3 dims(side(rng), side(rng), side(rng));
    // Zeros around a random box of values, so the content crop has something to cut.
    const ivec3 lo(dims / 4), hi(dims - dims / 4);
    std::vector<float> values(size_t(dims.x) * dims.y * dims.z);
    for (float& x : values) x = float(unit(rng) * unit(rng));
    const RawGrid grid = makeGrid(dims, [&](int x, int y, int z) {
      const ivec3 p(x, y, z);
      if (glm::any(glm::lessThan(p, lo)) || glm::any(glm::greaterThanEqual(p, hi))) return 0.0f;
      return values[size_t(x) + size_t(dims.x) * (size_t(y) + size_t(dims.y) * size_t(z))];
    });
    VolumeCrop crop;
    const Volume v = c % 2 ? cropToContent(grid, {0.0, 1.0}, crop) : applyWindow(grid, {0.0, 1.0});
    TransferFunction tf;
    tf.keys = {{0.0, {1, 1, 1, 0.0}}, {unit(rng), {1, 1, 1, 0.0}}, {1.0, {1, 1, 1, 0.7}}};
    TransferTable table;
    table.entries = tf.buildTable();
    const int blockSize = 1 << std::uniform_int_distribution<int>(1, 3)(rng);
    const EmptySpaceGrid g = buildEmptySpaceGrid(v, table, blockSize);
    ASSERT_TRUE(g.ranges.valid());
    const Real tau = Real(unit(rng) * 0.5);
    const bool alphaZeroToo = c % 3 == 0;
    const EmptySpaceGrid kept = buildBelowTauGrid(g.ranges, table, tau, alphaZeroToo);
    ASSERT_EQ(kept.blocks, g.blocks);
    ASSERT_EQ(kept.empty.size(), g.empty.size());
    EXPECT_EQ(kept.empty, buildBelowTauGrid(v, table, tau, alphaZeroToo, blockSize).empty);
    for (int bz = 0; bz < g.blocks.z; ++bz)
      for (int by = 0; by < g.blocks.y; ++by)
        for (int bx = 0; bx < g.blocks.x; ++bx) {
          const size_t k = size_t(bx) + size_t(g.blocks.x) * (size_t(by) + size_t(g.blocks.y) * bz);
          const auto [vmin, vmax] = widenedRangeByBruteForce(v, ivec3(bx, by, bz), blockSize);
          ASSERT_EQ(g.ranges.lo[k], vmin) << c << ": block " << bx << "," << by << "," << bz;
          ASSERT_EQ(g.ranges.hi[k], vmax) << c << ": block " << bx << "," << by << "," << bz;
          const bool emptyHere = table.maxAlphaOver(vmin, vmax) == 0.0f;
          const bool belowHere =
              sampleUpperBound(vmin, vmax) < double(tau) && (!alphaZeroToo || emptyHere);
          EXPECT_EQ(g.empty[k] != 0, emptyHere);
          EXPECT_EQ(kept.empty[k] != 0, belowHere);
          ++blocksChecked;
          belowTau += belowHere;
          empty += emptyHere;
        }
  }
  // Both kinds of block occur, marked and not.
  EXPECT_GT(belowTau, 0);
  EXPECT_LT(belowTau, blocksChecked);
  EXPECT_GT(empty, 0);
  EXPECT_LT(empty, blocksChecked);
}

TEST(EmptySpace, EveryLookupInAnEmptyBlockHasZeroAlpha) {
  const ivec3 dims(40, 24, 24);
  // Steps and ramps between table entries, and keys off the entry grid.
  std::vector<TransferFunction> tfs(3);
  tfs[0].keys = {{0.0, {1, 1, 1, 0}}, {1.0, {1, 1, 1, 1}}};
  tfs[1].keys = {
      {0.0, {1, 1, 1, 0}}, {0.31, {1, 1, 1, 0}}, {0.33, {1, 0, 0, 0.5}}, {1.0, {1, 1, 1, 0.5}}};
  tfs[1].tableSize = 7;
  tfs[2].keys = {{0.0, {1, 1, 1, 0}}, {0.02, {1, 1, 1, 0}}, {0.1, {1, 1, 1, 0.6}},
                 {0.4, {1, 1, 1, 0}}, {0.6, {1, 1, 1, 0}},  {1.0, {1, 1, 1, 1}}};
  tfs[2].tableSize = 11;
  RawGrid grid = makeGrid(dims, [&](int x, int y, int z) { return ballField(dims, x, y, z); });
  for (size_t k = 0; k < tfs.size(); ++k) {
    SCOPED_TRACE("transfer function " + std::to_string(k));
    const TransferFunction& tf = tfs[k];
    size_t emptyBlocks = 0;
    expectEmptyBlocksReadZeroAlpha(tf, grid, emptyBlocks);
    EXPECT_GT(emptyBlocks, 0u);  // the check would be vacuous otherwise
  }
}

TEST(EmptySpace, TheRangeQueryIsExactAtAnEntryAndConservativeBetweenEntries) {
  TransferTable t;
  // Entries at intensities 0, 0.25, 0.5, 0.75, 1: alpha 0, 0, 0, 1, 1.
  t.entries = {glm::vec4(0), glm::vec4(0), glm::vec4(0), glm::vec4(1), glm::vec4(1)};
  EXPECT_EQ(t.maxAlphaOver(0.0f, 0.0f), 0.0f);  // all texels 0: the sample is exactly 0
  EXPECT_EQ(t.maxAlphaOver(0.0f, 0.4f), 0.0f);  // entries 0..2 only
  EXPECT_EQ(t.maxAlphaOver(0.5f, 0.5f), 0.0f);  // exactly on entry 2: entry 3 has weight 0
  // Just past entry 2, entry 3 has a non-zero weight; a lookup there has alpha > 0.
  const float past = 0.5f + 1e-3f;
  EXPECT_GT(t.maxAlphaOver(0.1f, past), 0.0f);
  TransferTexture tt{t.entries.data(), t.size()};
  EXPECT_GT(sampleTransfer(tt, past).a, Real(0));
  // A range whose ends round: a sample of texels in [0.25, 0.5] may land an ulp above 0.5.
  EXPECT_GT(t.maxAlphaOver(0.25f, 0.5f), 0.0f);
}

}  // namespace
}  // namespace vs::test
