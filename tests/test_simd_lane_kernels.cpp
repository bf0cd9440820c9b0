// The lane kernels (simd_kernels.h, and the march's empty-space jump) give the scalar kernels'
// bits at every target. Those that load a lane's consecutive texels as one block (the trilinear
// fetch's pairs, the transfer table's entries, the gradient's footprint rows): on random volumes
// and cropped windows 1 to 12 texels wide and on points up to 0.4 outside the box, where the
// clamp repeats a border texel and the kernels pick it out of the block. The opacity correction and
// log2, which compute only the branches their lanes take: on alphas of every branch. The jump's
// block exit and sample index: on random grids and rays, every face and the int-range fallback
// included.
#include <bit>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "kernels/common.h"
#include "simd/simd_march.h"
#include "test_util.h"

namespace vs::test {
namespace {

constexpr int kVolumes = 40;           // random volumes (dims, window, values) of each kind
constexpr int kPointsPerVolume = 400;  // random points in each
constexpr double kOutside = 0.4;       // points reach this far outside [0, 1]^3 (texture space)
constexpr int kMaxTableEntries = 300;  // random transfer tables of 1 .. this many entries
// Intensities reach this far outside [0, 1], so both ends of the table clamp.
constexpr double kIntensityOutside = 0.2;
// Clustered points: groups of a vector's widest lane count, within kClusterRadius (texture
// space) of a centre at least kClusterInset inside the box.
constexpr int kClusterPoints = 16;
constexpr double kClusterRadius = 0.02;
constexpr double kClusterInset = 0.3;

bool sameBits(Real a, Real b) {
  return std::bit_cast<uint32_t>(float(a)) == std::bit_cast<uint32_t>(float(b));
}
template <int N>
bool sameBits(glm::vec<N, Real> a, glm::vec<N, Real> b) {
  for (int c = 0; c < N; ++c)
    if (!sameBits(a[c], b[c])) return false;
  return true;
}

// One random case: a texture, a transfer table and points with their scalar kernels' values.
struct Case {
  RandomTexture texture;
  std::vector<glm::vec4> table;
  TransferTexture tf;
  vec3 spacingWorld;
  std::vector<vec3> texCoords;
  std::vector<Real> intensity;
  Case(std::mt19937& rng, bool cropped) : texture(rng, cropped) {
    std::uniform_real_distribution<float> unit(0.0f, 1.0f);
    table.resize(std::uniform_int_distribution<int>(1, kMaxTableEntries)(rng));
    for (glm::vec4& e : table) e = glm::vec4(unit(rng), unit(rng), unit(rng), unit(rng));
    tf = TransferTexture{table.data(), int(table.size())};
    std::uniform_real_distribution<double> spacing(0.25, 3.0);
    spacingWorld = vec3(spacing(rng), spacing(rng), spacing(rng));
    std::uniform_real_distribution<double> coord(-kOutside, 1.0 + kOutside);
    std::uniform_real_distribution<double> in(-kIntensityOutside, 1.0 + kIntensityOutside);
    for (int p = 0; p < kPointsPerVolume; ++p) {
      texCoords.push_back(vec3(coord(rng), coord(rng), coord(rng)));
      intensity.push_back(Real(in(rng)));
    }
    // Then clusters of kClusterPoints near one point inside the box, as neighbouring rays
    // sample: whole vectors of lanes whose footprints no border clamps.
    std::uniform_real_distribution<double> centre(kClusterInset, 1.0 - kClusterInset);
    std::uniform_real_distribution<double> jitter(-kClusterRadius, kClusterRadius);
    for (int p = 0; p < kPointsPerVolume; p += kClusterPoints) {
      const vec3 c(centre(rng), centre(rng), centre(rng));
      for (int q = 0; q < kClusterPoints; ++q) {
        texCoords.push_back(c + vec3(jitter(rng), jitter(rng), jitter(rng)));
        intensity.push_back(Real(in(rng)));
      }
    }
  }
};

// Whether the gradient's footprint row (base - 1 .. base + 2 along x) at texCoord is clamped:
// the row the block load reads is then not the footprint's row, and a pick is needed.
bool footprintRowClamped(const VolumeTexture& tex, vec3 texCoord) {
  const int base = int(std::floor(texCoord.x * tex.size.x - Real(0.5)));
  return base - 1 < tex.lo.x || base + 2 > tex.hi.x;
}

// Whether the gradient's footprint (base - 1 .. base + 2) at texCoord is clamped along y or z.
bool footprintClampedInYZ(const VolumeTexture& tex, vec3 texCoord) {
  for (int a = 1; a < 3; ++a) {
    const int base = int(std::floor(texCoord[a] * tex.size[a] - Real(0.5)));
    if (base - 1 < tex.lo[a] || base + 2 > tex.hi[a]) return true;
  }
  return false;
}

struct Tally {
  int compared = 0, intensity = 0, rgba = 0, gradient = 0;
  int clampedRows = 0;  // points whose footprint row is clamped, in windows wide enough for rows
  // Vectors of the dispatched width whose lanes' footprints are all unclamped in y and z (their
  // rows are the centre row plus strides) and vectors with a clamped one.
  int vectorsInside = 0, vectorsClamped = 0;
};

Tally compareAtTheDispatchedTarget(bool cropped) {
  std::mt19937 rng(cropped ? 41 : 43);
  Tally t;
  for (int v = 0; v < kVolumes; ++v) {
    const Case c(rng, cropped);
    const VolumeTexture& tex = c.texture.tex;
    const LaneKernelResults lanes =
        laneKernelsForTest(tex, c.tf, c.spacingWorld, c.texCoords, c.intensity);
    for (size_t k = 0; k < c.texCoords.size(); ++k) {
      ++t.compared;
      t.intensity += !sameBits(lanes.intensity[k], sampleVolume(tex, c.texCoords[k]));
      t.rgba += !sameBits(lanes.rgba[k], sampleTransfer(c.tf, c.intensity[k]));
      t.gradient +=
          !sameBits(lanes.gradient[k], gradientWorldReference(tex, c.texCoords[k], c.spacingWorld));
      t.clampedRows += tex.hi.x - tex.lo.x + 1 >= 4 && footprintRowClamped(tex, c.texCoords[k]);
    }
    const size_t width = size_t(simdLanes());
    for (size_t first = 0; first + width <= c.texCoords.size(); first += width) {
      bool clamped = false;
      for (size_t k = first; k < first + width; ++k)
        clamped = clamped || footprintClampedInYZ(tex, c.texCoords[k]);
      ++(clamped ? t.vectorsClamped : t.vectorsInside);
    }
  }
  return t;
}

void expectEveryTargetMatches(bool cropped) {
  for (int64_t target : simdTargets()) {
    forceSimdTarget(target);
    const Tally t = compareAtTheDispatchedTarget(cropped);
    const std::string label = simdTargetName(target);
    EXPECT_EQ(t.intensity, 0) << label << ": sampleVolume differs";
    EXPECT_EQ(t.rgba, 0) << label << ": sampleTransfer differs";
    EXPECT_EQ(t.gradient, 0) << label << ": gradientWorld differs";
    // The border picks are exercised, not only the plain rows, and both row layouts.
    EXPECT_GT(t.clampedRows, t.compared / 10) << label;
    // Cropped windows of a few texels clamp nearly every footprint; whole volumes do not.
    if (!cropped) EXPECT_GT(t.vectorsInside, kVolumes) << label;
    EXPECT_GT(t.vectorsClamped, kVolumes) << label;
  }
  forceSimdTarget(0);
}

TEST(SimdLaneKernels, MatchTheScalarKernelsBitForBitOnRandomVolumes) {
  expectEveryTargetMatches(false);
}

TEST(SimdLaneKernels, MatchTheScalarKernelsBitForBitInCroppedWindows) {
  expectEveryTargetMatches(true);
}

// The border points tell a pick from no pick: sampleVolume with the row pair read from the row
// start as it lies (x0 = start, x1 = start + 1, no pick) differs from the kernel on many of them.
TEST(SimdLaneKernels, ARowReadWithoutTheBorderPickIsCaught) {
  std::mt19937 rng(43);
  int differing = 0, compared = 0;
  for (int v = 0; v < kVolumes; ++v) {
    const Case c(rng, false);
    const VolumeTexture& tex = c.texture.tex;
    if (tex.hi.x - tex.lo.x + 1 < 2) continue;  // one-texel rows gather
    for (const vec3& tc : c.texCoords) {
      const vec3 u = tc * tex.size - Real(0.5);
      const vec3 base = glm::floor(u), f = u - base;
      const int start = std::clamp(int(base.x), tex.lo.x, tex.hi.x - 1);
      auto texel = [&](int x, int dy, int dz) {
        return texelFetch(tex, x, std::clamp(int(base.y) + dy, tex.lo.y, tex.hi.y),
                          std::clamp(int(base.z) + dz, tex.lo.z, tex.hi.z));
      };
      auto row = [&](int dy, int dz) {
        return lerp(texel(start, dy, dz), texel(start + 1, dy, dz), f.x);
      };
      const Real noPick =
          lerp(lerp(row(0, 0), row(1, 0), f.y), lerp(row(0, 1), row(1, 1), f.y), f.z);
      ++compared;
      differing += !sameBits(noPick, sampleVolume(tex, tc));
    }
  }
  EXPECT_GT(differing, compared / 10);
}

// Alphas of every branch of correctOpacity and log2 (the series below kSeriesBelow, the
// logarithm above it, denormals, 0 and 1), in vectors that take one branch only and vectors
// that mix them: each lane kernel computes only the branches its lanes take.
std::vector<Real> alphasOfEveryBranch() {
  std::mt19937 rng(47);
  std::uniform_real_distribution<float> small(0.0f, float(kSeriesBelow));
  std::uniform_real_distribution<float> large(float(kSeriesBelow), 1.0f);
  std::uniform_real_distribution<float> denormal(0.0f, 1e-38f);
  std::uniform_int_distribution<int> kind(0, 4);
  std::vector<Real> a;
  constexpr int kGroups = 64;  // groups of kClusterPoints alphas of one kind, then mixed ones
  for (int g = 0; g < kGroups; ++g)
    for (int q = 0; q < kClusterPoints; ++q) {
      const int k = g % 4 == 3 ? kind(rng) : g % 3;
      a.push_back(k == 0   ? small(rng)
                  : k == 1 ? large(rng)
                  : k == 2 ? denormal(rng)
                  : k == 3 ? 0.0f
                           : 1.0f);
    }
  return a;
}

TEST(SimdLaneKernels, OpacityCorrectionAndLog2MatchTheScalarKernelsOnEveryBranch) {
  const std::vector<Real> alphas = alphasOfEveryBranch();
  for (Real stepRatio : {Real(0.5), Real(1), Real(3)}) {
    for (int64_t target : simdTargets()) {
      forceSimdTarget(target);
      std::vector<Real> corrected, log2;
      laneOpacityForTest(alphas, stepRatio, corrected, log2);
      int differing = 0;
      for (size_t k = 0; k < alphas.size(); ++k)
        differing += !sameBits(corrected[k], correctOpacity(alphas[k], stepRatio)) ||
                     !sameBits(log2[k], kernelLog2(alphas[k]));
      EXPECT_EQ(differing, 0) << simdTargetName(target) << " step ratio " << stepRatio;
    }
  }
  forceSimdTarget(0);
}

// ---- The empty-space jump: blockExit and firstSampleAfter's quotient.
constexpr int kJumpGrids = 60;             // random grids
constexpr int kJumpsPerGrid = 200;         // random rays in each
constexpr int kMaxBlocksPerAxis = 8;       // grids of 1 .. this many blocks per axis
constexpr int kMaxBlockSize = 16;          // texels per block side, 1 .. this
constexpr double kBorderBlockShare = 0.3;  // blocks on the grid's first or last layer per axis

// A random grid (its flags play no part in the exit) and rays through its blocks: directions
// with zero, signed-zero, tiny, huge and ordinary components, so that every face, the far faces
// of the border blocks and quotients outside the int range all occur.
struct JumpCases {
  EmptySpaceGrid grid;
  std::vector<ivec3> blocks;
  std::vector<vec3> uO, uD;
  std::vector<Real> tStart;
  Real dt = 1;
  explicit JumpCases(std::mt19937& rng) {
    std::uniform_int_distribution<int> count(1, kMaxBlocksPerAxis), size(1, kMaxBlockSize);
    grid.blockSize = size(rng);
    grid.invBlockSize = Real(1) / Real(grid.blockSize);
    grid.blocks = ivec3(count(rng), count(rng), count(rng));
    std::uniform_real_distribution<double> unit(0.0, 1.0), start(-50.0, 50.0), step(0.05, 2.0);
    std::uniform_int_distribution<int> kind(0, 5);
    dt = Real(step(rng));
    auto component = [&]() {
      const double sign = unit(rng) < 0.5 ? -1.0 : 1.0;
      switch (kind(rng)) {
        case 0:
          return Real(0);
        case 1:
          return Real(-0.0);
        case 2:
          return Real(sign * 1e-30);
        case 3:
          return Real(sign * 1e6 * unit(rng));
        default:
          return Real(sign * (0.01 + 2.0 * unit(rng)));
      }
    };
    for (int k = 0; k < kJumpsPerGrid; ++k) {
      ivec3 b;
      for (int a = 0; a < 3; ++a) {
        const int last = grid.blocks[a] - 1;
        b[a] = unit(rng) < kBorderBlockShare ? (unit(rng) < 0.5 ? 0 : last)
                                             : std::uniform_int_distribution<int>(0, last)(rng);
      }
      blocks.push_back(b);
      // A point in the block, up to one texel outside it (a sample's block is its floor).
      uO.push_back((vec3(b) + vec3(unit(rng), unit(rng), unit(rng))) * Real(grid.blockSize) +
                   vec3(unit(rng), unit(rng), unit(rng)) * Real(2) - Real(1));
      uD.push_back(vec3(component(), component(), component()));
      tStart.push_back(Real(start(rng)));
    }
  }
};

// firstSampleAfter's quotient in the int range, where the scalar conversion is defined.
bool quotientConverts(Real tWorld, Real tStart, Real dt) {
  const Real q = std::ceil((tWorld - tStart) / dt);
  return q >= Real(-2147483648.0) && q < Real(2147483648.0);
}

TEST(SimdLaneKernels, TheEmptySpaceJumpMatchesTheScalarKernelsBitForBit) {
  for (int64_t target : simdTargets()) {
    forceSimdTarget(target);
    std::mt19937 rng(53);
    int compared = 0, exits = 0, afters = 0, convertFlags = 0, farFaces = 0, outsideInt = 0;
    for (int gi = 0; gi < kJumpGrids; ++gi) {
      const JumpCases c(rng);
      const LaneJumpResults lanes = laneJumpsForTest(c.grid, c.blocks, c.uO, c.uD, c.tStart, c.dt);
      for (size_t k = 0; k < c.blocks.size(); ++k) {
        ++compared;
        const Real exit = blockExit(c.grid, c.blocks[k], c.uO[k], c.uD[k]);
        const bool converts = quotientConverts(exit, c.tStart[k], c.dt);
        exits += !sameBits(lanes.exit[k], exit);
        convertFlags += bool(lanes.converts[k]) != converts;
        if (converts && lanes.converts[k])
          afters += lanes.sampleAfter[k] != firstSampleAfter(exit, c.tStart[k], c.dt);
        farFaces += exit == kFarBlockFace;
        outsideInt += !converts;
      }
    }
    const std::string label = simdTargetName(target);
    EXPECT_EQ(exits, 0) << label << ": blockExit differs";
    EXPECT_EQ(convertFlags, 0) << label << ": the int-range test differs";
    EXPECT_EQ(afters, 0) << label << ": firstSampleAfter differs";
    // The far faces and the scalar fallback are exercised, and most cases convert in lanes.
    EXPECT_GT(farFaces, compared / 50) << label;
    EXPECT_GT(outsideInt, compared / 50) << label;
    EXPECT_GT(compared - outsideInt, compared / 2) << label;
  }
  forceSimdTarget(0);
}

// The int-range test at its bounds: quotients of exactly 2^31 (outside), 2^31 - 128 (the
// largest float below it), -2^31 (inside) and -2^31 - 256 (outside), each through the +x face of
// a block 16 texels wide (exit 2^31 or 0) on a ray along x.
TEST(SimdLaneKernels, TheJumpsIntRangeTestHoldsAtItsBounds) {
  constexpr Real kTwo31 = Real(2147483648.0);
  EmptySpaceGrid g;
  g.blockSize = 16;
  g.invBlockSize = Real(1) / Real(16);
  g.blocks = ivec3(2, 1, 1);
  const vec3 alongX(std::ldexp(Real(1), -27), 0, 0);  // 16 / 2^-27 = 2^31: exact
  const std::vector<ivec3> blocks(4, ivec3(0));
  const std::vector<vec3> uO = {vec3(0), vec3(0), vec3(16, 0, 0), vec3(16, 0, 0)};
  const std::vector<vec3> uD = {alongX, alongX, vec3(1, 0, 0), vec3(1, 0, 0)};
  const std::vector<Real> tStart = {0, 128, kTwo31, kTwo31 + 256};
  const std::vector<bool> inside = {false, true, true, false};
  for (int64_t target : simdTargets()) {
    forceSimdTarget(target);
    const LaneJumpResults lanes = laneJumpsForTest(g, blocks, uO, uD, tStart, 1);
    for (size_t k = 0; k < blocks.size(); ++k) {
      const Real exit = blockExit(g, blocks[k], uO[k], uD[k]);
      ASSERT_EQ(quotientConverts(exit, tStart[k], 1), inside[k]) << "case " << k;
      EXPECT_EQ(bool(lanes.converts[k]), inside[k]) << simdTargetName(target) << " case " << k;
      if (inside[k])
        EXPECT_EQ(lanes.sampleAfter[k], firstSampleAfter(exit, tStart[k], 1))
            << simdTargetName(target) << " case " << k;
    }
  }
  forceSimdTarget(0);
}

// The cases tell the faces apart: an exit through the face behind the ray (lo for uD > 0, hi for
// uD < 0) differs from blockExit on most rays that leave through a near face.
TEST(SimdLaneKernels, AnExitThroughTheWrongFaceIsCaught) {
  std::mt19937 rng(53);
  int differing = 0, compared = 0;
  for (int gi = 0; gi < kJumpGrids; ++gi) {
    const JumpCases c(rng);
    for (size_t k = 0; k < c.blocks.size(); ++k) {
      const Real exit = blockExit(c.grid, c.blocks[k], c.uO[k], c.uD[k]);
      if (exit == kFarBlockFace) continue;
      // blockExit with each axis's faces swapped.
      Real wrong = kFarBlockFace;
      for (int a = 0; a < 3; ++a) {
        const ivec3 b = c.blocks[k];
        const Real lo = b[a] == 0 ? -kFarBlockFace : Real(b[a] * c.grid.blockSize);
        const Real hi =
            b[a] == c.grid.blocks[a] - 1 ? kFarBlockFace : Real((b[a] + 1) * c.grid.blockSize);
        if (c.uD[k][a] > 0) wrong = std::min(wrong, (lo - c.uO[k][a]) / c.uD[k][a]);
        if (c.uD[k][a] < 0) wrong = std::min(wrong, (hi - c.uO[k][a]) / c.uD[k][a]);
      }
      ++compared;
      differing += !sameBits(wrong, exit);
    }
  }
  EXPECT_GT(differing, compared * 9 / 10);
}

}  // namespace
}  // namespace vs::test
