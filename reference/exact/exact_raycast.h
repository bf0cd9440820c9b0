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
// kMaxStepDepth, in exact_raycast.cpp, per step) and the ray stops once T cannot change the
// pixel at the requested error, so the cost is bounded by ln(1 / error) whatever the
// extinction. A run with alpha = 1 is a surface: it composites T c at its entry and ends the ray.
//
// Error bound (a posteriori, per colour channel, for the model in double): the sum over steps
// of T_a (|C_K7 - C_G3| + |tau_K7 - tau_G3| c_max), plus the shadow factors' own estimates
// weighted by their share of the colour, plus T c_max at an early stop; c_max bounds any colour
// behind a point (shaded colour, mesh, background). For a 0/1 shadow (opaque techniques) the
// lit part of a step is either settled (as above) or bounded by its largest possible
// contribution (castRayExact below).
//
// The integrator is the class ExactRay in exact_raycast.cpp, one method per step; this header
// holds its entry point and the frame-wide bounds the renderer also reads.
#pragma once

#include <algorithm>
#include <cmath>

#include "base/function_ref.h"
#include "exact/exact_shadow.h"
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

// The result of castRayExact beside the pixel: the colour's error estimate.
struct ExactPixel {
  PixelResult result;
  double error = 0;          // per colour channel (max over R, G, B, A)
  double unresolved = 0;     // the part of `error` bounding steps whose 0/1 shadow is unresolved
  bool budgetSpent = false;  // refinementBudget splits were spent before the bound was met
};

// The technique's exact shadow factor S at a point, to an absolute error. Type-erased so that
// the integrator lives in the .cpp: each call walks a whole light path, thousands of integrand
// evaluations, against which one indirect call is nothing.
using ExactShadowFn = FunctionRef<Estimate(glm::dvec3 pWorld, double error)>;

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
ExactPixel castRayExact(const RaycastSetup& s, const ExactRaycastSetup& e, vec3 originWorld,
                        vec3 dirWorld, ExactShadowFn shadow, const RayStop& stop = {},
                        ExactCounters* counters = nullptr);

}  // namespace vs
