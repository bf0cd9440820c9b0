// The primary march in SIMD lanes (simd_march.h). This file is compiled once per instruction
// set by Highway's foreach_target (SSE4, AVX2, AVX-512); HWY_DYNAMIC_DISPATCH picks the best the
// processor has at run time, so the x86-64-v2 build runs anywhere.
//
// Bitwise identity with marchStep rests on three rules: every vector operation is the scalar
// kernel's operation on each lane (IEEE add, subtract, multiply, divide, floor, float<->int
// conversion of in-range values, integer index arithmetic), in the kernel's order; no fused
// multiply-add (Mul then Add, never MulAdd; -ffp-contract=off keeps GCC from fusing them); and
// each branch of a kernel becomes both sides computed and one selected per lane, which changes
// no lane's value.
#include "simd_march.h"

#include <algorithm>
#include <stdexcept>

// Fewer targets, less build time: SSE4 is the x86-64-v2 baseline (SSSE3 below it is never
// picked), AVX3_DL adds nothing this march uses over AVX3 (AVX-512).
#ifndef HWY_DISABLED_TARGETS
#define HWY_DISABLED_TARGETS (HWY_SSSE3 | HWY_AVX3_DL)
#endif

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "simd_march.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include "simd_kernels.h"  // the shared lane kernels, once per target

#ifndef VOLSHADOW_DOUBLE
HWY_BEFORE_NAMESPACE();
namespace vs {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// transmittanceOfDepth: 2^-depth below kOpaqueDepthLog2, else 0.
HWY_INLINE VF transmittanceOfDepthV(DF d, VF depthLog2) {
  return hn::IfThenElse(depthLog2 < hn::Set(d, kOpaqueDepthLog2), exp2V(d, hn::Neg(depthLog2)),
                        hn::Zero(d));
}

// Whether one of the gradient's six cells reads footprint texel (i, j, k) (each index 0 .. 3 for
// base - 1 .. base + 2): the union of the three 4x2x2 bars through the centre, 32 texels.
constexpr bool gradientReadsTexel(int i, int j, int k) {
  auto mid = [](int v) { return v == 1 || v == 2; };
  return (mid(j) && mid(k)) || (mid(i) && mid(k)) || (mid(i) && mid(j));
}

// A footprint cell with corner (i, j, k), trilinear: x-lerps, then y, then z (sampleVolume's).
HWY_INLINE VF footprintCellV(const VF (&t)[4][4][4], const VF f[3], int i, int j, int k) {
  const VF c00 = lerpV(t[i][j][k], t[i + 1][j][k], f[0]);
  const VF c10 = lerpV(t[i][j + 1][k], t[i + 1][j + 1][k], f[0]);
  const VF c01 = lerpV(t[i][j][k + 1], t[i + 1][j][k + 1], f[0]);
  const VF c11 = lerpV(t[i][j + 1][k + 1], t[i + 1][j + 1][k + 1], f[0]);
  return lerpV(lerpV(c00, c10, f[1]), lerpV(c01, c11, f[1]), f[2]);
}

// gradientWorldReference lane by lane: the footprint base - 1 .. base + 2 on each axis, each of
// the 32 texels the six cells read gathered once, each cell lerped along x, then y, then z, the
// central differences divided by 2 spacing, all in the reference's order.
HWY_INLINE void gradientWorldV(DF d, const VolumeTexture& tex, const VF tc[3], vec3 spacingWorld,
                               VF g[3]) {
  const DI di;
  VI base[3], o[3][4];
  VF f[3];
  for (int a = 0; a < 3; ++a) {
    texelBaseV(d, tex, a, tc[a], base[a], f[a]);
    for (int k = 0; k < 4; ++k) o[a][k] = texelOffsetV(di, tex, a, base[a], k - 1);
  }
  VF t[4][4][4];
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      for (int k = 0; k < 4; ++k)
        if (gradientReadsTexel(i, j, k))
          t[i][j][k] = hn::GatherIndex(d, tex.texels, hn::Add(hn::Add(o[0][i], o[1][j]), o[2][k]));
  const VF diff[3] = {hn::Sub(footprintCellV(t, f, 2, 1, 1), footprintCellV(t, f, 0, 1, 1)),
                      hn::Sub(footprintCellV(t, f, 1, 2, 1), footprintCellV(t, f, 1, 0, 1)),
                      hn::Sub(footprintCellV(t, f, 1, 1, 2), footprintCellV(t, f, 1, 1, 0))};
  const vec3 twoSpacing = Real(2) * spacingWorld;
  for (int a = 0; a < 3; ++a) g[a] = hn::Div(diff[a], hn::Set(d, twoSpacing[a]));
}

// EmptySpaceGrid::blockOf(texCoord * dims - 0.5) on every lane (b) and the block's index into
// g.empty.
HWY_INLINE VI blockIndexV(DF d, const EmptySpaceGrid& g, vec3 dimsReal, const VF tc[3], VI b[3]) {
  const DI di;
  for (int a = 0; a < 3; ++a) {
    VF u = hn::Sub(hn::Mul(tc[a], hn::Set(d, dimsReal[a])), hn::Set(d, Real(0.5)));
    b[a] = clampV(hn::ConvertTo(di, hn::Floor(hn::Mul(u, hn::Set(d, g.invBlockSize)))),
                  hn::Zero(di), hn::Set(di, g.blocks[a] - 1));
  }
  return hn::Add(b[0], hn::Mul(hn::Set(di, g.blocks.x),
                               hn::Add(b[1], hn::Mul(hn::Set(di, g.blocks.y), b[2]))));
}

// The lanes' rays: arrays indexed by lane, loaded into vectors each step. A lane without a ray
// has i = n = 0.
struct Lanes {
  HWY_ALIGN float ox[kMaxLanes], oy[kMaxLanes], oz[kMaxLanes];
  HWY_ALIGN float dx[kMaxLanes], dy[kMaxLanes], dz[kMaxLanes];
  HWY_ALIGN float t0[kMaxLanes];
  HWY_ALIGN int32_t i[kMaxLanes], n[kMaxLanes];
  HWY_ALIGN float dst[4][kMaxLanes];
  int ray[kMaxLanes];
};

// A sample's values, stored lane by lane for the scalar work on some lanes.
struct LaneSample {
  HWY_ALIGN float t[kMaxLanes], p[3][kMaxLanes], tc[3][kMaxLanes];
  HWY_ALIGN float rgba[4][kMaxLanes], alpha[kMaxLanes];
  HWY_ALIGN int32_t block[3][kMaxLanes], blockIndex[kMaxLanes];
  HWY_ALIGN float shadow[kMaxLanes];
};

class Batch {
 public:
  Batch(const RaycastSetup& s, RayMarch* rays, int count, RayCounters& counters,
        const ShadowCallback& shadow)
      : s_(s),
        rays_(rays),
        count_(count),
        counters_(counters),
        shadow_(shadow),
        laneShading_(laneShadingOf(s)) {}

