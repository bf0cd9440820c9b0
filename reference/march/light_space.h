// @brief Light space: the frame the shadow maps are laid in, light distances, and the light
// path from a point. `lightFromWorld` is orthographic for a directional light (a near plane one
// bounding-sphere radius before the volume's centre) and perspective for a point light.
//
// Light distances are measured from the near surface of the scene's bounding sphere, not from
// the light: from the plane one radius before the centre (directional), or from the sphere about
// the light through the bounding sphere's nearest point (point light, distance - (D - radius),
// D the light's distance from the centre). Both run over [0, 2 radius] across the scene, so a
// float keeps them to the volume's own precision however far the light is (measured from a
// light 1e9 away a float distance has a 64-unit ulp). Everything is evaluated relative to the
// centre without cancellation, and with the scaled lengths of common.h, so no square overflows.
#pragma once

#include <cmath>

#include "kernels/common.h"
#include "march/raycaster.h"

namespace vs {

struct LightSpace {
  bool directional = true;
  vec3 toLightWorld{0, 1, 0};  // directional
  vec3 positionWorld{0};       // point
  vec3 centreWorld{0};         // the volume's centre
  Real radius = 1;             // the volume's bounding-sphere radius, world units
  // The map frame: forward points from the light into the scene.
  vec3 rightWorld{1, 0, 0}, upWorld{0, 1, 0}, forwardWorld{0, 0, -1};
  Real tanHalfAngle = 1;   // point light: half the map's opening angle
  Real distanceWorld = 0;  // point light: D, its distance from the centre
  // Point light: D - radius where D > radius (light distances start there), else 0.
  Real nearWorld = 0;

  // Point light: near - D, exactly (no rounding of D - radius back against D).
  Real nearMinusDistance() const { return nearWorld > Real(0) ? -radius : -distanceWorld; }

  // World distance of `pWorld` beyond the near surface (see the top of this file); it is the ray
  // parameter of the map's texel rays. Point light outside the sphere, with q = p - centre:
  // |p - L| - D = dot(q, q/D + 2 f) / (|q/D + f| + 1), which has no cancellation.
  Real lightDistance(vec3 pWorld) const {
    vec3 q = pWorld - centreWorld;
    if (directional) return glm::dot(q, forwardWorld) + radius;
    if (nearWorld > Real(0)) {
      vec3 qd = q / distanceWorld;
      return glm::dot(q, qd + Real(2) * forwardWorld) / (glm::length(qd + forwardWorld) + Real(1)) +
             radius;
    }
    return stableLength(pWorld - positionWorld);
  }
  // Continuous map coordinates of `pWorld`, texel centres at i + 0.5, for a map of `res`. For a
  // point light dot(p - L, f) = dot(q, f) + D and dot(p - L, right) = dot(q, right): the light's
  // own far-away position never enters a difference.
  vec2 mapFromWorld(vec3 pWorld, ivec3 res) const {
    vec3 q = pWorld - centreWorld;
    vec2 ndc = directional ? vec2(glm::dot(q, rightWorld), glm::dot(q, upWorld)) / radius
                           : vec2(glm::dot(q, rightWorld), glm::dot(q, upWorld)) /
                                 ((glm::dot(q, forwardWorld) + distanceWorld) * tanHalfAngle);
    return (ndc * Real(0.5) + Real(0.5)) * vec2(Real(res.x), Real(res.y));
  }
  // The ray through the centre of map texel (i, j); its parameter is the light distance. A point
  // light's ray has direction (f + w) / k, w = sx tan right + sy tan up, k = sqrt(1 + |w|^2), and
  // starts at L + near (f + w) / k = centre + (f (near - D - D (k - 1)) + w near) / k, with
  // D (k - 1) = D |w|^2 / (1 + k): every term is of the scene's size.
  void texelRay(int i, int j, ivec3 res, vec3& originWorld, vec3& dirWorld) const {
    Real sx = Real(2) * (Real(i) + Real(0.5)) / Real(res.x) - Real(1);
    Real sy = Real(2) * (Real(j) + Real(0.5)) / Real(res.y) - Real(1);
    if (directional) {
      originWorld =
          centreWorld + sx * radius * rightWorld + sy * radius * upWorld - radius * forwardWorld;
      dirWorld = forwardWorld;
    } else {
      vec3 w = sx * tanHalfAngle * rightWorld + sy * tanHalfAngle * upWorld;
      Real ww = glm::dot(w, w);
      Real k = std::sqrt(Real(1) + ww);
      Real kMinusOneD = distanceWorld * (ww / (Real(1) + k));
      originWorld =
          centreWorld + (forwardWorld * (nearMinusDistance() - kMinusOneD) + w * nearWorld) / k;
      dirWorld = (forwardWorld + w) / k;
    }
  }
  // Direction towards the light, and where the light path from the point runs inside the
  // volume box: from `startWorld` (0 inside the box, the entry distance for a point outside it,
  // such as a mesh surface) to `lengthWorld`; both 0 when it misses the box.
  void lightPath(const RaycastSetup& s, vec3 pWorld, vec3& dirWorld, Real& startWorld,
                 Real& lengthWorld) const {
    Real limit = Real(1e30);
    if (directional) {
      dirWorld = toLightWorld;
    } else {
      // A light on the point: zero length and direction, so the path is empty (S = 1).
      vec3 d = positionWorld - pWorld;
      limit = stableLength(d);
      dirWorld = stableNormalize(d);
    }
    Real tNear, tFar;
    startWorld = Real(0), lengthWorld = Real(0);
    if (intersectBox(pWorld, dirWorld, s.boxMinWorld, s.boxMaxWorld, tNear, tFar)) {
      lengthWorld = std::min(std::max(tFar, Real(0)), limit);
      startWorld = std::min(std::max(tNear, Real(0)), lengthWorld);
    }
  }
  // World distance from the point to the light along its light path (infinite: directional).
  Real distanceToLight(vec3 pWorld) const {
    return directional ? Real(1e30) : stableLength(positionWorld - pWorld);
  }
};

// With `forMaps`, throws InputError when a point light lies inside the volume's bounding
// sphere (no map frame can then see the whole volume); feelers need no frame.
LightSpace makeLightSpace(const LightSetup& light, vec3 boxMinWorld, vec3 boxMaxWorld,
                          bool forMaps);

}  // namespace vs
