#include "exact/exact_shadow.h"

#include <algorithm>
#include <cmath>

#include "exact/exact_walk.h"

namespace vs {
namespace {

using glm::dvec3;

// Shares of the requested error: the quadrature's and the early stop's.
constexpr double kQuadratureShare = 0.5;
constexpr double kTruncationShare = 0.5;
// Bisection depth of one smooth run: 2^-40 of a cell is far below double's resolution of a
// path, so a run that still misses its budget there is reported with its estimate.
constexpr int kMaxDepth = 40;
// An opaque run that ends within this many texels of a path's start is the start point's
// rounding, not material: a surface point found by solving the cubic for the transfer kink lies
// within about 1e-15 of a cell (plus the world position's rounding, 1e-16 relative), and a
// light path leaving it at a grazing angle theta meets the kink again after that distance over
// cos(theta); 1e-9 texels covers cos(theta) down to about 1e-5.
constexpr double kSurfaceContactTexels = 1e-9;

struct PathInTexels {
  dvec3 uO, uD;  // u(t) = uO + t uD, texel centres at integers
};

PathInTexels toTexels(const RaycastSetup& s, dvec3 pWorld, dvec3 dirWorld) {
  const dvec3 dims(s.volume.dims), boxMin(s.boxMinWorld), boxMax(s.boxMaxWorld);
  return {(pWorld - boxMin) / (boxMax - boxMin) * dims - 0.5, dirWorld / (boxMax - boxMin) * dims};
}

// The light path's direction and its part inside the box, in double (the twin of
// LightSpace::lightPath for a point given in double).
void lightPathExact(const RaycastSetup& s, const LightSpace& ls, dvec3 p, dvec3& dir, double& start,
                    double& length) {
  double limit = 1e300;
  if (ls.directional) {
    dir = glm::normalize(dvec3(ls.toLightWorld));
  } else {
    // A light on the point: an empty path (S = 1), as LightSpace::lightPath has it.
    dvec3 d = dvec3(ls.positionWorld) - p;
    limit = glm::length(d);
    dir = limit > 0 ? d / limit : dvec3(0);
  }
  double tNear, tFar;
  const bool hit = boxIntervalExact(s, p, dir, tNear, tFar);
  start = length = 0;
  if (hit) {
    length = std::min(tFar, limit);
    start = std::min(std::max(tNear, 0.0), length);
  }
}

// Rounding of the integrand, for the bisection's floor: the field along a run is a cubic in
// double (Horner on [0, 1], its coefficients expanded from float texels: a few ulp of the sum of
// their magnitudes), alpha is linear in it on a smooth run, and sigma = -ln(1 - alpha) turns an
// alpha error d into d / (1 - alpha), which grows without bound as alpha nears 1.
constexpr double kEpsilon = 0x1p-52;
constexpr double kFieldRoundingUlps = 8;  // the cubic's expansion and Horner, over [0, 1]
constexpr double kAlphaRoundingUlps = 2;  // the table's linear filter, a + w (c - a)
// A rule's estimate |K7 - G3| cannot resolve below the rounding of both rules' sums: a
// sub-interval whose estimate is within this factor of that noise is accepted (its estimate is
// still added to the reported error).
constexpr double kNoiseFloorFactor = 2;

// Optical depth over one smooth run, accumulated into `tau` with its estimate in `tauError`;
// `allowed` is the run's optical-depth budget, shared in proportion to v. The budget shrinks
// with the run's length while the integrand's rounding does not: on a run that ends a 1e-9 from
// a surface (alpha = 1 - 1e-9) the rounding alone misses a length-proportional budget at every
// depth, and bisection without a floor goes on to kMaxDepth everywhere (2^40 evaluations).
struct DepthIntegrator {
  const RaycastSetup& s;
  const ExactSetup& e;
  const CellRun& run;
  const RunMap& map;
  ExactCounters& counters;
  double alphaPerField = 0;  // alpha's slope in the field on this run (linear between kinks)