  void run() {
    const int lanes = int(hn::Lanes(d_));
    for (int l = 0; l < lanes; ++l) take(l);
    while (step()) {
      for (int l = 0; l < lanes; ++l)
        if (L_.ray[l] >= 0 && L_.i[l] >= L_.n[l]) {
          give(l);
          take(l);
        }
    }
  }

 private:
  // Lane l takes the next ray with samples (a ray without any is finished as beginRay left it).
  void take(int l) {
    while (next_ < count_ && rays_[next_].n <= 0) ++next_;
    if (next_ >= count_) {
      L_.ray[l] = -1;
      L_.i[l] = L_.n[l] = 0;
      L_.ox[l] = L_.oy[l] = L_.oz[l] = L_.dx[l] = L_.dy[l] = L_.dz[l] = L_.t0[l] = 0;
      for (auto& c : L_.dst) c[l] = 0;
      return;
    }
    const RayMarch& r = rays_[next_];
    L_.ray[l] = next_++;
    L_.ox[l] = r.originWorld.x, L_.oy[l] = r.originWorld.y, L_.oz[l] = r.originWorld.z;
    L_.dx[l] = r.dirWorld.x, L_.dy[l] = r.dirWorld.y, L_.dz[l] = r.dirWorld.z;
    L_.t0[l] = r.tEntry;
    L_.i[l] = r.i;
    L_.n[l] = r.n;
    for (int c = 0; c < 4; ++c) L_.dst[c][l] = r.dst[c];
  }

  // Lane l's ray has ended: its state goes back to its RayMarch.
  void give(int l) {
    RayMarch& r = rays_[L_.ray[l]];
    r.i = L_.i[l];
    r.n = L_.n[l];
    r.dst = vec4(L_.dst[0][l], L_.dst[1][l], L_.dst[2][l], L_.dst[3][l]);
    L_.ray[l] = -1;
  }

