// @brief The per-sample math of the raycaster: texture sampling, transfer function, opacity
// correction, gradient, Phong shading and compositing.
//
// Written as its GLSL twin will be (shaders/common.glsl): same names, same operation order, no
// fused multiply-add (the build passes -ffp-contract=off), lerp spelled out as a + t * (b - a).
// Everything here is header-only so the compiler can inline it into the march loop.
#pragma once

#include <algorithm>
#include <cmath>

#include "real.h"

// The march loop's kernels must inline into it whatever else the caller instantiates (the
// renderer compiles one loop per technique); GCC's heuristics alone stop doing so.
#define VS_INLINE inline __attribute__((always_inline))

namespace vs {

// A 3D float texture: x fastest, sampled with the texel-centre convention and clamp-to-edge.
struct VolumeTexture {
  const float* texels = nullptr;
  ivec3 dims{0};
  vec3 size{0};  // dims as Real
  int64_t strideY = 0, strideZ = 0;
};

// A 1D RGBA float texture.
struct TransferTexture {
  const glm::vec4* texels = nullptr;
  int size = 0;
};

VS_INLINE Real lerp(Real a, Real b, Real t) { return a + t * (b - a); }
VS_INLINE vec4 lerp(vec4 a, vec4 b, Real t) { return a + t * (b - a); }

VS_INLINE Real texelFetch(const VolumeTexture& tex, int x, int y, int z) {
  return Real(tex.texels[int64_t(x) + int64_t(y) * tex.strideY + int64_t(z) * tex.strideZ]);
}

// Trilinear interpolation at `texCoord` in [0,1]^3; texel (i,j,k) sits at ((i,j,k)+0.5)/dims.
// Outside the box the edge texels repeat (GL_CLAMP_TO_EDGE).
VS_INLINE Real sampleVolume(const VolumeTexture& tex, vec3 texCoord) {
  // Step 1: continuous texel coordinate, texel centres at integers.
  vec3 u = texCoord * tex.size - Real(0.5);
  vec3 base = glm::floor(u);
  vec3 f = u - base;
  int x0 = int(base.x), y0 = int(base.y), z0 = int(base.z);
  // Step 2: clamp the 2x2x2 footprint to the texture.
  int x1 = std::clamp(x0 + 1, 0, tex.dims.x - 1), y1 = std::clamp(y0 + 1, 0, tex.dims.y - 1),
      z1 = std::clamp(z0 + 1, 0, tex.dims.z - 1);
  x0 = std::clamp(x0, 0, tex.dims.x - 1);
  y0 = std::clamp(y0, 0, tex.dims.y - 1);
  z0 = std::clamp(z0, 0, tex.dims.z - 1);
  // Step 3: lerp along x, then y, then z.
  Real c00 = lerp(texelFetch(tex, x0, y0, z0), texelFetch(tex, x1, y0, z0), f.x);
  Real c10 = lerp(texelFetch(tex, x0, y1, z0), texelFetch(tex, x1, y1, z0), f.x);
  Real c01 = lerp(texelFetch(tex, x0, y0, z1), texelFetch(tex, x1, y0, z1), f.x);
  Real c11 = lerp(texelFetch(tex, x0, y1, z1), texelFetch(tex, x1, y1, z1), f.x);
  Real c0 = lerp(c00, c10, f.y);
  Real c1 = lerp(c01, c11, f.y);
  return lerp(c0, c1, f.z);
}

// Linear filtering between table entries at entry centres, clamp-to-edge: a GL 1D texture.
VS_INLINE vec4 sampleTransfer(const TransferTexture& tf, Real intensity) {
  Real u = intensity * Real(tf.size) - Real(0.5);
  Real base = std::floor(u);
  Real f = u - base;
  int j0 = std::clamp(int(base), 0, tf.size - 1);
  int j1 = std::clamp(int(base) + 1, 0, tf.size - 1);
  return lerp(vec4(tf.texels[j0]), vec4(tf.texels[j1]), f);
}

// Opacity correction for a step of `stepRatio` reference steps: 1 - (1 - alpha)^stepRatio,
// written with exp2/log2 as the shader's pow is. Exact for alpha = 1 (log2(0) = -inf).
VS_INLINE Real correctOpacity(Real alpha, Real stepRatio) {
  return Real(1) - std::exp2(stepRatio * std::log2(Real(1) - alpha));
}

// Gradient of the interpolated field by central differences one texel apart, in intensity per
// world unit: g.x = (f(u + e_x) - f(u - e_x)) / (2 * spacing.x), f trilinear. The six shifted
// samples share the fractional weights of u and read one 4x4x4 footprint (32 distinct texels),
// which is what the shader fetches too; this equals six independent sampleVolume() calls up to
// the rounding of the shifted coordinates (a few ulp).
VS_INLINE vec3 gradientWorld(const VolumeTexture& tex, vec3 texCoord, vec3 spacingWorld) {
  vec3 u = texCoord * tex.size - Real(0.5);
  vec3 base = glm::floor(u);
  vec3 f = u - base;
  // Step 1: clamped texel offsets of the footprint, base - 1 .. base + 2 on each axis.
  int64_t ox[4], oy[4], oz[4];
  for (int k = 0; k < 4; ++k) {
    ox[k] = std::clamp(int(base.x) - 1 + k, 0, tex.dims.x - 1);
    oy[k] = std::clamp(int(base.y) - 1 + k, 0, tex.dims.y - 1) * tex.strideY;
    oz[k] = std::clamp(int(base.z) - 1 + k, 0, tex.dims.z - 1) * tex.strideZ;
  }
  // Step 2: trilinear interpolation of the 2x2x2 cell with corner (i,j,k) of the footprint,
  // lerping along x, then y, then z, as sampleVolume does.
  auto texel = [&](int i, int j, int k) __attribute__((always_inline)) {
    return Real(tex.texels[ox[i] + oy[j] + oz[k]]);
  };
  auto cell = [&](int i, int j, int k) __attribute__((always_inline)) {
    Real c00 = lerp(texel(i, j, k), texel(i + 1, j, k), f.x);
    Real c10 = lerp(texel(i, j + 1, k), texel(i + 1, j + 1, k), f.x);
    Real c01 = lerp(texel(i, j, k + 1), texel(i + 1, j, k + 1), f.x);
    Real c11 = lerp(texel(i, j + 1, k + 1), texel(i + 1, j + 1, k + 1), f.x);
    return lerp(lerp(c00, c10, f.y), lerp(c01, c11, f.y), f.z);
  };
  // Step 3: central differences.
  vec3 g(cell(2, 1, 1) - cell(0, 1, 1), cell(1, 2, 1) - cell(1, 0, 1),
         cell(1, 1, 2) - cell(1, 1, 0));
  return g / (Real(2) * spacingWorld);
}

struct PhongParams {
  Real ambient, diffuse, specular, shininess;
  bool enabled;
};

// Below this gradient magnitude (intensity per world unit) a sample has no usable normal: it
// is lit as if facing the light and gets no highlight, so homogeneous regions do not go dark.
constexpr Real kMinGradientMagnitude = Real(1e-4);

// Phong: ambient is never shadowed; `shadow` in [0,1] scales diffuse and specular.
VS_INLINE vec3 shadePhong(const PhongParams& p, vec3 albedo, vec3 gradient, vec3 toLight,
                          vec3 toEye, vec3 lightRadiance, Real shadow) {
  if (!p.enabled) return albedo;
  Real len = glm::length(gradient);
  Real nDotL = Real(1), rDotV = Real(0);
  if (len > kMinGradientMagnitude) {
    // The normal points out of dense material, against the gradient.
    vec3 n = -gradient / len;
    nDotL = std::max(glm::dot(n, toLight), Real(0));
    vec3 r = Real(2) * glm::dot(n, toLight) * n - toLight;
    rDotV = std::max(glm::dot(r, toEye), Real(0));
  }
  vec3 ambient = p.ambient * albedo;
  vec3 diffuse = p.diffuse * nDotL * albedo;
  // pow() only where it can be non-zero: it is the dearest call in the loop.
  Real highlight =
      p.specular > 0 && (rDotV > 0 || p.shininess == 0) ? std::pow(rDotV, p.shininess) : Real(0);
  vec3 specular = vec3(p.specular * highlight);
  return ambient + shadow * (diffuse + specular) * lightRadiance;
}

// Front-to-back compositing of premultiplied colour: dst += (1 - dst.a) * alpha * (color, 1).
VS_INLINE void compositeFrontToBack(vec4& dst, vec3 color, Real alpha) {
  Real w = (Real(1) - dst.a) * alpha;
  dst += vec4(w * color, w);
}

// Slab test of a ray against an axis-aligned box; returns false when it misses. tNear may be
// negative when the origin is inside. Axis-parallel rays use a huge reciprocal, not inf, so no
// 0 * inf NaN can arise.
VS_INLINE bool intersectBox(vec3 origin, vec3 dir, vec3 boxMin, vec3 boxMax, Real& tNear,
                            Real& tFar) {
  vec3 inv;
  for (int a = 0; a < 3; ++a)
    inv[a] = std::abs(dir[a]) > Real(1e-20) ? Real(1) / dir[a] : std::copysign(Real(1e20), dir[a]);
  vec3 t0 = (boxMin - origin) * inv, t1 = (boxMax - origin) * inv;
  vec3 tMin = glm::min(t0, t1), tMax = glm::max(t0, t1);
  tNear = std::max(std::max(tMin.x, tMin.y), tMin.z);
  tFar = std::min(std::min(tMax.x, tMax.y), tMax.z);
  return tFar > tNear && tFar > Real(0);
}

}  // namespace vs
