// @brief The continuous emission-absorption integral along a primary ray ("exact" mode), the
// quantity the discrete march approximates:
//   C = integral of T(t) sigma(t) c(t) dt + T_end * behind,  T(t) = exp(-integral_0^t sigma),
// sigma = -ln(1 - a(f)) / dt_ref from the transfer-function alpha per reference step, and c the
// Phong-shaded transfer-function colour with the technique's exact shadow factor, all in double
// on the same trilinear field and transfer table.
//
// The ray is split into smooth runs (exact_walk.h). On a step [a, b] of a run the integrand is
// sampled at the 7 Kronrod nodes once: the optical depth from a to each node comes from the
// integral of the degree-6 interpolant of sigma (spectral integration), so
//   C_step = T_a * sum_i w_i exp(-tau_i) sigma_i c_i,   T_b = T_a exp(-sum_i w_i sigma_i),
// with no stiff ODE step: a dense step costs no more than its optical depth (at most
// kMaxStepDepth per step) and the ray stops once T cannot change the pixel at the requested
// error, so the cost is bounded by ln(1 / error) whatever the extinction. A run with alpha = 1
// is a surface: it composites T c at its entry and ends the ray.
//
// Error bound (a posteriori, per colour channel, for the model in double): the sum over steps
// of T_a (|C_K7 - C_G3| + |tau_K7 - tau_G3| c_max), plus the shadow factors' own estimates
// weighted by their share of the colour, plus T c_max at an early stop; c_max bounds any colour
// behind a point (shaded colour, mesh, background). For a 0/1 shadow (opaque techniques) the
// lit part of a step is either settled (as above) or bounded by its largest possible
// contribution (castRayExact below).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <queue>
#include <utility>

#include "exact/exact_shadow.h"
#include "exact/exact_walk.h"
#include "march/raycaster.h"

