// @brief The continuous quantities the shadow techniques approximate ("exact" mode):
// - opaque ("B"): visibility is 0 when the trilinear field along the light path crosses tau
//   upwards anywhere in (0, len]. In each texel cell the field along a ray is a cubic; its
//   crossings are found exactly by splitting at the cubic's critical points (double precision).
// - semi-transparent ("A"): transmittance exp(-integral of sigma) with extinction
//   sigma = -ln(1 - a(f)) / dt_ref, a the transfer-function alpha per reference step, integrated
//   by adaptive Simpson per cell to an absolute optical-depth tolerance (default 1e-9 per world
//   unit of path, so |T_exact - T| <= 1e-9 * len for the model).
// The model is the renderer's: trilinear texels and the transfer table with linear filtering.
#pragma once

#include "common.h"
#include "light_space.h"
#include "raycaster.h"

namespace vs {

struct ExactSetup {
  double tau = 0.5;
  double referenceStepWorld = 1;  // dt_ref
  double toleranceWorld = 1e-9;   // optical-depth error per world unit of path
};

// Along pWorld + s * dirWorld, s in [0, lengthWorld].
double exactOpaqueVisibility(const RaycastSetup& s, const ExactSetup& e, glm::dvec3 pWorld,
                             glm::dvec3 dirWorld, double lengthWorld);
double exactOpticalDepth(const RaycastSetup& s, const ExactSetup& e, glm::dvec3 pWorld,
                         glm::dvec3 dirWorld, double lengthWorld);

// The same along the light path from a point.
double exactShadowOpaque(const RaycastSetup& s, const LightSpace& ls, const ExactSetup& e,
                         vec3 pWorld);
double exactShadowTransmittance(const RaycastSetup& s, const LightSpace& ls, const ExactSetup& e,
                                vec3 pWorld);

}  // namespace vs
