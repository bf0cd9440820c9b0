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
// behind a point (shaded colour, mesh, background).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>

#include "exact_shadow.h"
#include "exact_walk.h"
#include "raycaster.h"

namespace vs {

struct ExactRaycastSetup {
  double referenceStepWorld = 1;
  double error = kDefaultExactError;  // requested absolute error on each colour channel
  const TransferKinks* kinks = nullptr;
};

// A step's optical depth at most this: exp(-tau) over the step stays within what the degree-6
// interpolant integrates to the requested error without wasted bisections.
constexpr double kMaxStepDepth = 2.0;
// Shares of the requested error: quadrature, early stop, shadow factors.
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
  b.perShadow = p.enabled ? (double(p.diffuse) * albedoMax + double(p.specular)) * radiance : 0.0;
  b.colour = p.enabled ? double(p.ambient) * albedoMax + b.perShadow : albedoMax;
  return b;
}

// The result of castRayExact beside the pixel: the colour's error estimate.
struct ExactPixel {
  PixelResult result;
  double error = 0;  // per colour channel (max over R, G, B, A)
};

// `shadow(dvec3 pWorld, double error)` returns the technique's exact S as an Estimate to
// absolute error `error`; `stop` ends the integral at an opaque mesh and puts its colour behind.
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

    // The shaded colour at ray parameter t, and the error of its shadow factor.
    auto colourAt = [&](double t, dvec4 rgba, double& sErr) {
      const dvec3 albedo(rgba);
      sErr = 0;
      if (!p.enabled) return albedo;
      const dvec3 u = uO + t * uD, pWorld = o + t * d;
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
      Estimate S = shadow(pWorld, shadowError);
      sErr = S.error;
      return double(p.ambient) * albedo +
             S.value *
                 (double(p.diffuse) * nDotL * albedo + dvec3(double(p.specular) * highlight)) *
                 dvec3(s.light.radiance);
    };

    // One step [v0, v1] of a smooth run (in its map's variable), bisected until it meets its
    // budget; false ends the ray.
    auto stepOver = [&](const CellRun& run, const RunMap& map, double v0, double v1, int depth,
                        auto&& self) -> bool {
      const double h = 0.5 * (v1 - v0), m = 0.5 * (v0 + v1);
      double t[7], sigma[7], g[7];  // g = sigma dt/dv
      dvec4 rgba[7];
      for (int i = 0; i < 7; ++i) {
        const double v = m + h * R::node[i];
        t[i] = map.t(v);
        rgba[i] = transferAt(s.transfer, run.field(t[i]));
        sigma[i] = extinction(std::clamp(rgba[i].a, 0.0, 1.0), e.referenceStepWorld);
        g[i] = sigma[i] * map.dtdv(v);
      }
      local.evaluations += 7;
      double tauK = 0, tauG = 0;
      for (int i = 0; i < 7; ++i) tauK += R::kronrod[i] * g[i], tauG += R::gauss[i] * g[i];
      tauK *= h, tauG *= h;
      const double T0 = std::exp(-tau), allowed = budgetPerWorld * (map.b - map.a) * (v1 - v0);
      const double tauErr = std::abs(tauK - tauG);
      auto bisect = [&] {
        if (!self(run, map, v0, m, depth + 1, self)) return false;
        return self(run, map, m, v1, depth + 1, self);
      };
      // Stage 1: the optical depth alone (cheap: no shading) decides most bisections.
      if (depth < kMaxRayDepth && (tauK > kMaxStepDepth || T0 * tauErr * cMax > 0.5 * allowed))
        return bisect();
      // Stage 2: colours, and the optical depth to each node by spectral integration.
      dvec3 CK(0), CG(0);
      double shadowErr = 0;
      for (int i = 0; i < 7; ++i) {
        if (g[i] <= 0) continue;
        double tauI = 0;
        for (int j = 0; j < 7; ++j) tauI += Q.k7[i][j] * g[j];
        double sErr;
        const dvec3 c = colourAt(t[i], rgba[i], sErr);
        const double w = h * std::exp(-h * tauI) * g[i];
        CK += R::kronrod[i] * w * c;
        shadowErr += R::kronrod[i] * w * sErr * dColourdS;
        if (R::gauss[i] > 0) {
          const int gi = i / 2;  // G3 node index: nodes 1, 3, 5
          double tauG3 = 0;
          for (int j = 0; j < 3; ++j) tauG3 += Q.g3[gi][j] * g[2 * j + 1];
          CG += R::gauss[i] * h * std::exp(-h * tauG3) * g[i] * c;
        }
      }
      const dvec3 dC = glm::abs(CK - CG);
      const double CErr = std::max({dC.x, dC.y, dC.z});
      if (depth < kMaxRayDepth && T0 * CErr > 0.5 * allowed) return bisect();
      C += T0 * CK;
      tau += tauK;
      error += T0 * (CErr + tauErr * cMax + shadowErr);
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
          double sErr;
          const dvec3 c = colourAt(a, ca, sErr);
          const double T0 = std::exp(-tau);
          C += T0 * c;
          error += T0 * sErr * dColourdS;
          tau = INFINITY;
          ++steps;
          return false;
        }
        return stepOver(run, runMap(a, b, aA, aB), 0.0, 1.0, 0, stepOver);
      });
    });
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
