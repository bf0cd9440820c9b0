// @brief The per-sample math of the raycaster, the twin of reference/kernels/common.h: texture
// sampling, transfer function, opacity correction, gradient, Phong shading, compositing, and
// the box test. Same names, same operation order, lerp spelled out as a + t * (b - a).
//
// The texture reads are explicit texelFetch() calls with the trilinear weights computed here,
// exactly as sampleVolume() computes them, so the GPU's filtering hardware (8-bit weights on
// many GPUs) never enters the result. dot/length/normalize are spelled out in glm's order.
// `precise` marks every multiply-add chain: it forbids the compiler to fuse a * b + c into one
// FMA (the CPU is built with -ffp-contract=off) or to reassociate. llvmpipe does not fuse even
// without it (measured: sample positions and field values bitwise equal), GPUs do.
// exp2/log2/pow are the project's own polynomials (exp2Poly, log2Poly, powPoly), not the
// driver's. @warning Results are only as close to the CPU as the driver's division and sqrt:
// see the README's list of the remaining differences.

// The textures of the frame (bindings fixed in gpu/gpu_renderer.cpp).
layout(binding = 0) uniform sampler3D uVolume;     // R32F (or R16F) intensities
layout(binding = 1) uniform sampler1D uTransfer;   // RGBA32F table
layout(binding = 2) uniform usampler3D uSkip;      // R8UI: 1 where a block is empty
layout(binding = 11) uniform sampler2D uPreint;    // RGBA32F pre-integrated table (1x1: off)

float lerp(float a, float b, float t) {
  precise float r = a + t * (b - a);
  return r;
}
vec4 lerp(vec4 a, vec4 b, float t) {
  precise vec4 r = a + t * (b - a);
  return r;
}

// glm::dot, glm::length, glm::normalize (v * (1 / sqrt(dot(v, v)))), in glm's operation order.
float dot3(vec3 a, vec3 b) {
  precise vec3 t = a * b;
  precise float r = t.x + t.y + t.z;
  return r;
}
float length3(vec3 v) { return sqrt(dot3(v, v)); }
vec3 normalize3(vec3 v) { return v * (1.0 / sqrt(dot3(v, v))); }

// RaycastSetup::texFromWorld.
vec3 texFromWorld(vec3 pWorld) { return (pWorld - boxMinWorld.xyz) * invExtentWorld.xyz; }

// Samples t0 + i * dt in [tEntry, tExit) (reference/march/raycaster.h).
int sampleCount(float tEntry, float tExit, float dt) {
  return int(ceil((tExit - tEntry) / dt - kSampleCountEpsilon));
}

// Trilinear interpolation at `texCoord` in [0,1]^3; texel (i,j,k) sits at ((i,j,k)+0.5)/dims.
// Outside the box the edge texels repeat (GL_CLAMP_TO_EDGE).
float sampleVolume(sampler3D tex, ivec3 dims, vec3 size, vec3 texCoord) {
  // Step 1: continuous texel coordinate, texel centres at integers.
  precise vec3 u = texCoord * size - 0.5;
  vec3 base = floor(u);
  vec3 f = u - base;
  int x0 = int(base.x), y0 = int(base.y), z0 = int(base.z);
  // Step 2: clamp the 2x2x2 footprint to the texture.
  int x1 = clamp(x0 + 1, 0, dims.x - 1), y1 = clamp(y0 + 1, 0, dims.y - 1),
      z1 = clamp(z0 + 1, 0, dims.z - 1);
  x0 = clamp(x0, 0, dims.x - 1);
  y0 = clamp(y0, 0, dims.y - 1);
  z0 = clamp(z0, 0, dims.z - 1);
  // Step 3: lerp along x, then y, then z.
  float c00 = lerp(texelFetch(tex, ivec3(x0, y0, z0), 0).r, texelFetch(tex, ivec3(x1, y0, z0), 0).r, f.x);
  float c10 = lerp(texelFetch(tex, ivec3(x0, y1, z0), 0).r, texelFetch(tex, ivec3(x1, y1, z0), 0).r, f.x);
  float c01 = lerp(texelFetch(tex, ivec3(x0, y0, z1), 0).r, texelFetch(tex, ivec3(x1, y0, z1), 0).r, f.x);
  float c11 = lerp(texelFetch(tex, ivec3(x0, y1, z1), 0).r, texelFetch(tex, ivec3(x1, y1, z1), 0).r, f.x);
  float c0 = lerp(c00, c10, f.y);
  float c1 = lerp(c01, c11, f.y);
  return lerp(c0, c1, f.z);
}

