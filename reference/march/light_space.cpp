#include "march/light_space.h"

#include "base/error.h"

namespace vs {

LightSpace makeLightSpace(const LightSetup& light, vec3 boxMinWorld, vec3 boxMaxWorld,
                          bool forMaps) {
  LightSpace ls;
  ls.directional = light.directional;
  ls.toLightWorld = light.toLightWorld;
  ls.positionWorld = light.positionWorld;
  ls.centreWorld = Real(0.5) * (boxMinWorld + boxMaxWorld);
  // A hair over the sphere radius so texel rays at the map's rim still start outside the box.
  ls.radius = Real(0.5) * glm::length(boxMaxWorld - boxMinWorld) * Real(1.001);
  if (ls.directional) {
    ls.forwardWorld = -light.toLightWorld;
  } else {
    vec3 d = ls.centreWorld - light.positionWorld;
    Real dist = stableLength(d);
    if (forMaps && !(dist > ls.radius))
      throw InputError("", "light.position",
                       "a point light must lie outside the volume's bounding sphere for shadow "
                       "maps (distance " +
                           std::to_string(double(dist)) + ", radius " +
                           std::to_string(double(ls.radius)) + ")");
    ls.forwardWorld = dist > 0 ? stableNormalize(d) : vec3(0, -1, 0);
    ls.tanHalfAngle = dist > ls.radius ? std::tan(std::asin(ls.radius / dist)) : Real(1);
    ls.distanceWorld = dist;
    ls.nearWorld = dist > ls.radius ? dist - ls.radius : Real(0);
  }
  vec3 helper = std::abs(ls.forwardWorld.y) < Real(0.9) ? vec3(0, 1, 0) : vec3(1, 0, 0);
  ls.rightWorld = glm::normalize(glm::cross(ls.forwardWorld, helper));
  ls.upWorld = glm::cross(ls.rightWorld, ls.forwardWorld);
  return ls;
}

}  // namespace vs