  // One sample (or one jump) on every lane with a ray; false once no lane has one.
  bool step() {
    const VI i = hn::Load(di_, L_.i);
    const MF active = hn::RebindMask(d_, i < hn::Load(di_, L_.n));
    if (hn::AllFalse(d_, active)) return false;
    // Step 2: t0 + i dt and the sample's world and texture position, as samplePosition and
    // texFromWorld.
    VF t = hn::Add(hn::Load(d_, L_.t0), hn::Mul(hn::ConvertTo(d_, i), set(s_.stepWorld)));
    VF p[3] = {hn::Add(hn::Load(d_, L_.ox), hn::Mul(t, hn::Load(d_, L_.dx))),
               hn::Add(hn::Load(d_, L_.oy), hn::Mul(t, hn::Load(d_, L_.dy))),
               hn::Add(hn::Load(d_, L_.oz), hn::Mul(t, hn::Load(d_, L_.dz)))};
    VF tc[3];
    for (int a = 0; a < 3; ++a)
      tc[a] = hn::Mul(hn::Sub(p[a], set(s_.boxMinWorld[a])), set(s_.invExtentWorld[a]));
    MF evaluate = active;
    if (s_.skip) evaluate = hn::AndNot(jumpEmptyBlocks(active, tc), active);
    hn::Store(hn::IfThenElse(hn::RebindMask(di_, evaluate), hn::Add(i, hn::Set(di_, 1)),
                             hn::Load(di_, L_.i)),
              di_, L_.i);
    if (hn::AllFalse(d_, evaluate)) return true;
    // Step 3: field value and transfer function.
    counters_.evaluated += hn::CountTrue(d_, evaluate);
    VF intensity = sampleVolumeV(d_, s_.volume, tc[0], tc[1], tc[2]);
    VF rgba[4];
    sampleTransferV(d_, s_.transfer, intensity, rgba);
    // Step 4: opacity correction; only lanes with alpha > 0 after it are shaded.
    const MF visible = hn::And(evaluate, rgba[3] > hn::Zero(d_));
    if (hn::AllFalse(d_, visible)) return true;
    VF alpha = correctOpacityV(d_, rgba[3], s_.stepRatio);
    const MF shaded = hn::And(visible, alpha > hn::Zero(d_));
    if (hn::AllFalse(d_, shaded)) return true;
    hn::Store(t, d_, S_.t);
    for (int a = 0; a < 3; ++a) {
      hn::Store(p[a], d_, S_.p[a]);
      hn::Store(tc[a], d_, S_.tc[a]);
    }
    for (int c = 0; c < 4; ++c) hn::Store(rgba[c], d_, S_.rgba[c]);
    hn::Store(alpha, d_, S_.alpha);
    uint8_t bits[kMaxLanes / 8 + 8] = {};
    hn::StoreMaskBits(d_, shaded, bits);
    // Step 5: the shadow factor of every shaded lane, then the shading.
    if (shadow_.plainFeeler) {
      feelersV(bits);
    } else {
      for (int l = 0; l < int(hn::Lanes(d_)); ++l)
        if (bits[l / 8] >> (l % 8) & 1) S_.shadow[l] = shadowOfLane(l);
    }
    if (laneShading_ == LaneShading::Scalar) {
      for (int l = 0; l < int(hn::Lanes(d_)); ++l)
        if (bits[l / 8] >> (l % 8) & 1) shadeLane(l);
      return true;
    }
    VF color[3];
    if (laneShading_ == LaneShading::Phong) {
      VF gradient[3];
      gradientWorldV(d_, s_.volume, tc, s_.spacingWorld, gradient);
      shadePhongV(rgba, gradient, color);
    } else
      for (int c = 0; c < 3; ++c) color[c] = rgba[c];  // the albedo itself
    compositeV(shaded, color, alpha);
    return true;
  }

  // How the lanes shade: Phong of a directional light and the albedo-only models in vectors,
  // the rest (single scattering, point lights) lane by lane through shadeSample.
  enum class LaneShading { Albedo, Phong, Scalar };
  static LaneShading laneShadingOf(const RaycastSetup& s) {
    if (!s.phong.enabled || s.phong.model == ShadingModel::EmissionAbsorption)
      return LaneShading::Albedo;
    if (s.phong.model == ShadingModel::Phong && s.light.directional) return LaneShading::Phong;
    return LaneShading::Scalar;
  }

