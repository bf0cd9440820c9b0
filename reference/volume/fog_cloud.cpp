// The procedural fog (see fog_cloud.h).
#include "volume/fog_cloud.h"

#include <array>
#include <cmath>

namespace vs {
namespace {

constexpr double kPeakDensity = 0.8;
constexpr double kRegionStart = 0.15;         // the puffs' sub-box starts at 15% of each axis
constexpr double kPuffRadiusFraction = 0.35;  // of the sub-box's smallest side
constexpr double kGrainAmplitude = 0.25;      // the per-voxel grain's share of the density

// A 32-bit integer hash (lowbias32), mapped to [0, 1).
double hashUnit(uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return double(x) / 4294967296.0;
}

struct Puff {
  glm::dvec3 centre;
  double radius;
};

std::array<Puff, kFogPuffs> puffs(ivec3 dims, uint32_t seed) {
  const glm::dvec3 lo = glm::dvec3(dims) * kRegionStart;
  const glm::dvec3 size = glm::dvec3(dims) * kFogRegionFraction;
  const double side = std::min({size.x, size.y, size.z});
  std::array<Puff, kFogPuffs> out;
  for (int k = 0; k < kFogPuffs; ++k) {
    const uint32_t base = seed * 7919u + uint32_t(k) * 31u;
    const double r = side * kPuffRadiusFraction * (0.5 + 0.5 * hashUnit(base + 3u));
    glm::dvec3 c;
    for (int a = 0; a < 3; ++a) c[a] = lo[a] + r + (size[a] - 2 * r) * hashUnit(base + uint32_t(a));
    out[size_t(k)] = {c, r};
  }
  return out;
}

}  // namespace

RawGrid makeFogCloud(ivec3 dims, uint32_t seed) {
  RawGrid g;
  g.dims = dims;
  g.type = VoxelType::Float32;
  g.values.assign(size_t(dims.x) * size_t(dims.y) * size_t(dims.z), 0.0f);
  const auto ps = puffs(dims, seed);
  size_t i = 0;
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y)
      for (int x = 0; x < dims.x; ++x, ++i) {
        const glm::dvec3 p = glm::dvec3(x, y, z) + 0.5;
        double d = 0;
        for (const Puff& f : ps) {
          const double t = 1.0 - glm::length(p - f.centre) / f.radius;
          if (t > 0) d = std::max(d, t * t);
        }
        if (d == 0) continue;
        const double grain = hashUnit(seed ^ uint32_t(i * 2654435761u));
        g.values[i] = float(kPeakDensity * d * (1.0 - kGrainAmplitude + kGrainAmplitude * grain));
      }
  return g;
}

}  // namespace vs
