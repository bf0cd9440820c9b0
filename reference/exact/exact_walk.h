// @brief The exact integrators' path decomposition and quadrature rule. A path is walked cell by
// cell (the field is an exact cubic in each texel cell), empty 8^3 blocks are jumped over, and
// each cell run is split where the field crosses a kink of the transfer table, so the integrand
// is smooth (analytic where alpha < 1) on every smooth run. Integrals over a run use the
// Gauss-Kronrod pair G3/K7: K7 is the value (exact for polynomials of degree 11), |K7 - G3| its
// error estimate (G3 is exact to degree 5, so the estimate is conservative for K7).
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "exact/exact_field.h"
#include "march/raycaster.h"

namespace vs {

// K7 nodes on [-1, 1]: G3's three (odd indices) interleaved with Kronrod's four.
struct GaussKronrod7 {
  static constexpr int kNodes = 7;
  static constexpr double node[7] = {
      -0.960491268708020283423507092629080, -0.774596669241483377035853079956480,
      -0.434243749346802558002071502844628, 0.0,
      0.434243749346802558002071502844628,  0.774596669241483377035853079956480,
      0.960491268708020283423507092629080};
  static constexpr double kronrod[7] = {
      0.104656226026467265193823857192073, 0.268488089868333440728569280666710,
      0.401397414775962222905051818618432, 0.450916538658474142345110087045571,
      0.401397414775962222905051818618432, 0.268488089868333440728569280666710,
      0.104656226026467265193823857192073};
  // G3's weights on the same nodes (0 where a node is Kronrod's alone).
  static constexpr double gauss[7] = {0, 5.0 / 9, 0, 8.0 / 9, 0, 5.0 / 9, 0};
};

// The parameter interval [tNear, tFar] of p + t dir inside the volume box, in double: the exact
// integrals start and end where the continuous ray does (the float slab test of the discrete
// march rounds a far camera's entry by its ulp, 6e-5 at 1000 units, an error the estimate does
// not hold). An axis the direction does not move along keeps the whole line or none of it.
// False when the line misses the box or the interval is empty.
inline bool boxIntervalExact(const RaycastSetup& s, glm::dvec3 p, glm::dvec3 dir, double& tNear,
                             double& tFar) {
  tNear = -1e300, tFar = 1e300;
  for (int a = 0; a < 3; ++a) {
    const double lo = double(s.boxMinWorld[a]), hi = double(s.boxMaxWorld[a]);
    if (std::abs(dir[a]) < 1e-300) {
      if (p[a] < lo || p[a] > hi) return false;
      continue;
    }
    const double t0 = (lo - p[a]) / dir[a], t1 = (hi - p[a]) / dir[a];
    tNear = std::max(tNear, std::min(t0, t1));
    tFar = std::min(tFar, std::max(t0, t1));
  }
  return tFar > tNear && tFar > 0;
}

// A run of a path inside one texel cell: the field is q((t - t0) / len) for t in [t0, t0 + len].
struct CellRun {
  Cubic q;
  double t0 = 0, len = 0;
  double field(double t) const { return q((t - t0) / len); }
};

// Where the path u(t) = uO + t uD (texel coordinates) leaves empty block b, in t (the double
// twin of raycaster.h's blockExit: border blocks own the clamped outside).
inline double blockExitExact(const EmptySpaceGrid& g, ivec3 b, glm::dvec3 uO, glm::dvec3 uD) {
  double tExit = 1e300;
  for (int a = 0; a < 3; ++a) {
    double lo = b[a] == 0 ? -1e300 : double(b[a] * g.blockSize);
    double hi = b[a] == g.blocks[a] - 1 ? 1e300 : double((b[a] + 1) * g.blockSize);
    if (uD[a] > 0) tExit = std::min(tExit, (hi - uO[a]) / uD[a]);
    if (uD[a] < 0) tExit = std::min(tExit, (lo - uO[a]) / uD[a]);
  }
  return tExit;
}

// Calls fn(const CellRun&) -> bool (false stops) for each cell run of t in [tStart, tEnd).
// With `skipEmpty` and an empty-space grid, blocks whose alpha is 0 everywhere are jumped over
// (exact: they add nothing to any alpha integral; not for intensity tests).
template <class Fn>
void walkCells(const RaycastSetup& s, glm::dvec3 uO, glm::dvec3 uD, double tStart, double tEnd,
               bool skipEmpty, Fn&& fn) {
  const EmptySpaceGrid* skip = skipEmpty ? s.skip : nullptr;
  // A cell step shorter than this (world units) is a plane crossed twice by rounding.
  constexpr double kMinStep = 1e-12;
  double tA = tStart;
  while (tA < tEnd) {
    glm::dvec3 uA = uO + tA * uD;
    double tB = tEnd;
    for (int a = 0; a < 3; ++a) {
      if (uD[a] > 1e-300) tB = std::min(tB, (std::floor(uA[a]) + 1 - uO[a]) / uD[a]);
      if (uD[a] < -1e-300) tB = std::min(tB, (std::ceil(uA[a]) - 1 - uO[a]) / uD[a]);
    }
    if (!(tB > tA + kMinStep)) tB = std::min(tEnd, tA + kMinStep);
    const glm::dvec3 uMid = uO + 0.5 * (tA + tB) * uD;
    if (skip) {
      ivec3 b = skip->blockOf(vec3(uMid));
      if (skip->isEmpty(b)) {
        tA = std::max(tB, std::min(tEnd, blockExitExact(*skip, b, uO, uD)));
        continue;
      }
    }
    CellRun run;
    run.t0 = tA;
    run.len = tB - tA;
    run.q = cellCubic(s.volume, ivec3(glm::floor(uMid)), uA, uO + tB * uD);
    if (!fn(run)) return;
    tA = tB;
  }
}

// The x in [lo, hi] where the monotone cubic q crosses v (q(lo) - v and q(hi) - v differ in
// sign): Newton steps kept inside the bracket, bisection where one would leave it.
inline double solveMonotone(const Cubic& q, double v, double lo, double hi) {
  const bool rising = q(hi) >= q(lo);
  double x = 0.5 * (lo + hi);
  for (int it = 0; it < 60 && hi - lo > 1e-15; ++it) {
    double g = q(x) - v;
    if (g == 0) return x;
    if ((g > 0) == rising)
      hi = x;
    else
      lo = x;
    double dq = q.derivative(x), next = dq != 0 ? x - g / dq : lo - 1;
    x = next > lo && next < hi ? next : 0.5 * (lo + hi);
  }
  return x;
}

// Splits a cell run at the cubic's critical points and where it crosses a kink, and calls
// The ends of the monotone pieces of q on [0, 1]: 0, the roots of q' inside (0, 1) in order,
// and 1, written to xs; returns their count (2 to 4).
inline int monotoneBreaks(const Cubic& q, double xs[4]) {
  xs[0] = 0, xs[1] = xs[2] = xs[3] = 1;
  int nx = 1;
  const double A = 3 * q.c[3], B = 2 * q.c[2], C = q.c[1];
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
  return nx;
}

// fn(tA, tB) -> bool on each smooth run in path order.
template <class Fn>
bool forEachSmoothRun(const CellRun& run, const std::vector<double>& kinks, Fn&& fn) {
  // Step 1: monotone pieces, split at the roots of q' in (0, 1).
  double xs[4];
  const int nx = monotoneBreaks(run.q, xs);
  // Step 2: in each monotone piece, the kinks strictly between its end values, in path order.
  double prev = 0;
  auto emit = [&](double x) {
    if (x <= prev) return true;
    bool go = fn(run.t0 + prev * run.len, run.t0 + x * run.len);
    prev = x;
    return go;
  };
  for (int k = 0; k + 1 < nx; ++k) {
    const double xa = xs[k], xb = xs[k + 1], qa = run.q(xa), qb = run.q(xb);
    auto first = std::upper_bound(kinks.begin(), kinks.end(), std::min(qa, qb));
    auto last = std::lower_bound(kinks.begin(), kinks.end(), std::max(qa, qb));
    if (qa <= qb) {
      for (auto it = first; it < last; ++it)
        if (!emit(solveMonotone(run.q, *it, xa, xb))) return false;
    } else {
      for (auto it = last; it > first; --it)
        if (!emit(solveMonotone(run.q, *(it - 1), xa, xb))) return false;
    }
    if (!emit(xb)) return false;
  }
  return true;
}

// A smooth run [a, b] in a quadrature variable v in [0, 1]. Where alpha comes near 1 at one end,
// sigma = -ln(1 - alpha) has a logarithmic (near-)singularity there, which polynomial rules
// resolve only by deep bisection; t = b - (b - a)(1 - v)^4 (or its mirror) clusters the nodes
// at that end and turns sigma dt into a continuous integrand vanishing like (1-v)^3 ln(1-v).
struct RunMap {
  double a = 0, b = 1;
  int cluster = 0;  // +1: towards b, -1: towards a, 0: linear
  double t(double v) const {
    if (cluster > 0) return b - (b - a) * pow4(1 - v);
    if (cluster < 0) return a + (b - a) * pow4(v);
    return a + (b - a) * v;
  }
  double dtdv(double v) const {
    if (cluster > 0) return 4 * (b - a) * pow3(1 - v);
    if (cluster < 0) return 4 * (b - a) * pow3(v);
    return b - a;
  }
  static double pow3(double x) { return x * x * x; }
  static double pow4(double x) { return (x * x) * (x * x); }
};

// Above this alpha at a run's end its sigma is treated as near-singular there (sigma > 6.9 per
// reference step); below it sigma is smooth enough for plain bisection.
constexpr double kSingularAlpha = 0.999;

inline RunMap runMap(double a, double b, double alphaA, double alphaB) {
  RunMap m;
  m.a = a;
  m.b = b;
  if (std::max(alphaA, alphaB) >= kSingularAlpha) m.cluster = alphaB >= alphaA ? 1 : -1;
  return m;
}

// Extinction per world unit of a transfer-function alpha per reference step. Alpha is capped
// at 1 - 2^-52 (sigma 36 per reference step): on a smooth run alpha reaches 1 only at an end,
// where the node map's dt/dv vanishes, and a node that rounds onto that end must give a finite
// 0 * sigma, not 0 * inf. Runs with alpha = 1 inside are opaque and never integrated.
constexpr double kAlphaCap = 1 - 0x1p-52;
inline double extinction(double alpha, double referenceStepWorld) {
  return -std::log1p(-std::min(alpha, kAlphaCap)) / referenceStepWorld;
}

}  // namespace vs