  // Step 5's shadow factor for lane l (a shaded sample), and the ray's first-sample channels
  // when it is the first: marchStep's bookkeeping, lane by lane.
  Real shadowOfLane(int l) {
    const vec3 pWorld(S_.p[0][l], S_.p[1][l], S_.p[2][l]);
    int layers = 0;
    const bool first = rays_[L_.ray[l]].out.depth < 0;
    // The call writes `layers`: sequenced before recordShadow reads it.
    const Real shadowFactor = shadow_(pWorld, first ? &layers : nullptr);
    return recordShadow(l, shadowFactor, layers);
  }

  // Lane l's shaded sample with its shadow factor: counted, and the ray's first-sample channels
  // when it is the first.
  Real recordShadow(int l, Real shadowFactor, int layers) {
    ++counters_.shaded;
    RayMarch& r = rays_[L_.ray[l]];
    if (r.out.depth < 0) {
      r.out.depth = S_.t[l];
      r.out.shadowFirst = shadowFactor;
      r.out.layersFirst = Real(layers);
      r.out.firstWorld = vec3(S_.p[0][l], S_.p[1][l], S_.p[2][l]);
    }
    return shadowFactor;
  }

  // The feelers of the shaded lanes (`bits`) at once, for PlainFeeler: shadowRayTransmittance's
  // bits on every lane. Step 1 per lane through the scalar kernels (the light path, the first
  // sample and the count, the texel-space ray the jumps use); step 2 in vectors, each lane
  // leaving the loop where the scalar loop ends it (past its last sample, at the stop depth, or
  // at an opaque sample, S = 0); a lane in an empty block jumps as the scalar loop jumps.
  void feelersV(const uint8_t* bits) {
    const FeelerSetup& f = *shadow_.plainFeeler->feeler;
    const LightSpace& ls = *shadow_.plainFeeler->lightSpace;
    const int lanes = int(hn::Lanes(d_));
    HWY_ALIGN float dir[3][kMaxLanes] = {}, first[kMaxLanes] = {};
    // A lane without a shaded sample has j = 1 > n = 0: never active.
    HWY_ALIGN int32_t j[kMaxLanes], n[kMaxLanes] = {};
    vec3 uO[kMaxLanes], uD[kMaxLanes];
    // Step 1: the light path from each shaded lane's sample.
    for (int l = 0; l < lanes; ++l) {
      j[l] = 1;
      if (!(bits[l / 8] >> (l % 8) & 1)) continue;
      const vec3 pWorld(S_.p[0][l], S_.p[1][l], S_.p[2][l]);
      vec3 dirWorld;
      Real startWorld, lengthWorld;
      ls.lightPath(s_, pWorld, dirWorld, startWorld, lengthWorld);
      first[l] = feelerFirst(f, startWorld);
      n[l] = feelerSampleCount(f, first[l], lengthWorld);
      for (int a = 0; a < 3; ++a) dir[a][l] = dirWorld[a];
      uO[l] = s_.texFromWorld(pWorld) * s_.dimsReal - Real(0.5);
      uD[l] = dirWorld * s_.invExtentWorld * s_.dimsReal;
    }
    // Step 2: accumulate optical depth; stop when nothing is left or at the stop depth.
    VF p[3], dv[3];
    for (int a = 0; a < 3; ++a) {
      p[a] = hn::Load(d_, S_.p[a]);
      dv[a] = hn::Load(d_, dir[a]);
    }
    const VF firstV = hn::Load(d_, first), stop = set(f.stopDepthLog2);
    const VI nV = hn::Load(di_, n), one = hn::Set(di_, 1);
    VF depth = hn::Zero(d_);
    MF opaque = hn::FirstN(d_, 0);
    uint64_t jumped = 0;
    for (;;) {
      const VI jV = hn::Load(di_, j);
      const MF active =
          hn::AndNot(opaque, hn::And(hn::RebindMask(d_, hn::Not(jV > nV)), depth < stop));
      if (hn::AllFalse(d_, active)) break;
      const VF t = hn::Add(firstV, hn::Mul(hn::ConvertTo(d_, hn::Sub(jV, one)), set(f.stepWorld)));
      VF tc[3];
      for (int a = 0; a < 3; ++a)
        tc[a] = hn::Mul(hn::Sub(hn::Add(p[a], hn::Mul(t, dv[a])), set(s_.boxMinWorld[a])),
                        set(s_.invExtentWorld[a]));
      MF evaluate = active;
      if (f.skip)
        evaluate = hn::AndNot(
            jumpFeelers(*f.skip, active, tc, firstV, uO, uD, n, j, f.stepWorld, jumped), active);
      if (hn::AllFalse(d_, evaluate)) continue;
      const VF a = sampleTransferChannelV(d_, s_.transfer,
                                          sampleVolumeV(d_, s_.volume, tc[0], tc[1], tc[2]), 3);
      const MF opaqueHere = hn::And(evaluate, a >= set(Real(1)));
      opaque = hn::Or(opaque, opaqueHere);
      const MF absorbs = hn::AndNot(opaqueHere, hn::And(evaluate, a > hn::Zero(d_)));
      depth = hn::IfThenElse(absorbs, hn::Add(depth, opticalDepthLog2V(d_, a, set(f.stepRatio))),
                             depth);
      hn::Store(hn::IfThenElse(hn::RebindMask(di_, evaluate), hn::Add(jV, one), hn::Load(di_, j)),
                di_, j);
    }
    countFeelerSkips(f, jumped);
    // Step 3: the transmittance of the whole path (0 for a lane that met an opaque sample).
    HWY_ALIGN float shadow[kMaxLanes];
    hn::Store(hn::IfThenElse(opaque, hn::Zero(d_), transmittanceOfDepthV(d_, depth)), d_, shadow);
    for (int l = 0; l < lanes; ++l)
      if (bits[l / 8] >> (l % 8) & 1) S_.shadow[l] = recordShadow(l, shadow[l], 0);
  }

