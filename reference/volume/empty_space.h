// @brief Empty-space skipping: a coarse grid of blocks marked empty when no lookup inside them
// can return a non-zero transfer-function alpha. Skipping such a block changes no pixel: a
// sample with alpha 0 composites nothing, so images are bitwise identical with skipping off.
#pragma once

#include <cstdint>
#include <vector>

#include "kernels/common.h"
#include "volume/transfer_function.h"
#include "volume/volume.h"

namespace vs {

// Each block's value range over its widened texels [kB - 1, (k+1)B + 1] (the footprint below):
// the one pass over the volume that a grid's build takes, kept in the grid (EmptySpaceGrid::
// ranges) so that another grid over the same blocks (buildBelowTauGrid) costs O(blocks), not
// O(voxels).
struct BlockRanges {
  int blockSize = 8;
  ivec3 blocks{0};
  std::vector<float> lo, hi;  // per block, in the grid's order
  bool valid() const { return !lo.empty(); }
};

struct EmptySpaceGrid {
  int blockSize = 8;                      // texels per block side
  Real invBlockSize = Real(1) / Real(8);  // exact for a power of two
  ivec3 blocks{0};
  std::vector<uint8_t> empty;  // 1: every lookup in the block has alpha 0
  // `empty` as 32-bit words, which the SIMD march gathers (hasWords: filled with `empty`).
  std::vector<int32_t> emptyWords;
  BlockRanges ranges;  // what the flags were marked from (empty in a grid built by hand)

  bool valid() const { return !empty.empty(); }
  // Block of continuous texel coordinate u (texel centres at integers), clamped to the grid.
  __attribute__((always_inline)) ivec3 blockOf(vec3 u) const {
    ivec3 b = ivec3(glm::floor(u * invBlockSize));
    return glm::clamp(b, ivec3(0), blocks - 1);
  }
  __attribute__((always_inline)) bool isEmpty(ivec3 b) const {
    return empty[size_t(b.x) + size_t(blocks.x) * (size_t(b.y) + size_t(blocks.y) * b.z)] != 0;
  }
  size_t emptyCount() const;
  bool hasWords() const { return emptyWords.size() == empty.size(); }
};

// Each block's widened value range (one pass over the volume).
BlockRanges blockRangesOf(const Volume& volume, int blockSize = 8);

// A block covering texel coordinates [kB, (k+1)B) is empty when the transfer-function alpha is
// 0 over the value range of texels [kB - 1, (k+1)B + 1]: that is the trilinear footprint of
// the block widened by one texel, so a sample whose position rounding puts it up to one texel
// outside the block still reads only texels that were checked.
EmptySpaceGrid buildEmptySpaceGrid(const Volume& volume, const TransferTable& table,
                                   int blockSize = 8);
EmptySpaceGrid buildEmptySpaceGrid(const BlockRanges& ranges, const TransferTable& table);

// The same blocks marked when no trilinear sample of their widened texels reaches `tau`
// (sampleUpperBound: the texels' maximum plus the interpolation's float overshoot, below tau),
// and with `alphaZeroToo` also only where the alpha is 0: the blocks the light rays that test
// intensity against tau may jump (FeelerSetup::thresholdSkip).
EmptySpaceGrid buildBelowTauGrid(const Volume& volume, const TransferTable& table, Real tau,
                                 bool alphaZeroToo, int blockSize = 8);
EmptySpaceGrid buildBelowTauGrid(const BlockRanges& ranges, const TransferTable& table, Real tau,
                                 bool alphaZeroToo);

}  // namespace vs
