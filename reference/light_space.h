// @brief Light space: the frame the shadow maps are laid in, light distances, and the light
// path from a point. `lightFromWorld` is orthographic for a directional light (a near plane one
// bounding-sphere radius before the volume's centre) and perspective for a point light.
#pragma once

#include <cmath>

#include "common.h"
#include "raycaster.h"

namespace vs {

struct LightSpace {
  bool directional = true;
  vec3 toLightWorld{0, 1, 0};  // directional
  vec3 positionWorld{0};       // point
  vec3 centreWorld{0};         // the volume's centre
  Real radius = 1;             // the volume's bounding-sphere radius, world units
  // The map frame: forward points from the light into the scene.
  vec3 rightWorld{1, 0, 0}, upWorld{0, 1, 0}, forwardWorld{0, 0, -1};
  Real tanHalfAngle = 1;  // point light: half the map's opening angle

  // World distance from the light (directional: from the near plane) to `pWorld`; it is the
  // ray parameter of the map's texel rays.
  Real lightDistance(vec3 pWorld) const {
    if (directional) return glm::dot(pWorld - centreWorld, forwardWorld) + radius;
    return glm::length(pWorld - positionWorld);
  }
  // Continuous map coordinates of `pWorld`, texel centres at i + 0.5, for a map of `res`.
  vec2 mapFromWorld(vec3 pWorld, ivec3 res) const {
    vec3 q = pWorld - (directional ? centreWorld : positionWorld);
    vec2 ndc = directional ? vec2(glm::dot(q, rightWorld), glm::dot(q, upWorld)) / radius
                           : vec2(glm::dot(q, rightWorld), glm::dot(q, upWorld)) /
                                 (glm::dot(q, forwardWorld) * tanHalfAngle);
    return (ndc * Real(0.5) + Real(0.5)) * vec2(Real(res.x), Real(res.y));
  }
  // The ray through the centre of map texel (i, j); its parameter is the light distance.
  void texelRay(int i, int j, ivec3 res, vec3& originWorld, vec3& dirWorld) const {
    Real sx = Real(2) * (Real(i) + Real(0.5)) / Real(res.x) - Real(1);
    Real sy = Real(2) * (Real(j) + Real(0.5)) / Real(res.y) - Real(1);
    if (directional) {
      originWorld =
          centreWorld + sx * radius * rightWorld + sy * radius * upWorld - radius * forwardWorld;
      dirWorld = forwardWorld;
    } else {
      originWorld = positionWorld;
      dirWorld = glm::normalize(forwardWorld + sx * tanHalfAngle * rightWorld +
                                sy * tanHalfAngle * upWorld);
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
      vec3 d = positionWorld - pWorld;
      limit = glm::length(d);
      dirWorld = d / limit;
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
    return directional ? Real(1e30) : glm::length(positionWorld - pWorld);
  }
};

// With `forMaps`, throws InputError when a point light lies inside the volume's bounding
// sphere (no map frame can then see the whole volume); feelers need no frame.
LightSpace makeLightSpace(const LightSetup& light, vec3 boxMinWorld, vec3 boxMaxWorld,
                          bool forMaps);

}  // namespace vs
