// @brief The continuous quantities the shadow techniques approximate ("exact" mode):
// - opaque ("B"): visibility is 0 when the trilinear field along the light path crosses tau
//   upwards anywhere in (0, len]. In each texel cell the field along a ray is a cubic; its
//   crossings are found exactly by splitting at the cubic's critical points (double precision).
// - semi-transparent ("A"): transmittance T = exp(-integral of sigma) with extinction
//   sigma = -ln(1 - a(f)) / dt_ref, a the transfer-function alpha per reference step. The
//   optical depth is integrated on each smooth run (exact_walk.h): a constant alpha exactly, else
//   adaptive G3/K7 to a share of the requested error; alpha = 1 is infinite extinction (T = 0 at
//   once); the path stops once T is below what the requested error can see.
// Error bound (a posteriori, for the model in double): |T - T_true| <= error, where
// error = T (exp(sum of |K7 - G3|) - 1) + T_stop (the transmittance at an early stop, else 0).
// The model is the renderer's: trilinear texels and the transfer table with linear filtering.
#pragma once

#include <cstdint>

#include "kernels/common.h"
#include "exact/exact_field.h"
#include "march/light_space.h"
#include "march/raycaster.h"

namespace vs {

// The requested absolute error on S and on each colour channel (`--exact-error`).
constexpr double kDefaultExactError = 1e-5;

struct ExactSetup {
  double tau = 0.5;
  double referenceStepWorld = 1;  // dt_ref
  TransferKinks kinks;            // of the frame's transfer table
};

// A value with its a-posteriori error estimate.
struct Estimate {
  double value = 0, error = 0;
};

// Work done, for the cost tests: smooth runs visited and integrand evaluations.
struct ExactCounters {
  uint64_t runs = 0, evaluations = 0;
};

// Along pWorld + s * dirWorld, s in [0, lengthWorld].
double exactOpaqueVisibility(const RaycastSetup& s, const ExactSetup& e, glm::dvec3 pWorld,
                             glm::dvec3 dirWorld, double lengthWorld);
// Transmittance to absolute error `error`.
Estimate exactTransmittance(const RaycastSetup& s, const ExactSetup& e, glm::dvec3 pWorld,
                            glm::dvec3 dirWorld, double lengthWorld, double error,
                            ExactCounters* counters = nullptr);

// The same along the light path from a point.
double exactShadowOpaque(const RaycastSetup& s, const LightSpace& ls, const ExactSetup& e,
                         vec3 pWorld);
Estimate exactShadowTransmittance(const RaycastSetup& s, const LightSpace& ls, const ExactSetup& e,
                                  glm::dvec3 pWorld, double error,
                                  ExactCounters* counters = nullptr);

}  // namespace vs