  double fieldRounding() const {
    const Cubic& q = run.q;
    return kFieldRoundingUlps * kEpsilon *
           (std::abs(q.c[0]) + std::abs(q.c[1]) + std::abs(q.c[2]) + std::abs(q.c[3]));
  }
  // sigma dt/dv at v, and in `noise` a bound on its rounding.
  double sigmaDt(double v, double alphaRounding, double& noise) const {
    ++counters.evaluations;
    const double t = map.t(v), dtdv = map.dtdv(v);
    const double alpha = alphaAt(s.transfer, run.field(t));
    const double sigma = extinction(alpha, e.referenceStepWorld);
    const double oneMinus = std::max(1 - std::min(alpha, kAlphaCap), kEpsilon);
    noise =
        (alphaRounding / (oneMinus * e.referenceStepWorld) + 2 * kEpsilon * sigma) * std::abs(dtdv);
    return sigma * dtdv;
  }
  // Returns K7 over [v0, v1], the estimate |K7 - G3| in `error` and the rounding of both rules'
  // sums in `noise`.
  double rule(double v0, double v1, double& error, double& noise) const {
    using R = GaussKronrod7;
    const double h = 0.5 * (v1 - v0), m = 0.5 * (v0 + v1);
    const double alphaRounding =
        kEpsilon * kAlphaRoundingUlps + std::abs(alphaPerField) * fieldRounding();
    double k = 0, g = 0, n = 0;
    for (int i = 0; i < R::kNodes; ++i) {
      double fNoise;
      double f = sigmaDt(m + h * R::node[i], alphaRounding, fNoise);
      k += R::kronrod[i] * f;
      g += R::gauss[i] * f;
      n += (R::kronrod[i] + R::gauss[i]) * fNoise;
    }
    error = h * std::abs(k - g);
    noise = h * n;
    return h * k;
  }
  void integrate(double v0, double v1, double allowed, double& tau, double& tauError,
                 int depth) const {
    double err, noise, value = rule(v0, v1, err, noise);
    if (err <= allowed * (v1 - v0) || err <= kNoiseFloorFactor * noise || depth >= kMaxDepth) {
      tau += value;
      tauError += err;
      return;
    }
    const double m = 0.5 * (v0 + v1);
    integrate(v0, m, allowed, tau, tauError, depth + 1);
    integrate(m, v1, allowed, tau, tauError, depth + 1);
  }
};

}  // namespace

double exactOpaqueVisibility(const RaycastSetup& s, const ExactSetup& e, dvec3 pWorld,
                             dvec3 dirWorld, double lengthWorld) {
  bool inside = false, first = true, shadowed = false;
  const PathInTexels path = toTexels(s, pWorld, dirWorld);
  // No empty-space skipping: the test is on intensity, which alpha-0 blocks may still exceed.
  walkCells(s, path.uO, path.uD, 0.0, lengthWorld, false, [&](const CellRun& run) {
    const Cubic& q = run.q;
    // Monotone pieces of the cubic, split at its critical points in (0,1).
    double xs[4];
    const int nx = monotoneBreaks(q, xs);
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

Estimate exactTransmittance(const RaycastSetup& s, const ExactSetup& e, dvec3 pWorld,
                            dvec3 dirWorld, double lengthWorld, double error,
                            ExactCounters* countersOut) {
  ExactCounters counters;
  double tau = 0, tauError = 0;
  bool opaque = false, stopped = false;
  // Below this transmittance nothing behind can move T by more than the early stop's share.
  const double stopBelow = kTruncationShare * error;
  const double budgetPerWorld = lengthWorld > 0 ? kQuadratureShare * error / lengthWorld : 0.0;
  const PathInTexels path = toTexels(s, pWorld, dirWorld);
  const double texelsPerWorld = glm::length(path.uD);
  const double contactWorld = texelsPerWorld > 0 ? kSurfaceContactTexels / texelsPerWorld : 0.0;
  walkCells(s, path.uO, path.uD, 0.0, lengthWorld, true, [&](const CellRun& run) {
    return forEachSmoothRun(run, e.kinks.alpha, [&](double a, double b) {
      ++counters.runs;
      const double aA = alphaAt(s.transfer, run.field(a)), aB = alphaAt(s.transfer, run.field(b));
      const double aMid = alphaAt(s.transfer, run.field(0.5 * (a + b)));
      counters.evaluations += 3;
      if (aMid >= 1) {
        // A path that starts on a surface (a primary ray's entry into alpha = 1, found to
        // rounding) may begin with a sliver of it: that sliver is the start point's rounding,
        // and the surface's S is the limit from outside, so it counts as no length.
        if (b <= contactWorld) return true;
        opaque = true;  // alpha is linear in the field here: 1 over the whole run
        return false;
      }
      if (aA == aB && aA == aMid) {
        tau += extinction(aA, e.referenceStepWorld) * (b - a);  // constant: exact
      } else {
        // The run's share of the budget, loosened by 1 / T: an optical-depth error d moves
        // the final T by at most T_final d <= T_here d.
        const RunMap map = runMap(a, b, aA, aB);
        const double fA = run.field(a), fB = run.field(b);
        const double alphaPerField = fB != fA ? (aB - aA) / (fB - fA) : 0.0;
        const DepthIntegrator integ{s, e, run, map, counters, alphaPerField};
        integ.integrate(0, 1, budgetPerWorld * (b - a) / std::exp(-tau), tau, tauError, 0);
      }
      if (std::exp(-tau) < stopBelow) {
        stopped = true;
        return false;
      }
      return true;
    });
  });
  if (countersOut) {
    countersOut->runs += counters.runs;
    countersOut->evaluations += counters.evaluations;
  }
  if (opaque) return {0.0, 0.0};
  const double T = std::exp(-tau);
  // |exp(-tau) - exp(-tau_true)| <= T (exp(|tau - tau_true|) - 1); an early stop leaves the
  // true T in [0, T].
  return {T, T * std::expm1(tauError) + (stopped ? T : 0.0)};
}

double exactShadowOpaque(const RaycastSetup& s, const LightSpace& ls, const ExactSetup& e,
                         vec3 pWorld) {
  dvec3 dir;
  double start, len;
  lightPathExact(s, ls, dvec3(pWorld), dir, start, len);
  return exactOpaqueVisibility(s, e, dvec3(pWorld) + start * dir, dir, len - start);
}

Estimate exactShadowTransmittance(const RaycastSetup& s, const LightSpace& ls, const ExactSetup& e,
                                  dvec3 pWorld, double error, ExactCounters* counters) {
  dvec3 dir;
  double start, len;
  lightPathExact(s, ls, pWorld, dir, start, len);
  return exactTransmittance(s, e, pWorld + start * dir, dir, len - start, error, counters);
}

}  // namespace vs