// Linear filtering between table entries, entry j at intensity j / (size - 1), clamp-to-edge:
// the texture read at (intensity (size - 1) + 0.5) / size, with the weights computed here.
vec4 sampleTransfer(float intensity) {
  int size = dims.w;
  precise float u = intensity * float(size - 1);
  float base = floor(u);
  float f = u - base;
  int j0 = clamp(int(base), 0, size - 1);
  int j1 = clamp(int(base) + 1, 0, size - 1);
  return lerp(texelFetch(uTransfer, j0, 0), texelFetch(uTransfer, j1, 0), f);
}

// Bilinear filtering of the pre-integrated table at (front, back), each axis as
// sampleTransfer reads the 1D table; lerp along front, then back.
vec4 samplePreintegrated(float front, float back) {
  int size = dims.w;
  precise float u = front * float(size - 1), v = back * float(size - 1);
  float bu = floor(u), bv = floor(v);
  float fu = u - bu, fv = v - bv;
  int i0 = clamp(int(bu), 0, size - 1), i1 = clamp(int(bu) + 1, 0, size - 1);
  int k0 = clamp(int(bv), 0, size - 1), k1 = clamp(int(bv) + 1, 0, size - 1);
  vec4 r0 = lerp(texelFetch(uPreint, ivec2(i0, k0), 0), texelFetch(uPreint, ivec2(i1, k0), 0), fu);
  vec4 r1 = lerp(texelFetch(uPreint, ivec2(i0, k1), 0), texelFetch(uPreint, ivec2(i1, k1), 0), fu);
  return lerp(r0, r1, fv);
}

// The project's own exp2, log2 and pow (reference/kernels/transcendental.h): the same polynomials and
// range reductions, operation for operation, so the values are the CPU's bits, not the driver's
// approximations. Bound 2 ulp each (exp2 on [-126, 128), 0 below; log2 on positive normals).
const uint kInfinityBits = 0x7f800000u, kNegativeInfinityBits = 0xff800000u, kNanBits = 0x7fc00000u;

// 2^x: n = floor(x), f = x - n in [0, 1) (exact), 2^f by the polynomial, 2^n into the exponent.
float exp2Poly(float x) {
  if (!(x >= kExp2Min)) return x < kExp2Min ? 0.0 : x;
  if (x >= kExp2Overflow) return uintBitsToFloat(kInfinityBits);
  float n = floor(x);
  precise float f = x - n;
  precise float p =
      1.0 + f * (kExp2C1 + f * (kExp2C2 + f * (kExp2C3 + f * (kExp2C4 + f * (kExp2C5 + f * kExp2C6)))));
  float scale = intBitsToFloat((int(n) + kFloatExponentBias) << kFloatMantissaBits);
  precise float r = p * scale;
  return r;
}

// log2(x): x = m 2^e, m in [sqrt(1/2), sqrt(2)) off the bits, t = m - 1 (exact), e + t Q(t).
float log2Poly(float x) {
  if (!(x > 0.0))
    return x == 0.0 ? uintBitsToFloat(kNegativeInfinityBits) : uintBitsToFloat(kNanBits);
  if (x == uintBitsToFloat(kInfinityBits)) return x;
  int bits = floatBitsToInt(x);
  int e = (bits >> kFloatMantissaBits) - kFloatExponentBias;
  if ((bits >> kFloatMantissaBits) == 0) {  // denormal (where the GPU keeps them)
    precise float scaled = x * kDenormalScale;
    bits = floatBitsToInt(scaled);
    e = (bits >> kFloatMantissaBits) - kFloatExponentBias - kDenormalScaleLog2;
  }
  precise float m = intBitsToFloat((bits & kFloatMantissaMask) | kFloatOneBits);
  if (m > kSqrt2) {
    m = m * 0.5;
    e = e + 1;
  }
  precise float t = m - 1.0;
  precise float r = float(e) + t * (kLog2C1 + t * (kLog2C2 + t * (kLog2C3 + t * (kLog2C4 +
                    t * (kLog2C5 + t * (kLog2C6 + t * (kLog2C7 + t * (kLog2C8 + t * (kLog2C9 +
                    t * kLog2C10)))))))));
  return r;
}

// x^s = 2^(s log2 x) for x >= 0, 1 for s = 0 (powPoly).
float powPoly(float x, float s) {
  if (s == 0.0) return 1.0;
  precise float y = s * log2Poly(x);
  return exp2Poly(y);
}

// log2(1 - a) for a in [0, 1) (reference/kernels/common.h log2OneMinus): the series below kSeriesBelow,
// where 1 - a would round a tiny a away.
float log2OneMinus(float a) {
  if (a < kSeriesBelow) {
    precise float series = a * (1.0 + a * (0.5 + a * (kInv3 + a * (0.25 + a * (kInv5 + a * kInv6)))));
    precise float r = -series * kLog2e;
    return r;
  }
  return log2Poly(1.0 - a);
}