  // The feelers' empty-block test (shadowRayTransmittance's): every active lane whose sample j
  // lies in an empty block moves j past the block's exit (at least one sample, at most n + 1),
  // its jumped samples added to `jumped`. Returns the mask of the lanes that jumped.
  MF jumpFeelers(const EmptySpaceGrid& g, MF active, const VF tc[3], VF firstV, const vec3* uO,
                 const vec3* uD, const int32_t* n, int32_t* j, Real stepWorld, uint64_t& jumped) {
    VI b[3];
    HWY_ALIGN int32_t index[kMaxLanes], block[3][kMaxLanes], moved[kMaxLanes] = {};
    HWY_ALIGN float first[kMaxLanes];
    hn::Store(blockIndexV(d_, g, s_.dimsReal, tc, b), di_, index);
    for (int a = 0; a < 3; ++a) hn::Store(b[a], di_, block[a]);
    hn::Store(firstV, d_, first);
    uint8_t bits[kMaxLanes / 8 + 8] = {};
    hn::StoreMaskBits(d_, active, bits);
    for (int l = 0; l < int(hn::Lanes(d_)); ++l) {
      if (!(bits[l / 8] >> (l % 8) & 1) || !g.empty[size_t(index[l])]) continue;
      const ivec3 bl(block[0][l], block[1][l], block[2][l]);
      // Sample j' sits at first + (j' - 1) dt: the first one past the block's exit.
      int next = std::max(
          j[l] + 1, 1 + firstSampleAfter(blockExit(g, bl, uO[l], uD[l]), first[l], stepWorld));
      next = std::min(next, n[l] + 1);
      jumped += uint64_t(next - j[l]);
      j[l] = next;
      moved[l] = -1;
    }
    return hn::RebindMask(d_, hn::Load(di_, moved) != hn::Zero(di_));
  }

  // std::max(v, 0): v itself unless v < 0 (so -0 and NaN stay, as std::max keeps them).
  VF maxZero(VF v) const { return hn::IfThenElse(v < hn::Zero(d_), hn::Zero(d_), v); }

  // (a.x b.x + a.y b.y) + a.z b.z: glm::dot's order.
  static VF dotV(const VF a[3], const VF b[3]) {
    return hn::Add(hn::Add(hn::Mul(a[0], b[0]), hn::Mul(a[1], b[1])), hn::Mul(a[2], b[2]));
  }

