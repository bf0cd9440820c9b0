#include "scene/camera.h"

#include <cmath>

#include "base/error.h"

namespace vs {

Camera makeCamera(const CameraDesc& d, glm::dvec3 extent, int width, int height,
                  double azimuthOffsetDeg) {
  Camera c;
  c.width = width;
  c.height = height;
  c.orthographic = d.type == "orthographic";
  const double radius = 0.5 * glm::length(extent);
  const double halfFov = glm::radians(d.fovDeg) * 0.5;
  glm::dvec3 eye;
  if (d.position) {
    eye = *d.position;
  } else {
    double az = glm::radians(d.azimuthDeg + azimuthOffsetDeg), el = glm::radians(d.elevationDeg);
    double dist = d.distance ? *d.distance
                             : (c.orthographic ? 3.0 * radius : 1.05 * radius / std::sin(halfFov));
    eye = d.lookAt +
          dist * glm::dvec3(std::cos(el) * std::sin(az), std::sin(el), std::cos(el) * std::cos(az));
  }
  glm::dvec3 fwd = glm::normalize(d.lookAt - eye);
  glm::dvec3 right = glm::cross(fwd, d.up);
  if (glm::length(right) < 1e-9 * glm::length(d.up))
    throw InputError("", "camera.up", "is parallel to the view direction");
  right = glm::normalize(right);
  glm::dvec3 up = glm::cross(right, fwd);
  c.eyeWorld = vec3(eye);
  c.forwardWorld = vec3(fwd);
  c.rightWorld = vec3(right);
  c.upWorld = vec3(up);
  c.tanHalfFovY = Real(std::tan(halfFov));
  double halfW = 0.5 * (d.orthoWidth ? *d.orthoWidth : 2.1 * radius);
  c.halfWidth = Real(halfW);
  c.halfHeight = Real(halfW * double(height) / double(width));
  return c;
}

}  // namespace vs