// 1 - 2^y for y <= 0 (oneMinusExp2): the series above -kSeriesBelow.
float oneMinusExp2(float y) {
  if (y > -kSeriesBelow) {
    precise float z = y * kLn2;
    precise float series = z * (1.0 + z * (0.5 + z * (kInv6 + z * (kInv24 + z * (kInv120 + z * kInv720)))));
    return -series;
  }
  return 1.0 - exp2Poly(y);
}

// Opacity correction for a step of `stepRatio` reference steps: 1 - (1 - alpha)^stepRatio. The
// CPU relies on log2(0) = -inf for alpha = 1; GLSL leaves log2(0) undefined, so that case returns
// the CPU's exact result, 1, explicitly.
float correctOpacity(float alpha, float stepRatio) {
  if (alpha >= 1.0) return 1.0;
  precise float y = stepRatio * log2OneMinus(alpha);
  return oneMinusExp2(y);
}

// Optical depth of a step in log2 units (opticalDepthLog2); callers handle alpha >= 1 first.
float opticalDepthLog2(float alpha, float stepRatio) {
  precise float d = -stepRatio * log2OneMinus(alpha);
  return d;
}

// Transmittance of an accumulated optical depth: 0 from kOpaqueDepthLog2 on.
float transmittanceOfDepth(float depthLog2) {
  return depthLog2 < kOpaqueDepthLog2 ? exp2Poly(-depthLog2) : 0.0;
}

// |v| and v / |v| scaled by the largest component first (stableLength, stableNormalize).
float stableLength(vec3 v) {
  float m = max(max(abs(v.x), abs(v.y)), abs(v.z));
  if (!(m > 0.0)) return 0.0;
  vec3 u = v / m;
  precise float r = m * sqrt(dot3(u, u));
  return r;
}
vec3 stableNormalize(vec3 v) {
  float m = max(max(abs(v.x), abs(v.y)), abs(v.z));
  if (!(m > 0.0)) return vec3(0.0);
  vec3 u = v / m;
  return u * (1.0 / sqrt(dot3(u, u)));
}

// One 2x2x2 cell of the gradient footprint (the `cell` lambda of gradientWorld).
float gradientCell(sampler3D tex, ivec4 ox, ivec4 oy, ivec4 oz, vec3 f, int i, int j, int k) {
  float c00 = lerp(texelFetch(tex, ivec3(ox[i], oy[j], oz[k]), 0).r,
                   texelFetch(tex, ivec3(ox[i + 1], oy[j], oz[k]), 0).r, f.x);
  float c10 = lerp(texelFetch(tex, ivec3(ox[i], oy[j + 1], oz[k]), 0).r,
                   texelFetch(tex, ivec3(ox[i + 1], oy[j + 1], oz[k]), 0).r, f.x);
  float c01 = lerp(texelFetch(tex, ivec3(ox[i], oy[j], oz[k + 1]), 0).r,
                   texelFetch(tex, ivec3(ox[i + 1], oy[j], oz[k + 1]), 0).r, f.x);
  float c11 = lerp(texelFetch(tex, ivec3(ox[i], oy[j + 1], oz[k + 1]), 0).r,
                   texelFetch(tex, ivec3(ox[i + 1], oy[j + 1], oz[k + 1]), 0).r, f.x);
  return lerp(lerp(c00, c10, f.y), lerp(c01, c11, f.y), f.z);
}

// Gradient of the interpolated field by central differences one texel apart, in intensity per
// world unit, from the 4x4x4 footprint around the sample (32 distinct texels).
vec3 gradientWorld(sampler3D tex, ivec3 dims, vec3 size, vec3 texCoord, vec3 spacingWorld) {
  precise vec3 u = texCoord * size - 0.5;
  vec3 base = floor(u);
  vec3 f = u - base;
  // Step 1: clamped texel offsets of the footprint, base - 1 .. base + 2 on each axis.
  ivec4 ox, oy, oz;
  for (int k = 0; k < 4; ++k) {
    ox[k] = clamp(int(base.x) - 1 + k, 0, dims.x - 1);
    oy[k] = clamp(int(base.y) - 1 + k, 0, dims.y - 1);
    oz[k] = clamp(int(base.z) - 1 + k, 0, dims.z - 1);
  }
  // Step 2: trilinear interpolation of the 2x2x2 cell with corner (i,j,k) of the footprint.
  // Step 3: central differences.
  vec3 g = vec3(gradientCell(tex, ox, oy, oz, f, 2, 1, 1) - gradientCell(tex, ox, oy, oz, f, 0, 1, 1),
                gradientCell(tex, ox, oy, oz, f, 1, 2, 1) - gradientCell(tex, ox, oy, oz, f, 1, 0, 1),
                gradientCell(tex, ox, oy, oz, f, 1, 1, 2) - gradientCell(tex, ox, oy, oz, f, 1, 1, 0));
  return g / (2.0 * spacingWorld);
}