  // shadePhong of a directional light, lane by lane, in its operation order.
  void shadePhongV(const VF albedo[4], const VF g[3], VF color[3]) const {
    const PhongParams& ph = s_.phong;
    VF L[3], V[3], n[3], r[3];
    for (int a = 0; a < 3; ++a) L[a] = set(s_.light.toLightWorld[a]);
    V[0] = hn::Neg(hn::Load(d_, L_.dx));
    V[1] = hn::Neg(hn::Load(d_, L_.dy));
    V[2] = hn::Neg(hn::Load(d_, L_.dz));
    const VF len = hn::Sqrt(dotV(g, g));
    // A zero toLight (no direction) never has a normal.
    const MF normal = hn::And(len > set(kMinGradientMagnitude), s_.light.toLightWorld != vec3(0)
                                                                    ? hn::FirstN(d_, hn::Lanes(d_))
                                                                    : hn::FirstN(d_, 0));
    for (int a = 0; a < 3; ++a) n[a] = hn::Div(hn::Neg(g[a]), len);
    const VF nL = dotV(n, L);
    const VF twoNL = hn::Mul(set(Real(2)), nL);
    for (int a = 0; a < 3; ++a) r[a] = hn::Sub(hn::Mul(twoNL, n[a]), L[a]);
    const VF nDotL = hn::IfThenElse(normal, maxZero(nL), set(Real(1)));
    const VF rDotV = hn::IfThenElse(normal, maxZero(dotV(r, V)), hn::Zero(d_));
    VF highlight = hn::Zero(d_);
    if (ph.specular > 0) {
      if (ph.shininess == 0) {
        highlight = set(Real(1));  // kernelPow(x, 0) = 1
      } else {
        const VF pow = exp2V(d_, hn::Mul(set(ph.shininess), log2V(d_, rDotV)));
        highlight = hn::IfThenElse(rDotV > hn::Zero(d_), pow, hn::Zero(d_));
      }
    }
    const VF specular = hn::Mul(set(ph.specular), highlight);
    const VF shadow = hn::Load(d_, S_.shadow);
    const VF diffuseK = hn::Mul(set(ph.diffuse), nDotL);
    for (int c = 0; c < 3; ++c) {
      const VF ambient = hn::Mul(set(ph.ambient), albedo[c]);
      const VF diffuse = hn::Mul(diffuseK, albedo[c]);
      const VF lit =
          hn::Mul(hn::Mul(shadow, hn::Add(diffuse, specular)), set(s_.light.radiance[c]));
      color[c] = hn::Add(ambient, lit);
    }
  }

  // Step 6 on the shaded lanes: compositeFrontToBack and early termination.
  void compositeV(MF shaded, const VF color[3], VF alpha) {
    const VF a = hn::Load(d_, L_.dst[3]);
    const VF w = hn::Mul(hn::Sub(set(Real(1)), a), alpha);
    for (int c = 0; c < 3; ++c) {
      const VF dst = hn::Load(d_, L_.dst[c]);
      hn::Store(hn::IfThenElse(shaded, hn::Add(dst, hn::Mul(w, color[c])), dst), d_, L_.dst[c]);
    }
    const VF a2 = hn::IfThenElse(shaded, hn::Add(a, w), a);
    hn::Store(a2, d_, L_.dst[3]);
    const MF ends = hn::And(shaded, a2 >= set(s_.terminationOpacity));
    hn::Store(hn::IfThenElse(hn::RebindMask(di_, ends), hn::Load(di_, L_.i), hn::Load(di_, L_.n)),
              di_, L_.n);
  }

  // The empty-space test of every active lane (blockOf, isEmpty); a lane in an empty block
  // jumps past it as marchStep does. Returns the mask of the lanes that jumped.
  MF jumpEmptyBlocks(MF active, const VF tc[3]) {
    const EmptySpaceGrid& g = *s_.skip;
    VI b[3];
    hn::Store(blockIndexV(d_, g, s_.dimsReal, tc, b), di_, S_.blockIndex);
    for (int a = 0; a < 3; ++a) hn::Store(b[a], di_, S_.block[a]);
    uint8_t bits[kMaxLanes / 8 + 8] = {};
    hn::StoreMaskBits(d_, active, bits);
    HWY_ALIGN int32_t jumped[kMaxLanes] = {};
    for (int l = 0; l < int(hn::Lanes(d_)); ++l) {
      if (!(bits[l / 8] >> (l % 8) & 1) || !g.empty[size_t(S_.blockIndex[l])]) continue;
      const RayMarch& r = rays_[L_.ray[l]];
      const int i = L_.i[l];
      const ivec3 block(S_.block[0][l], S_.block[1][l], S_.block[2][l]);
      const int next = std::max(
          i + 1, firstSampleAfter(blockExit(g, block, r.uO, r.uD), r.tEntry, s_.stepWorld));
      L_.i[l] = std::min(next, L_.n[l]);
      counters_.skipped += uint64_t(L_.i[l] - i);
      jumped[l] = -1;
    }
    return hn::RebindMask(d_, hn::Load(di_, jumped) != hn::Zero(di_));
  }

