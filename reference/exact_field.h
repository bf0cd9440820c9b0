// @brief The renderer's model in double precision for the exact integrators: the trilinear
// field at a continuous texel coordinate and the transfer table with linear filtering, the
// same conventions as common.h (texel centres at integers, clamp-to-edge).
#pragma once

#include <algorithm>
#include <cmath>

#include "common.h"

namespace vs {

inline double fieldAtTexel(const VolumeTexture& tex, glm::dvec3 u) {
  glm::dvec3 b = glm::floor(u), f = u - b;
  const int x0 = int(b.x), y0 = int(b.y), z0 = int(b.z);
  auto t = [&](int x, int y, int z) {
    x = std::clamp(x, 0, tex.dims.x - 1);
    y = std::clamp(y, 0, tex.dims.y - 1);
    z = std::clamp(z, 0, tex.dims.z - 1);
    return double(tex.texels[int64_t(x) + int64_t(y) * tex.strideY + int64_t(z) * tex.strideZ]);
  };
  auto l = [](double a, double c, double w) { return a + w * (c - a); };
  double c00 = l(t(x0, y0, z0), t(x0 + 1, y0, z0), f.x);
  double c10 = l(t(x0, y0 + 1, z0), t(x0 + 1, y0 + 1, z0), f.x);
  double c01 = l(t(x0, y0, z0 + 1), t(x0 + 1, y0, z0 + 1), f.x);
  double c11 = l(t(x0, y0 + 1, z0 + 1), t(x0 + 1, y0 + 1, z0 + 1), f.x);
  return l(l(c00, c10, f.y), l(c01, c11, f.y), f.z);
}

inline glm::dvec4 transferAt(const TransferTexture& tf, double intensity) {
  double u = intensity * double(tf.size) - 0.5, b = std::floor(u), w = u - b;
  int j0 = std::clamp(int(b), 0, tf.size - 1), j1 = std::clamp(int(b) + 1, 0, tf.size - 1);
  glm::dvec4 a(tf.texels[j0]), c(tf.texels[j1]);
  return a + w * (c - a);
}

}  // namespace vs
