// @brief The continuous emission-absorption integral along a primary ray ("exact" mode), the
// quantity the discrete march approximates:
//   C = integral of T(s) sigma(s) c(s) ds,  T(s) = exp(-integral_0^s sigma),
// sigma = -ln(1 - a(f)) / dt_ref from the transfer-function alpha per reference step, and c the
// Phong-shaded transfer-function colour with the exact shadow factor, all in double on the
// same trilinear field and transfer table. Integrated cell by cell (the field is a cubic in
// each texel cell along the ray) by an adaptive Runge-Kutta-Fehlberg 4(5) step with error
// control on (C, T): each step's local error is at most `tolerance` per world unit, so the
// colour's error is bounded by about tolerance * path length. Stops when T < 1e-12 (no
// early termination otherwise: the ideal has none). Alpha 1 is capped at 1 - 1e-9.
#pragma once

#include <functional>

#include "raycaster.h"

namespace vs {

struct ExactRaycastSetup {
  double referenceStepWorld = 1;
  double toleranceWorld = 1e-7;
};

// `shadow` returns S at a world point (the technique's exact shadow); `stop` ends the integral
// at an opaque mesh and puts its colour behind the volume.
PixelResult castRayExact(const RaycastSetup& s, const ExactRaycastSetup& e, vec3 originWorld,
                         vec3 dirWorld, const std::function<double(vec3)>& shadow,
                         const RayStop& stop = {});

}  // namespace vs