namespace vs {

// Opaque techniques: at most this many splits of unresolved steps per pixel (each evaluates at
// most 18 light paths); a pixel that spends them reports the bound left in its estimate.
constexpr int kOpaqueRefinements = 512;

struct ExactRaycastSetup {
  double referenceStepWorld = 1;
  double error = kDefaultExactError;  // requested absolute error on each colour channel
  const TransferKinks* kinks = nullptr;
  // The shadow factor is 0/1 and jumps (opaque techniques, exactly found at any point): a step
  // whose nodes' factors differ is bounded by its lit colour's weight and refined (below).
  bool stepShadow = false;
  int refinementBudget = kOpaqueRefinements;
};

// A step's optical depth at most this: exp(-tau) over the step stays within what the degree-6
// interpolant integrates to the requested error without wasted bisections.
constexpr double kMaxStepDepth = 2.0;
// Shares of the requested error: quadrature, early stop, shadow factors (for a 0/1 shadow, the
// unresolved steps).
constexpr double kRayQuadratureShare = 0.5, kRayTruncationShare = 0.25, kRayShadowShare = 0.25;
constexpr int kMaxRayDepth = 40;

// Q[i][j] = integral from -1 to node i of the Lagrange basis polynomial of node j, for K7's
// nodes (all 7) and G3's (nodes 1, 3, 5); computed once.
struct SpectralIntegration {
  double k7[7][7];
  double g3[3][3];
};
const SpectralIntegration& spectralIntegration();

// Bounds of a shaded colour channel over the frame: |dc / dS| (how far a shadow factor's error
// moves it) and |c| itself, from the table's largest colour channel (albedo <= 1 is not assumed).
constexpr double kPiExact = 3.14159265358979323846;

struct ColourBounds {
  double perShadow = 0, colour = 0;
};
inline ColourBounds colourBounds(const RaycastSetup& s) {
  const PhongParams& p = s.phong;
  const double radiance = std::max(
      {double(s.light.radiance.x), double(s.light.radiance.y), double(s.light.radiance.z), 0.0});
  double albedoMax = 0;
  for (int j = 0; j < s.transfer.size; ++j)
    for (int c = 0; c < 3; ++c)
      albedoMax = std::max(albedoMax, std::abs(double(s.transfer.texels[j][c])));
  ColourBounds b;
  if (!p.enabled) {
    b.colour = albedoMax;
    return b;
  }
  // Meshes are Phong-lit in every model, so Phong's bound always counts.
  b.perShadow = (double(p.diffuse) * albedoMax + double(p.specular)) * radiance;
  if (p.model == ShadingModel::EmissionAbsorption) {
    b.colour = albedoMax;
    return b;
  }
  if (p.model == ShadingModel::SingleScattering) {
    // HG's largest value, at cos = sign(g): (1 + |g|) / (4 pi (1 - |g|)^2).
    const double g = std::abs(double(p.anisotropy));
    const double scattering = albedoMax * radiance * (1 + g) / (4 * kPiExact * (1 - g) * (1 - g));
    b.colour = double(p.ambient) * albedoMax + scattering;
    b.perShadow = std::max(b.perShadow, scattering);
    return b;
  }
  b.colour = double(p.ambient) * albedoMax + b.perShadow;
  return b;
}

// Whether the shadow factor scales any term of a volume sample's colour (emission-absorption and
// shading off have none: exact mode then evaluates no shadow for the colour).
inline bool shadowScalesColour(const PhongParams& p) {
  return p.enabled && p.model != ShadingModel::EmissionAbsorption;
}

// The Henyey-Greenstein phase function in double (common.h's, for exact mode).
inline double phaseHenyeyGreensteinExact(double g, double cosTheta) {
  const double base = 1 + g * g - 2 * g * cosTheta;
  return (1 - g * g) / (4 * kPiExact * base * std::sqrt(base));
}

// The result of castRayExact beside the pixel: the colour's error estimate.
struct ExactPixel {
  PixelResult result;
  double error = 0;          // per colour channel (max over R, G, B, A)
  double unresolved = 0;     // the part of `error` bounding steps whose 0/1 shadow is unresolved
  bool budgetSpent = false;  // refinementBudget splits were spent before the bound was met
};

// One quadrature step [v0, v1] of a smooth run at the 7 Kronrod nodes: optical depth (K7, and
// |K7 - G3|) and each node's colour weight T(node) sigma dt, relative to the step's entry, by
// spectral integration (wG on G3's nodes, 0 elsewhere).
struct StepNodes {
  double t[7], g[7], wK[7], wG[7];
  glm::dvec4 rgba[7];
  double tauK = 0, tauErr = 0;
};

// A shaded sample split by the shadow factor: colour = ambient + S lit (lit >= 0: the table's
// colours and the light's are validated non-negative).
struct ShadeParts {
  glm::dvec3 ambient{0}, lit{0};
};

// `shadow(dvec3 pWorld, double error)` returns the technique's exact S as an Estimate to
// absolute error `error`; `stop` ends the integral at an opaque mesh and puts its colour behind.
//
// With e.stepShadow (S in {0, 1}) a step is bisected on its optical depth and ambient colour
// alone (smooth on a run: S's jumps and the lit colour's kinks cost no bisection depth) and S is
// then found at its ends and nodes.
// Nodes and ends that agree settle the step (S is taken as constant between agreeing points: a
// shadow that enters and leaves between two of them, less than 0.22 of a step wide, is not
// seen; the light path at each point is exact). A step
// whose nodes differ is unresolved: its lit part lies in [0, L], L its unshadowed lit integral,
// so |true - estimate| <= max(E, L - E) + the quadrature error of L, E the node estimate (and
// where the lit colour itself misses its budget, L is replaced by its bound, the step's opacity
// times dc/dS). The unresolved steps are refined largest bound first (a priority queue: the work
// goes where the error is) until their summed bound is below the shadow share of the requested
// error or refinementBudget splits are spent; the bound left is part of the pixel's estimate.
template <class ShadowFn>
ExactPixel castRayExact(const RaycastSetup& s, const ExactRaycastSetup& e, vec3 originWorld,
                        vec3 dirWorld, ShadowFn&& shadow, const RayStop& stop = {},
                        ExactCounters* counters = nullptr) {
  using glm::dvec3;
  using glm::dvec4;
  using R = GaussKronrod7;
  ExactPixel px;
  PixelResult& out = px.result;
  const dvec4 behind(stop.behind ? *stop.behind : s.background);
  const dvec3 o(originWorld), d(dirWorld);
  const PhongParams& p = s.phong;
  const ColourBounds bounds = colourBounds(s);
  const double dColourdS = bounds.perShadow;
  // At least 1: the opacity channel's error is T times the optical depth's.
  const double cMax = std::max({1.0, bounds.colour, std::abs(behind.r), std::abs(behind.g),
                                std::abs(behind.b), std::abs(behind.a)});
  const double shadowError = dColourdS > 0 ? kRayShadowShare * e.error / dColourdS : e.error;
  const bool stepShadow = e.stepShadow && shadowScalesColour(p);
  double tau = 0, error = 0;
  dvec3 C(0);
  int steps = 0;
  double tNear, tFar;
  if (boxIntervalExact(s, o, d, tNear, tFar)) {
    const dvec3 dims(s.volume.dims), boxMin(s.boxMinWorld), boxMax(s.boxMaxWorld);
    const dvec3 uO = (o - boxMin) / (boxMax - boxMin) * dims - 0.5,
                uD = d / (boxMax - boxMin) * dims;
    const double tStart = std::max(tNear, 0.0);
    const double tEnd = std::min(tFar, double(stop.tStopWorld));
    const double budgetPerWorld =
        tEnd > tStart ? kRayQuadratureShare * e.error / (tEnd - tStart) : 0.0;
    const SpectralIntegration& Q = spectralIntegration();
    ExactCounters local;

    // Single scattering at pWorld (common.h's shadeSingleScattering in double).
    auto scatterAt = [&](const dvec3& albedo, const dvec3& pWorld) {
      const dvec3 toLightRaw =
          s.light.directional ? dvec3(s.light.toLightWorld) : dvec3(s.light.positionWorld) - pWorld;
      const double toLightLength = glm::length(toLightRaw);
      const double phase =
          toLightLength > 0 ? phaseHenyeyGreensteinExact(double(p.anisotropy),
                                                         -glm::dot(toLightRaw / toLightLength, -d))
                            : 1 / (4 * kPiExact);
      ShadeParts sh;
      sh.ambient = double(p.ambient) * albedo;
      sh.lit = phase * albedo * dvec3(s.light.radiance);
      return sh;
    };
    // The shaded colour at ray parameter t, split by the shadow factor (not evaluated here).
    auto shadeAt = [&](double t, dvec4 rgba) {
      const dvec3 albedo(rgba);
      ShadeParts sh;
      if (!shadowScalesColour(p)) {
        sh.ambient = albedo;
        return sh;
      }
      const dvec3 u = uO + t * uD, pWorld = o + t * d;
      if (p.model == ShadingModel::SingleScattering) return scatterAt(albedo, pWorld);
      dvec3 g;
      for (int k = 0; k < 3; ++k) {
        dvec3 h(0);
        h[k] = 1;
        g[k] = (fieldAtTexel(s.volume, u + h) - fieldAtTexel(s.volume, u - h)) /
               (2 * double(s.spacingWorld[k]));
      }
      // A point light on the sample: a zero direction, lit as if facing it (shadePhong's rule).
      const dvec3 toLightRaw =
          s.light.directional ? dvec3(s.light.toLightWorld) : dvec3(s.light.positionWorld) - pWorld;
      const double toLightLength = glm::length(toLightRaw);
      const dvec3 toLight = toLightLength > 0 ? toLightRaw / toLightLength : dvec3(0);
      double len = glm::length(g), nDotL = 1, rDotV = 0;
      if (len > double(kMinGradientMagnitude) && toLightLength > 0) {
        dvec3 n = -g / len;
        nDotL = std::max(glm::dot(n, toLight), 0.0);
        dvec3 r = 2 * glm::dot(n, toLight) * n - toLight;
        rDotV = std::max(glm::dot(r, -d), 0.0);
      }
      double highlight = p.specular > 0 && (rDotV > 0 || p.shininess == 0)
                             ? std::pow(rDotV, double(p.shininess))
                             : 0.0;
      sh.ambient = double(p.ambient) * albedo;
      sh.lit = (double(p.diffuse) * nDotL * albedo + dvec3(double(p.specular) * highlight)) *
               dvec3(s.light.radiance);
      return sh;
    };
    auto shadowAt = [&](double t) {
      return shadowScalesColour(p) ? Estimate(shadow(o + t * d, shadowError)) : Estimate{1.0, 0.0};
    };

    auto sampleStep = [&](const CellRun& run, const RunMap& map, double v0, double v1,
                          StepNodes& n) {
      const double h = 0.5 * (v1 - v0), m = 0.5 * (v0 + v1);
      for (int i = 0; i < 7; ++i) {
        const double v = m + h * R::node[i];
        n.t[i] = map.t(v);
        n.rgba[i] = transferAt(s.transfer, run.field(n.t[i]));
        n.g[i] = extinction(std::clamp(n.rgba[i].a, 0.0, 1.0), e.referenceStepWorld) * map.dtdv(v);
      }
      local.evaluations += 7;
      double tauK = 0, tauG = 0;
      for (int i = 0; i < 7; ++i) tauK += R::kronrod[i] * n.g[i], tauG += R::gauss[i] * n.g[i];
      n.tauK = h * tauK;
      n.tauErr = std::abs(h * tauK - h * tauG);
    };
    // The colour weights, once a step is accepted on its optical depth.
    auto weighStep = [&](double v0, double v1, StepNodes& n) {
      const double h = 0.5 * (v1 - v0);
      for (int i = 0; i < 7; ++i) {
        n.wK[i] = n.wG[i] = 0;
        if (n.g[i] <= 0) continue;
        double tauI = 0;
        for (int j = 0; j < 7; ++j) tauI += Q.k7[i][j] * n.g[j];
        n.wK[i] = R::kronrod[i] * h * std::exp(-h * tauI) * n.g[i];
        if (R::gauss[i] > 0) {
          const int gi = i / 2;  // G3 node index: nodes 1, 3, 5
          double tauG3 = 0;
          for (int j = 0; j < 3; ++j) tauG3 += Q.g3[gi][j] * n.g[2 * j + 1];
          n.wG[i] = R::gauss[i] * h * std::exp(-h * tauG3) * n.g[i];
        }
      }
    };
    auto maxAbs = [](dvec3 v) { return std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)}); };

    // An unresolved step of a 0/1 shadow, with what it put into C and `error`.
    struct Pending {
      double bound;  // |true - estimate| of its lit part
      CellRun run;
      RunMap map;
      double v0, v1, T0;
      dvec3 contribution;
      double settledError;  // its error outside the bound (quadrature of the smooth parts)
      bool operator<(const Pending& b) const { return bound < b.bound; }
    };
    std::priority_queue<Pending> pending;
    double unresolved = 0;
    struct {
      double t = -INFINITY, S = 0;
    } lastEnd;  // the last step's far end and its S

    // A step's |K7 - G3| of the ambient part (smooth on a run) and of the unshadowed lit part
    // (Phong's clamp of n.L and its gradient threshold put kinks and jumps in it).
    struct PartErrors {
      double ambient = 0, lit = 0;
    };
    auto shadeParts = [&](const StepNodes& n, ShadeParts(&sh)[7]) {
      dvec3 aK(0), aG(0), lK(0), lG(0);
      for (int i = 0; i < 7; ++i) {
        if (n.g[i] <= 0) continue;
        sh[i] = shadeAt(n.t[i], n.rgba[i]);
        aK += n.wK[i] * sh[i].ambient, aG += n.wG[i] * sh[i].ambient;
        lK += n.wK[i] * sh[i].lit, lG += n.wG[i] * sh[i].lit;
      }
      return PartErrors{maxAbs(aK - aG), maxAbs(lK - lG)};
    };

    // A 0/1-shadow step [v0, v1] accepted on its optical depth and ambient part, entered with
    // transmittance T0. Its lit part is settled when S agrees at its ends and nodes and the
    // quadrature meets the step's budget; else it is queued with a bound that needs neither:
    //  - S differs, lit smooth: the true lit part lies in [0, L], L the unshadowed lit integral
    //    (K7, within |K7 - G3|), and so does the node estimate E: max(E, L - E) + |K7 - G3|;
    //  - lit not resolved: the lit integrand lies in [0, dc/dS] and its weight, the step's
    //    opacity T0 (1 - e^{-tau}), is known to tau's error: max(E, Lmax - E).
    auto shadowStep = [&](const CellRun& run, const RunMap& map, double v0, double v1, double T0,
                          const StepNodes& n, const ShadeParts(&sh)[7], PartErrors pe) {
      // S at the step's ends too: a jump between two steps is inside neither's nodes. The end a
      // step shares with the one before is found once.
      const double tA = map.t(v0), tB = map.t(v1);
      const double sA = tA == lastEnd.t ? lastEnd.S : shadowAt(tA).value;
      const double sB = shadowAt(tB).value;
      lastEnd = {tB, sB};
      double S[7] = {};
      bool agree = sA == sB;
      for (int i = 0; i < 7; ++i) {
        if (n.g[i] <= 0) continue;
        S[i] = shadowAt(n.t[i]).value;
        agree = agree && S[i] == sA;
      }
      dvec3 amb(0), lit(0), litS(0);
      for (int i = 0; i < 7; ++i) {
        if (n.g[i] <= 0) continue;
        amb += n.wK[i] * sh[i].ambient;
        lit += n.wK[i] * sh[i].lit;
        litS += n.wK[i] * S[i] * sh[i].lit;
      }
      const double allowed = budgetPerWorld * (map.b - map.a) * (v1 - v0);
      const bool litResolved = T0 * pe.lit <= 0.5 * allowed;
      const dvec3 contribution = T0 * (amb + litS);
      const double settledError =
          T0 * (pe.ambient + n.tauErr * cMax + (agree && litResolved ? pe.lit : 0.0));
      C += contribution;
      error += settledError;
      if (agree && litResolved) return;
      const dvec3 E = T0 * litS;
      double b;
      if (litResolved) {
        const dvec3 L = T0 * lit;
        b = std::max(maxAbs(E), maxAbs(L - E)) + T0 * pe.lit;
      } else {
        const double Lmax = T0 * (-std::expm1(-n.tauK) + n.tauErr) * dColourdS;
        b = std::max(maxAbs(E), maxAbs(dvec3(Lmax) - E));
      }
      pending.push({b, run, map, v0, v1, T0, contribution, settledError});
      unresolved += b;
    };

    // One step [v0, v1] of a smooth run (in its map's variable), bisected until it meets its
    // budget; false ends the ray.
    auto stepOver = [&](const CellRun& run, const RunMap& map, double v0, double v1, int depth,
                        auto&& self) -> bool {
      StepNodes n;
      sampleStep(run, map, v0, v1, n);
      const double m = 0.5 * (v0 + v1);
      const double T0 = std::exp(-tau), allowed = budgetPerWorld * (map.b - map.a) * (v1 - v0);
      auto bisect = [&] {
        if (!self(run, map, v0, m, depth + 1, self)) return false;
        return self(run, map, m, v1, depth + 1, self);
      };
      // Stage 1: the optical depth alone (cheap: no shading) decides most bisections.
      if (depth < kMaxRayDepth && (n.tauK > kMaxStepDepth || T0 * n.tauErr * cMax > 0.5 * allowed))
        return bisect();
      // Stage 2: colours, with the optical depth to each node by spectral integration.
      weighStep(v0, v1, n);
      if (stepShadow) {
        ShadeParts sh[7];
        const PartErrors pe = shadeParts(n, sh);
        if (depth < kMaxRayDepth && T0 * pe.ambient > 0.5 * allowed) return bisect();
        shadowStep(run, map, v0, v1, T0, n, sh, pe);
      } else {
        dvec3 CK(0), CG(0);
        double shadowErr = 0;
        for (int i = 0; i < 7; ++i) {
          if (n.g[i] <= 0) continue;
          const ShadeParts sh = shadeAt(n.t[i], n.rgba[i]);
          const Estimate S = shadowAt(n.t[i]);
          const dvec3 c = sh.ambient + S.value * sh.lit;
          CK += n.wK[i] * c;
          CG += n.wG[i] * c;
          shadowErr += n.wK[i] * S.error * dColourdS;
        }
        const double CErr = maxAbs(CK - CG);
        if (depth < kMaxRayDepth && T0 * CErr > 0.5 * allowed) return bisect();
        C += T0 * CK;
        error += T0 * (CErr + n.tauErr * cMax + shadowErr);
      }
      tau += n.tauK;
      ++steps;
      // Early stop: nothing behind can change the pixel by more than T c_max.
      if (std::exp(-tau) * cMax < kRayTruncationShare * e.error) {
        error += std::exp(-tau) * cMax;
        return false;
      }
      return true;
    };

    walkCells(s, uO, uD, tStart, tEnd, true, [&](const CellRun& run) {
      return forEachSmoothRun(run, e.kinks->rgba, [&](double a, double b) {
        ++local.runs;
        const dvec4 ca = transferAt(s.transfer, run.field(a));
        const double aA = std::clamp(ca.a, 0.0, 1.0);
        const double aB = alphaAt(s.transfer, run.field(b));
        const double aMid = alphaAt(s.transfer, run.field(0.5 * (a + b)));
        local.evaluations += 3;
        if (aA <= 0 && aB <= 0 && aMid <= 0) return true;  // alpha is 0 over the whole run
        if (out.depth < 0) out.depth = Real(a);
        if (aMid >= 1) {
          // Infinite extinction: a surface at the run's entry takes all that is left.
          const ShadeParts sh = shadeAt(a, ca);
          const Estimate S = shadowAt(a);
          const double T0 = std::exp(-tau);
          C += T0 * (sh.ambient + S.value * sh.lit);
          error += T0 * S.error * dColourdS;
          tau = INFINITY;
          ++steps;
          return false;
        }
        return stepOver(run, runMap(a, b, aA, aB), 0.0, 1.0, 0, stepOver);
      });
    });

    // Refine the unresolved steps, largest bound first: each is replaced by its two halves.
    const double target = kRayShadowShare * e.error;
    int splits = 0;
    while (!pending.empty() && unresolved > target) {
      if (splits == e.refinementBudget) {
        px.budgetSpent = true;
        break;
      }
      ++splits;
      const Pending top = pending.top();
      pending.pop();
      unresolved -= top.bound;
      C -= top.contribution;
      error -= top.settledError;
      const double mid = 0.5 * (top.v0 + top.v1);
      double T0 = top.T0;
      for (const auto& [v0, v1] : {std::pair{top.v0, mid}, std::pair{mid, top.v1}}) {
        StepNodes n;
        sampleStep(top.run, top.map, v0, v1, n);
        weighStep(v0, v1, n);
        ShadeParts sh[7];
        shadowStep(top.run, top.map, v0, v1, T0, n, sh, shadeParts(n, sh));
        T0 *= std::exp(-n.tauK);
      }
    }
    // The bound left, summed afresh (the running sum is only the stopping test).
    px.unresolved = 0;
    for (; !pending.empty(); pending.pop()) px.unresolved += pending.top().bound;
    error += px.unresolved;
    if (counters) {
      counters->runs += local.runs;
      counters->evaluations += local.evaluations;
    }
  }
  out.samples = Real(steps);
  // -expm1, not 1 - exp: an optical depth of 1e-11 keeps its digits (1 - exp(-tau) in double
  // loses about 1e-16 / tau of them, 1e-5 relative there).
  const double T = std::exp(-tau), opacity = -std::expm1(-tau);
  out.opacity = Real(opacity);
  out.rgba = vec4(dvec4(C, opacity) + T * behind);
  px.error = error;
  return px;
}

}  // namespace vs
