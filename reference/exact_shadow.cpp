#include "exact_shadow.h"

#include <algorithm>
#include <cmath>
#include <functional>

#include "exact_field.h"

namespace vs {
namespace {

using glm::dvec3;

// The field along one cell piece as a cubic in x in [0,1]: c[0] + c[1] x + c[2] x^2 + c[3] x^3,
// fitted through four samples (exact for a trilinear cell, up to rounding).
struct Cubic {
  double c[4];
  double operator()(double x) const { return c[0] + x * (c[1] + x * (c[2] + x * c[3])); }
};

Cubic fitCubic(double f0, double f1, double f2, double f3) {
  // Samples at x = 0, 1/3, 2/3, 1 (Newton form expanded).
  Cubic q;
  q.c[0] = f0;
  q.c[1] = (-11 * f0 + 18 * f1 - 9 * f2 + 2 * f3) / 2;
  q.c[2] = 9 * (2 * f0 - 5 * f1 + 4 * f2 - f3) / 2;
  q.c[3] = 9 * (-f0 + 3 * f1 - 3 * f2 + f3) / 2;
  return q;
}

// Calls piece(cubic, lengthWorld) for each run of the path inside one texel cell.
template <class Fn>
void forEachCell(const RaycastSetup& s, dvec3 pWorld, dvec3 dirWorld, double length, Fn&& piece) {
  const dvec3 dims(s.volume.dims), boxMin(s.boxMinWorld), boxMax(s.boxMaxWorld);
  const dvec3 u0 = (pWorld - boxMin) / (boxMax - boxMin) * dims - 0.5;
  const dvec3 du = dirWorld / (boxMax - boxMin) * dims;
  double sA = 0;
  while (sA < length) {
    // Next plane u = integer crossed after sA, on any axis (a midpoint test avoids sticking).
    double sB = length;
    dvec3 uA = u0 + sA * du;
    for (int a = 0; a < 3; ++a) {
      if (du[a] > 1e-300) sB = std::min(sB, (std::floor(uA[a]) + 1 - u0[a]) / du[a]);
      if (du[a] < -1e-300) sB = std::min(sB, (std::ceil(uA[a]) - 1 - u0[a]) / du[a]);
    }
    if (!(sB > sA)) sB = std::min(length, sA + 1e-9);
    auto f = [&](double x) { return fieldAtTexel(s.volume, u0 + (sA + x * (sB - sA)) * du); };
    if (!piece(fitCubic(f(0.0), f(1.0 / 3), f(2.0 / 3), f(1.0)), sB - sA)) return;
    sA = sB;
  }
}

double simpson(const std::function<double(double)>& g, double a, double b, double fa, double fm,
               double fb, double whole, double tol, int depth) {
  double m = 0.5 * (a + b), lm = 0.5 * (a + m), rm = 0.5 * (m + b);
  double flm = g(lm), frm = g(rm);
  double left = (m - a) / 6 * (fa + 4 * flm + fm), right = (b - m) / 6 * (fm + 4 * frm + fb);
  double delta = left + right - whole;
  if (depth <= 0 || std::abs(delta) <= 15 * tol) return left + right + delta / 15;
  return simpson(g, a, m, fa, flm, fm, left, tol / 2, depth - 1) +
         simpson(g, m, b, fm, frm, fb, right, tol / 2, depth - 1);
}

}  // namespace

double exactOpaqueVisibility(const RaycastSetup& s, const ExactSetup& e, dvec3 pWorld,
                             dvec3 dirWorld, double lengthWorld) {
  bool inside = false, first = true, shadowed = false;
  forEachCell(s, pWorld, dirWorld, lengthWorld, [&](const Cubic& q, double) {
    // Monotone pieces of the cubic, split at its critical points in (0,1).
    double xs[4] = {0, 1, 1, 1};
    int nx = 1;
    double A = 3 * q.c[3], B = 2 * q.c[2], C = q.c[1];
    if (std::abs(A) > 1e-300) {
      double disc = B * B - 4 * A * C;
      if (disc >= 0) {
        double r = std::sqrt(disc);
        for (double x : {(-B - r) / (2 * A), (-B + r) / (2 * A)})
          if (x > 0 && x < 1) xs[nx++] = x;
      }
    } else if (std::abs(B) > 1e-300) {
      double x = -C / B;
      if (x > 0 && x < 1) xs[nx++] = x;
    }
    if (nx == 3 && xs[2] < xs[1]) std::swap(xs[1], xs[2]);
    xs[nx++] = 1;
    for (int k = 0; k < nx; ++k) {
      double g = q(xs[k]) - e.tau;
      if (first) {
        inside = g >= 0;  // starting in occluding material is no crossing yet
        first = false;
        continue;
      }
      if (inside && g < 0)
        inside = false;
      else if (!inside && g >= 0) {
        shadowed = true;
        return false;
      }
    }
    return true;
  });
  return shadowed ? 0.0 : 1.0;
}

double exactOpticalDepth(const RaycastSetup& s, const ExactSetup& e, dvec3 pWorld, dvec3 dirWorld,
                         double lengthWorld) {
  double tau = 0;
  forEachCell(s, pWorld, dirWorld, lengthWorld, [&](const Cubic& q, double len) {
    auto sigma = [&](double x) {
      double a = std::clamp(transferAt(s.transfer, q(x)).a, 0.0, 1.0);
      // a = 1 is infinite extinction; this cap keeps the sum finite with T below 1e-300.
      return a >= 1.0 ? 1e300 : -std::log1p(-a) / e.referenceStepWorld;
    };
    double f0 = sigma(0), fm = sigma(0.5), f1 = sigma(1);
    double whole = (f0 + 4 * fm + f1) / 6;
    // Tolerance in local units: the piece's share of the path's optical-depth budget.
    tau += len * simpson(sigma, 0, 1, f0, fm, f1, whole, e.toleranceWorld, 40);
    return tau < 800;  // exp(-800) underflows: nothing more can change T
  });
  return tau;
}

double exactShadowOpaque(const RaycastSetup& s, const LightSpace& ls, const ExactSetup& e,
                         vec3 pWorld) {
  vec3 dir;
  Real start, len;
  ls.lightPath(s, pWorld, dir, start, len);
  dvec3 from = dvec3(pWorld) + double(start) * dvec3(dir);
  return exactOpaqueVisibility(s, e, from, dvec3(dir), double(len) - double(start));
}

double exactShadowTransmittance(const RaycastSetup& s, const LightSpace& ls, const ExactSetup& e,
                                vec3 pWorld) {
  vec3 dir;
  Real start, len;
  ls.lightPath(s, pWorld, dir, start, len);
  dvec3 from = dvec3(pWorld) + double(start) * dvec3(dir);
  return std::exp(-exactOpticalDepth(s, e, from, dvec3(dir), double(len) - double(start)));
}

}  // namespace vs
