#include "polyline_error.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace vs {

PolylineError polylineError(const glm::vec2* v, int count, const std::vector<Real>& t,
                            const std::vector<double>& target, double stepWorld) {
  PolylineError e;
  double sum = 0;
  for (size_t k = 0; k < t.size(); ++k) {
    double d = std::abs(double(deepShadowAlpha(v, count, t[k])) - target[k]);
    e.linf = std::max(e.linf, d);
    sum += d;
  }
  e.l1 = sum * stepWorld;
  return e;
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

glm::vec2 vertexAt(const TexelSamples& in, int k) {
  return glm::vec2(float(in.t[size_t(k)]), float(in.alpha[size_t(k)]));
}

double sampleError(const TexelSamples& in, int k, Real p) {
  return std::abs(double(p) - double(in.alpha[size_t(k)]));
}

// The chord error of every vertex pair: seg[a * n + b] = max over a < k <= b of the error at
// sample k of the two-vertex polyline (a, b), read by deepShadowAlpha as the full polyline reads
// the samples from one vertex up to the next (so a chain's error is exactly its polyline's in
// the float build; in a double build to the float rounding of the vertices' distances).
std::vector<double> chordErrors(const TexelSamples& in) {
  const int n = in.size();
  std::vector<double> seg(size_t(n) * size_t(n), 0.0);
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b) {
      const glm::vec2 v[2] = {vertexAt(in, a), vertexAt(in, b)};
      double m = 0;
      for (int k = a + 1; k <= b; ++k)
        m = std::max(m, sampleError(in, k, deepShadowAlpha(v, 2, in.t[size_t(k)])));
      seg[size_t(a) * size_t(n) + size_t(b)] = m;
    }
  return seg;
}

}  // namespace

std::vector<double> optimalLinfFloor(const TexelSamples& in, int kMax) {
  const int n = in.size();
  std::vector<double> floor(size_t(kMax), 0.0);
  if (n == 0) return floor;
  // Before the first vertex a and past the last vertex b the polyline holds their alphas.
  std::vector<double> head(static_cast<size_t>(n)), tail(static_cast<size_t>(n));
  for (int a = 0; a < n; ++a) {
    double h = 0, tl = 0;
    const Real va = Real(vertexAt(in, a).y);
    for (int k = 0; k <= a; ++k) h = std::max(h, sampleError(in, k, va));
    for (int k = a; k < n; ++k) tl = std::max(tl, sampleError(in, k, va));
    head[size_t(a)] = h, tail[size_t(a)] = tl;
  }
  const std::vector<double> seg = chordErrors(in);
  // best[b]: the least error over samples 0..b of a chain of at most j vertices ending at b.
  std::vector<double> best = head, next(static_cast<size_t>(n));
  for (int j = 1; j <= kMax; ++j) {
    if (j > 1) {
      for (int b = 0; b < n; ++b) {
        double e = best[size_t(b)];
        for (int a = 0; a < b; ++a) {
          double chain = std::max(best[size_t(a)], seg[size_t(a) * size_t(n) + size_t(b)]);
          e = std::min(e, chain);
        }
        next[size_t(b)] = e;
      }
      best.swap(next);
    }
    double f = kInf;
    for (int b = 0; b < n; ++b) f = std::min(f, std::max(best[size_t(b)], tail[size_t(b)]));
    floor[size_t(j - 1)] = f;
  }
  return floor;
}

std::vector<double> bruteForceLinfFloor(const TexelSamples& in, int kMax) {
  const int n = in.size();
  std::vector<double> floor(size_t(kMax), n == 0 ? 0.0 : kInf);
  std::vector<double> target(in.alpha.begin(), in.alpha.end());
  for (uint32_t mask = 1; n > 0 && mask < (uint32_t(1) << n); ++mask) {
    std::vector<glm::vec2> v;
    for (int k = 0; k < n; ++k)
      if (mask & (uint32_t(1) << k)) v.push_back(vertexAt(in, k));
    if (int(v.size()) > kMax) continue;
    double e = polylineError(v.data(), int(v.size()), in.t, target, 1.0).linf;
    for (int K = int(v.size()); K <= kMax; ++K)
      floor[size_t(K - 1)] = std::min(floor[size_t(K - 1)], e);
  }
  return floor;
}

}  // namespace vs
