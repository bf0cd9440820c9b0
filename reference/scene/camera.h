// @brief Pinhole and orthographic cameras; one ray per pixel centre.
#pragma once

#include "kernels/real.h"
#include "scene/scene.h"

namespace vs {

struct Camera {
  bool orthographic = false;
  vec3 eyeWorld{0}, forwardWorld{0, 0, -1}, rightWorld{1, 0, 0}, upWorld{0, 1, 0};
  Real tanHalfFovY = 0;                // perspective
  Real halfWidth = 0, halfHeight = 0;  // orthographic, world units
  int width = 1, height = 1;

  // Ray through the centre of pixel (px, py), py = 0 the top row; dir is unit length, so ray
  // parameters are world distances (from the eye, or from the image plane when orthographic).
  void generateRay(int px, int py, vec3& originWorld, vec3& dirWorld) const {
    Real sx = (Real(2) * (Real(px) + Real(0.5)) / Real(width)) - Real(1);
    Real sy = Real(1) - (Real(2) * (Real(py) + Real(0.5)) / Real(height));
    if (orthographic) {
      originWorld = eyeWorld + sx * halfWidth * rightWorld + sy * halfHeight * upWorld;
      dirWorld = forwardWorld;
    } else {
      Real aspect = Real(width) / Real(height);
      originWorld = eyeWorld;
      dirWorld = glm::normalize(forwardWorld + sx * tanHalfFovY * aspect * rightWorld +
                                sy * tanHalfFovY * upWorld);
    }
  }
};

// Places the camera. The orbit's default distance makes the volume's bounding sphere fill the
// view; `azimuthOffsetDeg` turns the orbit (frame animation). Throws InputError when `up` is
// parallel to the view direction.
Camera makeCamera(const CameraDesc& desc, glm::dvec3 volumeExtentWorld, int width, int height,
                  double azimuthOffsetDeg = 0.0);

}  // namespace vs
