#include "exact_raycast.h"

#include <algorithm>
#include <cmath>

#include "exact_field.h"

namespace vs {
namespace {

using glm::dvec3;
using glm::dvec4;

struct Integrand {
  const RaycastSetup& s;
  const ExactRaycastSetup& e;
  const std::function<double(vec3)>& shadow;
  dvec3 originWorld, dirWorld, uO, uD;
  // sigma and sigma * colour at ray parameter t.
  void operator()(double t, double& sigma, dvec3& emission) const {
    dvec3 u = uO + t * uD;
    dvec4 rgba = transferAt(s.transfer, fieldAtTexel(s.volume, u));
    double a = std::clamp(rgba.a, 0.0, 1.0);
    emission = dvec3(0);
    sigma = 0;
    if (a <= 0) return;
    // Opaque alpha is capped at 1 - 1e-9: extinction 20.7 per reference step keeps the ODE
    // finite and puts all but 1e-9 of the remaining radiance within one reference step.
    sigma = -std::log1p(-std::min(a, 1.0 - 1e-9)) / e.referenceStepWorld;
    dvec3 albedo(rgba);
    dvec3 color = albedo;
    const PhongParams& p = s.phong;
    if (p.enabled) {
      dvec3 g;
      for (int k = 0; k < 3; ++k) {
        dvec3 h(0);
        h[k] = 1;
        g[k] = (fieldAtTexel(s.volume, u + h) - fieldAtTexel(s.volume, u - h)) /
               (2 * double(s.spacingWorld[k]));
      }
      dvec3 pWorld = originWorld + t * dirWorld;
      dvec3 toLight = dvec3(s.light.toLight(vec3(pWorld)));
      double len = glm::length(g), nDotL = 1, rDotV = 0;
      if (len > double(kMinGradientMagnitude)) {
        dvec3 n = -g / len;
        nDotL = std::max(glm::dot(n, toLight), 0.0);
        dvec3 r = 2 * glm::dot(n, toLight) * n - toLight;
        rDotV = std::max(glm::dot(r, -dirWorld), 0.0);
      }
      double highlight = p.specular > 0 && (rDotV > 0 || p.shininess == 0)
                             ? std::pow(rDotV, double(p.shininess))
                             : 0.0;
      double S = shadow(vec3(pWorld));
      color = double(p.ambient) * albedo +
              S * (double(p.diffuse) * nDotL * albedo + dvec3(double(p.specular) * highlight)) *
                  dvec3(s.light.radiance);
    }
    emission = sigma * color;
  }
};

}  // namespace

PixelResult castRayExact(const RaycastSetup& s, const ExactRaycastSetup& e, vec3 originWorld,
                         vec3 dirWorld, const std::function<double(vec3)>& shadow,
                         const RayStop& stop) {
  PixelResult out;
  Real tNear, tFar;
  double tau = 0;
  dvec3 C(0);
  if (intersectBox(originWorld, dirWorld, s.boxMinWorld, s.boxMaxWorld, tNear, tFar)) {
    const dvec3 dims(s.volume.dims), boxMin(s.boxMinWorld), boxMax(s.boxMaxWorld);
    Integrand f{s, e, shadow, dvec3(originWorld), dvec3(dirWorld), {}, {}};
    f.uO = (f.originWorld - boxMin) / (boxMax - boxMin) * dims - 0.5;
    f.uD = f.dirWorld / (boxMax - boxMin) * dims;
    double t = std::max(double(tNear), 0.0);
    const double tEnd = std::min(double(tFar), double(stop.tStopWorld));
    double h = 0.25;
    int steps = 0;
    while (t < tEnd && std::exp(-tau) > 1e-12) {
      // The next texel-cell boundary: the integrand is smooth only inside a cell.
      dvec3 u = f.uO + t * f.uD;
      double tCell = tEnd;
      for (int a = 0; a < 3; ++a) {
        if (f.uD[a] > 1e-300) tCell = std::min(tCell, (std::floor(u[a]) + 1 - f.uO[a]) / f.uD[a]);
        if (f.uD[a] < -1e-300) tCell = std::min(tCell, (std::ceil(u[a]) - 1 - f.uO[a]) / f.uD[a]);
      }
      if (!(tCell > t)) tCell = std::min(tEnd, t + 1e-9);
      while (t < tCell) {
        double step = std::min(h, tCell - t);
        // Runge-Kutta-Fehlberg 4(5) on y = (tau, C): dtau = sigma, dC = exp(-tau) sigma c.
        static constexpr double c[6] = {0, 1.0 / 4, 3.0 / 8, 12.0 / 13, 1, 1.0 / 2};
        static constexpr double b5[6] = {16.0 / 135,      0,         6656.0 / 12825,
                                         28561.0 / 56430, -9.0 / 50, 2.0 / 55};
        static constexpr double b4[6] = {25.0 / 216, 0, 1408.0 / 2565, 2197.0 / 4104, -1.0 / 5, 0};
        static constexpr double A[6][5] = {
            {0, 0, 0, 0, 0},
            {1.0 / 4, 0, 0, 0, 0},
            {3.0 / 32, 9.0 / 32, 0, 0, 0},
            {1932.0 / 2197, -7200.0 / 2197, 7296.0 / 2197, 0, 0},
            {439.0 / 216, -8, 3680.0 / 513, -845.0 / 4104, 0},
            {-8.0 / 27, 2, -3544.0 / 2565, 1859.0 / 4104, -11.0 / 40}};
        double kTau[6];
        dvec3 kC[6];
        for (int i = 0; i < 6; ++i) {
          double tauI = tau;
          for (int j = 0; j < i; ++j) tauI += step * A[i][j] * kTau[j];
          double sigma;
          dvec3 emission;
          f(t + c[i] * step, sigma, emission);
          if (sigma > 0 && out.depth < 0) out.depth = Real(t + c[i] * step);
          kTau[i] = sigma;
          kC[i] = std::exp(-tauI) * emission;
        }
        double tau5 = 0, tau4 = 0;
        dvec3 C5(0), C4(0);
        for (int i = 0; i < 6; ++i) {
          tau5 += b5[i] * kTau[i], tau4 += b4[i] * kTau[i];
          C5 += b5[i] * kC[i], C4 += b4[i] * kC[i];
        }
        double T = std::exp(-tau);
        double err = step * std::max(std::abs(tau5 - tau4) * T,
                                     std::max({std::abs(C5.x - C4.x), std::abs(C5.y - C4.y),
                                               std::abs(C5.z - C4.z)}));
        double allowed = e.toleranceWorld * step;
        if (err <= allowed || step <= 1e-6) {
          t += step;
          tau += step * tau5;
          C += step * C5;
          ++steps;
        }
        double scale = err > 0 ? 0.9 * std::pow(allowed / err, 0.2) : 4.0;
        h = std::clamp(step * scale, 1e-6, 2.0);
      }
    }
    out.samples = Real(steps);
  }
  double opacity = 1 - std::exp(-tau);
  out.opacity = Real(opacity);
  dvec4 bg(stop.behind ? *stop.behind : s.background);
  out.rgba = vec4(dvec4(C, opacity) + (1 - opacity) * bg);
  return out;
}

}  // namespace vs
