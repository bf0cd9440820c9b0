// @brief The renderer's model in double precision for the exact integrators: the trilinear
// field at a continuous texel coordinate, the field along a ray inside one texel cell as an
// exact cubic, and the transfer table with linear filtering together with the intensities where
// its slope changes (so an integrand is smooth between them). Same conventions as common.h
// (texel centres at integers, clamp-to-edge).
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "kernels/common.h"

namespace vs {

inline double fieldAtTexel(const VolumeTexture& tex, glm::dvec3 u) {
  glm::dvec3 b = glm::floor(u), f = u - b;
  const int x0 = int(b.x), y0 = int(b.y), z0 = int(b.z);
  auto t = [&](int x, int y, int z) {
    x = std::clamp(x, tex.lo.x, tex.hi.x);
    y = std::clamp(y, tex.lo.y, tex.hi.y);
    z = std::clamp(z, tex.lo.z, tex.hi.z);
    return double(texelFetch(tex, x, y, z));
  };
  auto l = [](double a, double c, double w) { return a + w * (c - a); };
  double c00 = l(t(x0, y0, z0), t(x0 + 1, y0, z0), f.x);
  double c10 = l(t(x0, y0 + 1, z0), t(x0 + 1, y0 + 1, z0), f.x);
  double c01 = l(t(x0, y0, z0 + 1), t(x0 + 1, y0, z0 + 1), f.x);
  double c11 = l(t(x0, y0 + 1, z0 + 1), t(x0 + 1, y0 + 1, z0 + 1), f.x);
  return l(l(c00, c10, f.y), l(c01, c11, f.y), f.z);
}

inline glm::dvec4 transferAt(const TransferTexture& tf, double intensity) {
  double u = intensity * double(tf.size - 1), b = std::floor(u), w = u - b;
  int j0 = std::clamp(int(b), 0, tf.size - 1), j1 = std::clamp(int(b) + 1, 0, tf.size - 1);
  glm::dvec4 a(tf.texels[j0]), c(tf.texels[j1]);
  return a + w * (c - a);
}

inline double alphaAt(const TransferTexture& tf, double intensity) {
  double u = intensity * double(tf.size - 1), b = std::floor(u), w = u - b;
  int j0 = std::clamp(int(b), 0, tf.size - 1), j1 = std::clamp(int(b) + 1, 0, tf.size - 1);
  double a = tf.texels[j0].a, c = tf.texels[j1].a;
  return std::clamp(a + w * (c - a), 0.0, 1.0);
}

// c[0] + c[1] x + c[2] x^2 + c[3] x^3.
struct Cubic {
  double c[4] = {0, 0, 0, 0};
  double operator()(double x) const { return c[0] + x * (c[1] + x * (c[2] + x * c[3])); }
  double derivative(double x) const { return c[1] + x * (2 * c[2] + x * 3 * c[3]); }
};

// The trilinear field along u(x) = uA + x * (uB - uA), x in [0, 1], a run inside the texel cell
// with lower corner `cell`: the product of three linear weights expanded exactly (rounding only),
// from the cell's 8 texels; no field evaluations.
inline Cubic cellCubic(const VolumeTexture& tex, ivec3 cell, glm::dvec3 uA, glm::dvec3 uB) {
  auto t = [&](int i, int j, int k) {
    int x = std::clamp(cell.x + i, tex.lo.x, tex.hi.x),
        y = std::clamp(cell.y + j, tex.lo.y, tex.hi.y),
        z = std::clamp(cell.z + k, tex.lo.z, tex.hi.z);
    return double(texelFetch(tex, x, y, z));
  };
  const glm::dvec3 p = uA - glm::dvec3(cell), d = uB - uA;  // local weight = p + x d per axis
  // Along x: e_jk(x) = c0jk + X (c1jk - c0jk), linear in x.
  double e[2][2][2];  // [j][k][power]
  for (int j = 0; j < 2; ++j)
    for (int k = 0; k < 2; ++k) {
      double c0 = t(0, j, k), dc = t(1, j, k) - c0;
      e[j][k][0] = c0 + p.x * dc;
      e[j][k][1] = d.x * dc;
    }
  // Along y: g_k = e_0k + Y (e_1k - e_0k), quadratic.
  double g[2][3];
  for (int k = 0; k < 2; ++k) {
    double a0 = e[1][k][0] - e[0][k][0], a1 = e[1][k][1] - e[0][k][1];
    g[k][0] = e[0][k][0] + p.y * a0;
    g[k][1] = e[0][k][1] + p.y * a1 + d.y * a0;
    g[k][2] = d.y * a1;
  }
  // Along z: f = g_0 + Z (g_1 - g_0), cubic.
  Cubic q;
  double h[3] = {g[1][0] - g[0][0], g[1][1] - g[0][1], g[1][2] - g[0][2]};
  q.c[0] = g[0][0] + p.z * h[0];
  q.c[1] = g[0][1] + p.z * h[1] + d.z * h[0];
  q.c[2] = g[0][2] + p.z * h[2] + d.z * h[1];
  q.c[3] = d.z * h[2];
  return q;
}

// Where the table's filtered function changes slope. Between two consecutive kinks it is
// linear in intensity, so alpha, sigma and colour are smooth along a monotone run of the field.
struct TransferKinks {
  std::vector<double> alpha;  // kinks of alpha alone (light paths)
  std::vector<double> rgba;   // kinks of any channel (the primary integral)
};

// A slope change below this (per table entry) is float rounding of a linear resampling (6e-8
// relative per entry); not splitting there costs the quadrature nothing its estimate misses.
constexpr double kKinkSlope = 1e-6;

inline TransferKinks findTransferKinks(const TransferTexture& tf) {
  TransferKinks k;
  const int n = tf.size;
  for (int j = 0; j < n; ++j) {
    bool alphaKink = false, anyKink = false;
    for (int c = 0; c < 4; ++c) {
      double left = j > 0 ? double(tf.texels[j][c]) - double(tf.texels[j - 1][c]) : 0.0;
      double right = j + 1 < n ? double(tf.texels[j + 1][c]) - double(tf.texels[j][c]) : 0.0;
      bool kink = std::abs(right - left) > kKinkSlope;
      anyKink |= kink;
      if (c == 3) alphaKink = kink;
    }
    const double at = j / double(n - 1);  // entry j's intensity: where linear filtering bends
    if (alphaKink) k.alpha.push_back(at);
    if (anyKink) k.rgba.push_back(at);
  }
  return k;
}

}  // namespace vs