  // Step 5 and 6 of marchStep for lane l's sample, its shadow factor in S_.shadow: gradient,
  // shading, compositing and early termination, through the scalar kernels.
  void shadeLane(int l) {
    RayMarch& r = rays_[L_.ray[l]];
    const vec3 pWorld(S_.p[0][l], S_.p[1][l], S_.p[2][l]);
    const vec3 texCoord(S_.tc[0][l], S_.tc[1][l], S_.tc[2][l]);
    const Real shadowFactor = S_.shadow[l];
    const vec3 gradient =
        needsGradient(s_.phong) ? gradientWorld(s_.volume, texCoord, s_.spacingWorld) : vec3(0);
    const vec3 albedo(S_.rgba[0][l], S_.rgba[1][l], S_.rgba[2][l]);
    const vec3 color = shadeSample(s_.phong, albedo, gradient, s_.light.toLight(pWorld),
                                   -r.dirWorld, s_.light.radiance, shadowFactor);
    vec4 dst(L_.dst[0][l], L_.dst[1][l], L_.dst[2][l], L_.dst[3][l]);
    compositeFrontToBack(dst, color, S_.alpha[l]);
    for (int c = 0; c < 4; ++c) L_.dst[c][l] = dst[c];
    if (dst.a >= s_.terminationOpacity) L_.n[l] = L_.i[l];
  }

  VF set(Real v) const { return hn::Set(d_, v); }

  const DF d_;
  const DI di_;
  const RaycastSetup& s_;
  RayMarch* rays_;
  const int count_;
  RayCounters& counters_;
  const ShadowCallback& shadow_;
  const LaneShading laneShading_;
  int next_ = 0;
  Lanes L_;
  LaneSample S_;
};

void MarchRays(const RaycastSetup& s, RayMarch* rays, int count, RayCounters& counters,
               const ShadowCallback& shadow) {
  Batch(s, rays, count, counters, shadow).run();
}

int64_t DispatchedTarget() { return HWY_TARGET; }
int LanesOfTarget() { return int(hn::Lanes(DF())); }

}  // namespace HWY_NAMESPACE
}  // namespace vs
HWY_AFTER_NAMESPACE();
#endif  // !VOLSHADOW_DOUBLE

#if HWY_ONCE
namespace vs {

#ifndef VOLSHADOW_DOUBLE
HWY_EXPORT(MarchRays);
HWY_EXPORT(DispatchedTarget);
HWY_EXPORT(LanesOfTarget);

// Gather indices are int32 lanes: the stored window must have fewer texels than 2^31.
constexpr int64_t kMaxGatherTexels = int64_t(1) << 31;

std::string simdMarchFallback(bool preintegrated, int64_t storedTexels) {
  if (preintegrated) return "pre-integrated classification";
  if (storedTexels >= kMaxGatherTexels) return "the stored volume has 2^31 texels or more";
  return {};
}

void marchRaysSimd(const RaycastSetup& s, RayMarch* rays, int count, RayCounters& counters,
                   const ShadowCallback& shadow) {
  HWY_DYNAMIC_DISPATCH(MarchRays)(s, rays, count, counters, shadow);
}

std::string simdTargetName() { return hwy::TargetName(HWY_DYNAMIC_DISPATCH(DispatchedTarget)()); }
int simdLanes() { return HWY_DYNAMIC_DISPATCH(LanesOfTarget)(); }
#else
std::string simdMarchFallback(bool, int64_t) { return "the double build"; }
void marchRaysSimd(const RaycastSetup&, RayMarch*, int, RayCounters&, const ShadowCallback&) {
  throw std::logic_error("marchRaysSimd in the double build (see simdMarchFallback)");
}
std::string simdTargetName() { return "none"; }
int simdLanes() { return 1; }
#endif

std::vector<int64_t> simdTargets() { return hwy::SupportedAndGeneratedTargets(); }
std::string simdTargetName(int64_t target) { return hwy::TargetName(target); }
void forceSimdTarget(int64_t target) { hwy::SetSupportedTargetsForTest(target); }

}  // namespace vs
#endif  // HWY_ONCE
