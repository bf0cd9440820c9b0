// @brief The per-sample math of the raycaster: texture sampling, transfer function, opacity
// correction, gradient, the shading models (Phong, emission-absorption, single scattering) and
// compositing.
//
// Written as its GLSL twin will be (shaders/common.glsl): same names, same operation order, no
// fused multiply-add (the build passes -ffp-contract=off), lerp spelled out as a + t * (b - a).
// Everything here is header-only so the compiler can inline it into the march loop.
#pragma once

#include <algorithm>
#include <cmath>

#include "kernels/real.h"
#include "kernels/transcendental.h"

// The march loop's kernels must inline into it whatever else the caller instantiates (the
// renderer compiles one loop per technique); GCC's heuristics alone stop doing so.
#define VS_INLINE inline __attribute__((always_inline))

namespace vs {

// A 3D float texture: x fastest, sampled with the texel-centre convention and clamp-to-edge.
// It may store only a window of its texels (a volume cropped to its content,
// reference/volume/volume_crop.h): texel coordinates are those of the whole `dims`, and an index
// clamps into the window [lo, hi], whose border holds what the whole texture holds beyond it.
struct VolumeTexture {
  const float* texels = nullptr;     // the window's first texel
  ivec3 dims{0};                     // the whole texture
  vec3 size{0};                      // dims as Real
  int64_t strideY = 0, strideZ = 0;  // of the window
  ivec3 lo{0}, hi{0};                // the window, whole-texture indices; [0, dims - 1] uncropped
  int64_t origin = 0;                // lo.x + lo.y strideY + lo.z strideZ
};

// A texture of `dims` texels storing the window lo .. lo + windowDims - 1 (the whole of it
// when lo is 0 and windowDims is dims).
inline VolumeTexture makeVolumeTexture(const float* texels, ivec3 dims, ivec3 lo,
                                       ivec3 windowDims) {
  VolumeTexture t;
  t.texels = texels;
  t.dims = dims;
  t.size = vec3(dims);
  t.strideY = windowDims.x;
  t.strideZ = int64_t(windowDims.x) * windowDims.y;
  t.lo = lo;
  t.hi = lo + windowDims - 1;
  t.origin = int64_t(lo.x) + int64_t(lo.y) * t.strideY + int64_t(lo.z) * t.strideZ;
  return t;
}
inline VolumeTexture makeVolumeTexture(const float* texels, ivec3 dims) {
  return makeVolumeTexture(texels, dims, ivec3(0), dims);
}

// A 1D RGBA float texture.
struct TransferTexture {
  const glm::vec4* texels = nullptr;
  int size = 0;
};

VS_INLINE Real lerp(Real a, Real b, Real t) { return a + t * (b - a); }
VS_INLINE vec4 lerp(vec4 a, vec4 b, Real t) { return a + t * (b - a); }

// Texel (x, y, z) of the whole texture, inside the window [lo, hi].
VS_INLINE Real texelFetch(const VolumeTexture& tex, int x, int y, int z) {
  return Real(
      tex.texels[int64_t(x) + int64_t(y) * tex.strideY + int64_t(z) * tex.strideZ - tex.origin]);
}

// Trilinear interpolation at `texCoord` in [0,1]^3; texel (i,j,k) sits at ((i,j,k)+0.5)/dims.
// Outside the box the edge texels repeat (GL_CLAMP_TO_EDGE).
VS_INLINE Real sampleVolume(const VolumeTexture& tex, vec3 texCoord) {
  // Step 1: continuous texel coordinate, texel centres at integers.
  vec3 u = texCoord * tex.size - Real(0.5);
  vec3 base = glm::floor(u);
  vec3 f = u - base;
  int x0 = int(base.x), y0 = int(base.y), z0 = int(base.z);
  // Step 2: clamp the 2x2x2 footprint to the texture (its stored window).
  int x1 = std::clamp(x0 + 1, tex.lo.x, tex.hi.x), y1 = std::clamp(y0 + 1, tex.lo.y, tex.hi.y),
      z1 = std::clamp(z0 + 1, tex.lo.z, tex.hi.z);
  x0 = std::clamp(x0, tex.lo.x, tex.hi.x);
  y0 = std::clamp(y0, tex.lo.y, tex.hi.y);
  z0 = std::clamp(z0, tex.lo.z, tex.hi.z);
  // Step 3: lerp along x, then y, then z.
  Real c00 = lerp(texelFetch(tex, x0, y0, z0), texelFetch(tex, x1, y0, z0), f.x);
  Real c10 = lerp(texelFetch(tex, x0, y1, z0), texelFetch(tex, x1, y1, z0), f.x);
  Real c01 = lerp(texelFetch(tex, x0, y0, z1), texelFetch(tex, x1, y0, z1), f.x);
  Real c11 = lerp(texelFetch(tex, x0, y1, z1), texelFetch(tex, x1, y1, z1), f.x);
  Real c0 = lerp(c00, c10, f.y);
  Real c1 = lerp(c01, c11, f.y);
  return lerp(c0, c1, f.z);
}

// Linear filtering between table entries, entry j at intensity j / (size - 1), clamp-to-edge:
// a GL 1D texture read at (intensity (size - 1) + 0.5) / size. A key on the entry grid (0 and
// 1 always) is returned exactly: u is then an integer and f = 0.
VS_INLINE vec4 sampleTransfer(const TransferTexture& tf, Real intensity) {
  Real u = intensity * Real(tf.size - 1);
  Real base = std::floor(u);
  Real f = u - base;
  int j0 = std::clamp(int(base), 0, tf.size - 1);
  int j1 = std::clamp(int(base) + 1, 0, tf.size - 1);
  return lerp(vec4(tf.texels[j0]), vec4(tf.texels[j1]), f);
}

// A 2D RGBA float texture of size x size: the pre-integrated table (preintegrated_table.h),
// entry (j, k) at j + k size.
struct PreintTexture {
  const glm::vec4* texels = nullptr;
  int size = 0;
};

// Bilinear filtering of the pre-integrated table at (front, back), each axis as sampleTransfer
// reads the 1D table; lerp along front, then back. Entries on the grid are returned exactly.
VS_INLINE vec4 samplePreintegrated(const PreintTexture& tf, Real front, Real back) {
  Real u = front * Real(tf.size - 1), v = back * Real(tf.size - 1);
  Real bu = std::floor(u), bv = std::floor(v);
  Real fu = u - bu, fv = v - bv;
  int i0 = std::clamp(int(bu), 0, tf.size - 1), i1 = std::clamp(int(bu) + 1, 0, tf.size - 1);
  int k0 = std::clamp(int(bv), 0, tf.size - 1), k1 = std::clamp(int(bv) + 1, 0, tf.size - 1);
  auto at = [&](int i, int k) __attribute__((always_inline)) {
    return vec4(tf.texels[int64_t(i) + int64_t(k) * tf.size]);
  };
  return lerp(lerp(at(i0, k0), at(i1, k0), fu), lerp(at(i0, k1), at(i1, k1), fu), fv);
}

// Where 1 - x or 1 - 2^y would round the low bits of a small x or y away (float keeps 24 bits
// of 1 - x, so 1 - x == 1 for x below 6e-8), the two functions below switch to their series.
// Elsewhere they call the project's own exp2/log2 (transcendental.h), bound 2 ulp each.
constexpr Real kSeriesBelow = Real(1) / Real(16);
constexpr Real kLn2 = Real(0.693147180559945309);
constexpr Real kLog2e = Real(1.44269504088896341);
// Series coefficients 1/k and 1/k! (1/2 and 1/4 are exact in binary and written inline).
constexpr Real kInv3 = Real(1) / Real(3), kInv5 = Real(1) / Real(5), kInv6 = Real(1) / Real(6);
constexpr Real kInv24 = Real(1) / Real(24), kInv120 = Real(1) / Real(120),
               kInv720 = Real(1) / Real(720);

// log2(1 - a) for a in [0, 1); -inf at a = 1 (the shader returns early there).
// Below kSeriesBelow: -(a + a^2/2 + ... + a^6/6) / ln 2; the truncation is below a^7/(7(1 - a)),
// a relative error under 1e-8 (a sixth of a float ulp), so a tiny a keeps all its bits instead
// of vanishing in 1 - a. Above it, 1 - a is exact to 2^-25 and log2 is kernelLog2 (2 ulp).
VS_INLINE Real log2OneMinus(Real a) {
  if (a < kSeriesBelow) {
    Real series =
        a * (Real(1) + a * (Real(0.5) + a * (kInv3 + a * (Real(0.25) + a * (kInv5 + a * kInv6)))));
    return -series * kLog2e;
  }
  return kernelLog2(Real(1) - a);
}

// 1 - 2^y for y <= 0. Above -kSeriesBelow: -(z + z^2/2! + ... + z^6/6!) with z = y ln 2
// (|z| < 0.044, truncation below |z|^7/5040: relative error under 2e-12), so a tiny y gives
// its tiny result to full relative precision instead of 1 - 2^y rounding to 0.
VS_INLINE Real oneMinusExp2(Real y) {
  if (y > -kSeriesBelow) {
    Real z = y * kLn2;
    Real series =
        z * (Real(1) + z * (Real(0.5) + z * (kInv6 + z * (kInv24 + z * (kInv120 + z * kInv720)))));
    return -series;
  }
  return Real(1) - kernelExp2(y);
}

// Opacity correction for a step of `stepRatio` reference steps: 1 - (1 - alpha)^stepRatio, as
// 1 - 2^(stepRatio log2(1 - alpha)). Exact for alpha = 1 (log2(0) = -inf, 2^-inf = 0); within a
// few ulp relative for every alpha in (0, 1) and every step ratio, down to denormal alphas.
VS_INLINE Real correctOpacity(Real alpha, Real stepRatio) {
  return oneMinusExp2(stepRatio * log2OneMinus(alpha));
}

// Optical depth at which a transmittance 2^-depth is below the smallest normal float (1.2e-38):
// light paths stop there and report 0, so no denormal (flushed on GPUs) reaches a result.
constexpr Real kOpaqueDepthLog2 = Real(126);

// Optical depth, in log2 units (transmittance 2^-depth), of a step of `stepRatio` reference steps
// through material of alpha per reference step: -stepRatio log2(1 - alpha), with log2OneMinus's
// bound. Summing depths and taking 2^-sum once keeps what a product of (1 - a_k) near 1 loses
// (each factor rounds to 1 when a_k < 6e-8). Callers treat alpha >= 1 as opaque before calling.
VS_INLINE Real opticalDepthLog2(Real alpha, Real stepRatio) {
  return -stepRatio * log2OneMinus(alpha);
}

// Transmittance of an accumulated optical depth (log2 units): 0 once kOpaqueDepthLog2 is reached.
VS_INLINE Real transmittanceOfDepth(Real depthLog2) {
  return depthLog2 < kOpaqueDepthLog2 ? kernelExp2(-depthLog2) : Real(0);
}

// |v| without overflow or underflow in the squares: scaled by the largest component first
// (glm::length squares first, and a light 1e20 away overflows float). 0 for the zero vector.
VS_INLINE Real stableLength(vec3 v) {
  Real m = std::max(std::max(std::abs(v.x), std::abs(v.y)), std::abs(v.z));
  if (!(m > Real(0))) return Real(0);
  vec3 u = v / m;
  return m * std::sqrt(glm::dot(u, u));
}

// v / |v| by the same scaling; the zero vector for the zero vector (a light on the sample).
VS_INLINE vec3 stableNormalize(vec3 v) {
  Real m = std::max(std::max(std::abs(v.x), std::abs(v.y)), std::abs(v.z));
  if (!(m > Real(0))) return vec3(0);
  vec3 u = v / m;
  return u * (Real(1) / std::sqrt(glm::dot(u, u)));
}

// Gradient of the interpolated field by central differences one texel apart, in intensity per
// world unit: g.x = (f(u + e_x) - f(u - e_x)) / (2 * spacing.x), f trilinear. The six shifted
// samples share the fractional weights of u and read one 4x4x4 footprint (32 distinct texels),
// which is what the shader fetches too; this equals six independent sampleVolume() calls up to
// the rounding of the shifted coordinates (a few ulp). This is the readable form, the line-by-line
// twin of shaders/common.glsl's gradientWorld; gradientWorld below computes the same bits faster.
VS_INLINE vec3 gradientWorldReference(const VolumeTexture& tex, vec3 texCoord, vec3 spacingWorld) {
  vec3 u = texCoord * tex.size - Real(0.5);
  vec3 base = glm::floor(u);
  vec3 f = u - base;
  // Step 1: clamped texel offsets of the footprint, base - 1 .. base + 2 on each axis (into the
  // stored window: the origin goes with x).
  int64_t ox[4], oy[4], oz[4];
  for (int k = 0; k < 4; ++k) {
    ox[k] = std::clamp(int(base.x) - 1 + k, tex.lo.x, tex.hi.x) - tex.origin;
    oy[k] = std::clamp(int(base.y) - 1 + k, tex.lo.y, tex.hi.y) * tex.strideY;
    oz[k] = std::clamp(int(base.z) - 1 + k, tex.lo.z, tex.hi.z) * tex.strideZ;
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

#if defined(VOLSHADOW_DOUBLE)
VS_INLINE vec3 gradientWorld(const VolumeTexture& tex, vec3 texCoord, vec3 spacingWorld) {
  return gradientWorldReference(tex, texCoord, spacingWorld);
}
#else
// Four floats in one SSE/NEON register (GCC vector extension): lane-wise IEEE adds and
// multiplies, so a lane computes exactly what the scalar expression computes.
typedef float GradientRow __attribute__((vector_size(16)));

// gradientWorldReference's bits with fewer loads and lerps: the 12 footprint rows (j, k) that
// the six cells read are loaded once along x (one unaligned load where the row is not clamped),
// and each row's three x-lerps (i = 0, 1, 2) run as one vector lerp. A cell's x-lerp at (i, j,
// k) is the same operation on the same two texels and f.x whichever cell asks for it, so
// sharing it changes no bit; the y- and z-lerps are per cell, as in the reference.
VS_INLINE vec3 gradientWorld(const VolumeTexture& tex, vec3 texCoord, vec3 spacingWorld) {
  vec3 u = texCoord * tex.size - Real(0.5);
  vec3 base = glm::floor(u);
  vec3 f = u - base;
  const int bx = int(base.x), by = int(base.y), bz = int(base.z);
  int64_t oy[4], oz[4];
  for (int k = 0; k < 4; ++k) {
    oy[k] = std::clamp(by - 1 + k, tex.lo.y, tex.hi.y) * tex.strideY;
    oz[k] = std::clamp(bz - 1 + k, tex.lo.z, tex.hi.z) * tex.strideZ;
  }
  // x offsets of the footprint; contiguous unless the window's x border clamps them.
  const bool xInside = bx - 1 >= tex.lo.x && bx + 2 <= tex.hi.x;
  int64_t ox[4];
  for (int k = 0; k < 4; ++k) ox[k] = std::clamp(bx - 1 + k, tex.lo.x, tex.hi.x) - tex.origin;
  // x[j][k][i]: lerp(texel(i, j, k), texel(i + 1, j, k), f.x) for i = 0, 1, 2 (lane 3 unused).
  float x[4][4][4];
  auto row = [&](int j, int k) __attribute__((always_inline)) {
    const float* p = tex.texels + oy[j] + oz[k];
    GradientRow a;
    if (xInside) {
      __builtin_memcpy(&a, p + ox[0], sizeof a);
    } else {
      a = GradientRow{p[ox[0]], p[ox[1]], p[ox[2]], p[ox[3]]};
    }
    GradientRow b = __builtin_shufflevector(a, a, 1, 2, 3, 3);
    GradientRow l = a + f.x * (b - a);
    __builtin_memcpy(x[j][k], &l, sizeof l);
  };
  // The rows the six cells read: the 4x4 square of (j, k) without its corners.
  for (int k = 1; k < 3; ++k)
    for (int j = 0; j < 4; ++j) row(j, k);
  for (int k : {0, 3})
    for (int j = 1; j < 3; ++j) row(j, k);
  auto cell = [&](int i, int j, int k) __attribute__((always_inline)) {
    return lerp(lerp(x[j][k][i], x[j + 1][k][i], f.y),
                lerp(x[j][k + 1][i], x[j + 1][k + 1][i], f.y), f.z);
  };
  vec3 g(cell(2, 1, 1) - cell(0, 1, 1), cell(1, 2, 1) - cell(1, 0, 1),
         cell(1, 1, 2) - cell(1, 1, 0));
  return g / (Real(2) * spacingWorld);
}
#endif

// shading.model: how a sample's colour comes from its transfer-function colour (the albedo).
// The values are the GPU's flags.w.
enum class ShadingModel : int { Phong = 0, EmissionAbsorption = 1, SingleScattering = 2 };

struct PhongParams {
  Real ambient, diffuse, specular, shininess;
  bool enabled;
  ShadingModel model = ShadingModel::Phong;
  Real anisotropy = 0;  // single scattering: Henyey-Greenstein g in (-1, 1); 0 is isotropic
};

// Only Phong reads a normal: the other models take no gradient (and the march fetches none).
VS_INLINE bool needsGradient(const PhongParams& p) {
  return p.enabled && p.model == ShadingModel::Phong;
}

// Below this gradient magnitude (intensity per world unit) a sample has no usable normal: it
// is lit as if facing the light and gets no highlight, so homogeneous regions do not go dark.
constexpr Real kMinGradientMagnitude = Real(1e-4);

// Phong: ambient is never shadowed; `shadow` in [0,1] scales diffuse and specular. A zero
// `toLight` is a point light on the sample itself: it lights the sample as if facing it, with no
// highlight (there is no reflection direction), the rule of a sample without a normal.
VS_INLINE vec3 shadePhong(const PhongParams& p, vec3 albedo, vec3 gradient, vec3 toLight,
                          vec3 toEye, vec3 lightRadiance, Real shadow) {
  if (!p.enabled) return albedo;
  Real len = glm::length(gradient);
  Real nDotL = Real(1), rDotV = Real(0);
  if (len > kMinGradientMagnitude && toLight != vec3(0)) {
    // The normal points out of dense material, against the gradient.
    vec3 n = -gradient / len;
    nDotL = std::max(glm::dot(n, toLight), Real(0));
    vec3 r = Real(2) * glm::dot(n, toLight) * n - toLight;
    rDotV = std::max(glm::dot(r, toEye), Real(0));
  }
  vec3 ambient = p.ambient * albedo;
  vec3 diffuse = p.diffuse * nDotL * albedo;
  // pow() only where it can be non-zero: it is the dearest call in the loop. kernelPow is 1 at
  // shininess 0, as std::pow.
  Real highlight =
      p.specular > 0 && (rDotV > 0 || p.shininess == 0) ? kernelPow(rDotV, p.shininess) : Real(0);
  vec3 specular = vec3(p.specular * highlight);
  return ambient + shadow * (diffuse + specular) * lightRadiance;
}

// 1 / (4 pi): the isotropic phase function, normalised over the sphere.
constexpr Real kInvFourPi = Real(0.0795774715459476710);

// Henyey-Greenstein phase function (per steradian, integrates to 1 over the sphere):
// (1 - g^2) / (4 pi (1 + g^2 - 2 g cos)^(3/2)); cos = 1 is forward scattering. g = 0 gives
// 1 / (4 pi) exactly. |g| < 1 (the scene parser's range) keeps the base above (1 - |g|)^2 > 0.
VS_INLINE Real phaseHenyeyGreenstein(Real g, Real cosTheta) {
  Real base = Real(1) + g * g - Real(2) * g * cosTheta;
  return kInvFourPi * (Real(1) - g * g) / (base * std::sqrt(base));
}

// Emission-absorption: the transfer-function colour itself, unlit and unshadowed.
VS_INLINE vec3 shadeEmissionAbsorption(vec3 albedo) { return albedo; }

// Single scattering of a directional or point light (OpenVDB's vdb_render, most cloud renderers):
// albedo (ambient + S phase(theta) radiance), theta between the light's travel (-toLight) and
// the way to the eye; ambient is never shadowed. A zero `toLight` (a point light on the sample)
// has no direction: it scatters isotropically.
VS_INLINE vec3 shadeSingleScattering(const PhongParams& p, vec3 albedo, vec3 toLight, vec3 toEye,
                                     vec3 lightRadiance, Real shadow) {
  Real cosTheta = -glm::dot(toLight, toEye);
  Real phase = toLight != vec3(0) ? phaseHenyeyGreenstein(p.anisotropy, cosTheta) : kInvFourPi;
  vec3 ambient = p.ambient * albedo;
  vec3 scattered = (shadow * phase) * albedo * lightRadiance;
  return ambient + scattered;
}

// A volume sample's colour under the scene's model; shading off gives the albedo in every model.
VS_INLINE vec3 shadeSample(const PhongParams& p, vec3 albedo, vec3 gradient, vec3 toLight,
                           vec3 toEye, vec3 lightRadiance, Real shadow) {
  if (!p.enabled) return albedo;
  switch (p.model) {
    case ShadingModel::EmissionAbsorption:
      return shadeEmissionAbsorption(albedo);
    case ShadingModel::SingleScattering:
      return shadeSingleScattering(p, albedo, toLight, toEye, lightRadiance, shadow);
    case ShadingModel::Phong:
      break;
  }
  return shadePhong(p, albedo, gradient, toLight, toEye, lightRadiance, shadow);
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