// Phong: ambient is never shadowed; `shadow` in [0,1] scales diffuse and specular. A zero
// `toLight` (a point light on the sample) lights it as if facing it, with no highlight.
vec3 shadePhong(vec3 albedo, vec3 gradient, vec3 toLight, vec3 toEye, vec3 lightRadiance,
                float shadow) {
  if (flags.x == 0) return albedo;
  float len = length3(gradient);
  float nDotL = 1.0, rDotV = 0.0;
  if (len > kMinGradientMagnitude && toLight != vec3(0.0)) {
    // The normal points out of dense material, against the gradient.
    vec3 n = -gradient / len;
    nDotL = max(dot3(n, toLight), 0.0);
    precise vec3 r = 2.0 * dot3(n, toLight) * n - toLight;
    rDotV = max(dot3(r, toEye), 0.0);
  }
  float ambientK = phong.x, diffuseK = phong.y, specularK = phong.z, shininess = phong.w;
  vec3 ambient = ambientK * albedo;
  vec3 diffuse = diffuseK * nDotL * albedo;
  // powPoly is 1 at shininess 0, as std::pow (GLSL leaves pow(0, 0) undefined).
  float highlight =
      specularK > 0.0 && (rDotV > 0.0 || shininess == 0.0) ? powPoly(rDotV, shininess) : 0.0;
  vec3 specular = vec3(specularK * highlight);
  precise vec3 color = ambient + shadow * (diffuse + specular) * lightRadiance;
  return color;
}

// needsGradient: only Phong reads a normal.
bool needsGradient() { return flags.x != 0 && flags.w != kModelEmissionAbsorption &&
                              flags.w != kModelSingleScattering; }

// Henyey-Greenstein phase function: (1 - g^2) / (4 pi (1 + g^2 - 2 g cos)^(3/2)).
float phaseHenyeyGreenstein(float g, float cosTheta) {
  precise float base = 1.0 + g * g - 2.0 * g * cosTheta;
  precise float p = kInvFourPi * (1.0 - g * g) / (base * sqrt(base));
  return p;
}

// Emission-absorption: the transfer-function colour itself, unlit and unshadowed.
vec3 shadeEmissionAbsorption(vec3 albedo) { return albedo; }

// Single scattering: albedo (ambient + S phase(theta) radiance); a zero `toLight` scatters
// isotropically.
vec3 shadeSingleScattering(vec3 albedo, vec3 toLight, vec3 toEye, vec3 lightRadiance,
                           float shadow) {
  float cosTheta = -dot3(toLight, toEye);
  float phase = toLight != vec3(0.0) ? phaseHenyeyGreenstein(scattering.x, cosTheta) : kInvFourPi;
  float ambientK = phong.x;
  vec3 ambient = ambientK * albedo;
  precise vec3 scattered = (shadow * phase) * albedo * lightRadiance;
  precise vec3 color = ambient + scattered;
  return color;
}

// A volume sample's colour under the scene's model (flags.w); shading off gives the albedo.
vec3 shadeSample(vec3 albedo, vec3 gradient, vec3 toLight, vec3 toEye, vec3 lightRadiance,
                 float shadow) {
  if (flags.x == 0) return albedo;
  if (flags.w == kModelEmissionAbsorption) return shadeEmissionAbsorption(albedo);
  if (flags.w == kModelSingleScattering)
    return shadeSingleScattering(albedo, toLight, toEye, lightRadiance, shadow);
  return shadePhong(albedo, gradient, toLight, toEye, lightRadiance, shadow);
}

// Front-to-back compositing of premultiplied colour: dst += (1 - dst.a) * alpha * (color, 1).
void compositeFrontToBack(inout vec4 dst, vec3 color, float alpha) {
  float w = (1.0 - dst.a) * alpha;
  precise vec4 sum = dst + vec4(w * color, w);
  dst = sum;
}

// Slab test of a ray against an axis-aligned box; false when it misses. Axis-parallel rays use
// a huge reciprocal with the direction's sign (std::copysign), not inf.
bool intersectBox(vec3 origin, vec3 dir, vec3 boxMin, vec3 boxMax, out float tNear,
                  out float tFar) {
  vec3 inv;
  for (int a = 0; a < 3; ++a)
    inv[a] = abs(dir[a]) > kTinyDirection
                 ? 1.0 / dir[a]
                 : ((floatBitsToUint(dir[a]) & 0x80000000u) != 0u ? -kHugeReciprocal
                                                                   : kHugeReciprocal);
  vec3 t0 = (boxMin - origin) * inv, t1 = (boxMax - origin) * inv;
  vec3 tMin = min(t0, t1), tMax = max(t0, t1);
  tNear = max(max(tMin.x, tMin.y), tMin.z);
  tFar = min(min(tMax.x, tMax.y), tMax.z);
  return tFar > tNear && tFar > 0.0;
}
