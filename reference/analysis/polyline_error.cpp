#include "analysis/polyline_error.h"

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

// A vertex as the map stores it (floats), widened to double.
glm::dvec2 vertexAt(const TexelSamples& in, int k) {
  return glm::dvec2(double(float(in.t[size_t(k)])), double(float(in.alpha[size_t(k)])));
}

// The upper envelope of lines y = m x + c added in increasing slope order, queried anywhere
// (the convex hull trick): the max over k of the lines at x in O(log n).
class UpperEnvelope {
 public:
  void clear() { m_.clear(), c_.clear(); }
  void add(double m, double c) {
    // The last line is never the max once the new one overtakes the one before it first.
    while (m_.size() >= 2) {
      size_t l1 = m_.size() - 2, l2 = m_.size() - 1;
      if ((c_[l1] - c) * (m_[l2] - m_[l1]) > (c_[l1] - c_[l2]) * (m - m_[l1])) break;
      m_.pop_back(), c_.pop_back();
    }
    m_.push_back(m), c_.push_back(c);
  }
  double at(double x) const {
    // Along the envelope the lines' values at x rise, then fall.
    size_t lo = 0, hi = m_.size() - 1;
    while (lo < hi) {
      size_t mid = (lo + hi) / 2;
      if (value(mid, x) >= value(mid + 1, x))
        hi = mid;
      else
        lo = mid + 1;
    }
    return value(lo, x);
  }

 private:
  double value(size_t i, double x) const { return m_[i] * x + c_[i]; }
  std::vector<double> m_, c_;
};

// The chord error of every vertex pair: seg[a * n + b] = max over a < k <= b of
// |alpha_k - chord_ab(t_k)| = |r_k - s d_k| with r_k = alpha_k - y_a, d_k = t_k - t_a and s the
// chord's slope: the max of two envelopes of lines in s, built as b walks away from a.
std::vector<double> chordErrors(const TexelSamples& in) {
  const int n = in.size();
  std::vector<double> seg(size_t(n) * size_t(n), 0.0);
  UpperEnvelope above, below;  // max of r_k - s d_k (in x = -s), of s d_k - r_k (in x = s)
  for (int a = 0; a < n; ++a) {
    const glm::dvec2 va = vertexAt(in, a);
    above.clear(), below.clear();
    for (int b = a + 1; b < n; ++b) {
      const double d = double(in.t[size_t(b)]) - va.x, r = double(in.alpha[size_t(b)]) - va.y;
      above.add(d, r);
      below.add(d, -r);
      const glm::dvec2 vb = vertexAt(in, b);
      const double s = (vb.y - va.y) / (vb.x - va.x);
      seg[size_t(a) * size_t(n) + size_t(b)] = std::max({above.at(-s), below.at(s), 0.0});
    }
  }
  return seg;
}

double sampleError(const TexelSamples& in, int k, double p) {
  return std::abs(p - double(in.alpha[size_t(k)]));
}

}  // namespace

std::vector<double> optimalLinfFloor(const TexelSamples& in, int kMax) {
  const int n = in.size();
  std::vector<double> floor(static_cast<size_t>(kMax), 0.0);
  if (n == 0) return floor;
  // Before the first vertex a and past the last vertex b the polyline holds their alphas.
  std::vector<double> head(static_cast<size_t>(n)), tail(static_cast<size_t>(n));
  for (int a = 0; a < n; ++a) {
    double h = 0, tl = 0;
    const double va = vertexAt(in, a).y;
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
        for (int a = 0; a < b; ++a)
          e = std::min(e, std::max(best[size_t(a)], seg[size_t(a) * size_t(n) + size_t(b)]));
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

namespace {

// The polyline read as deepShadowAlpha reads it, in double.
double polylineAlphaDouble(const std::vector<glm::dvec2>& v, double d) {
  if (d <= v[0].x) return v[0].y;
  for (size_t k = 1; k < v.size(); ++k)
    if (d < v[k].x)
      return v[k - 1].y + (d - v[k - 1].x) * (v[k].y - v[k - 1].y) / (v[k].x - v[k - 1].x);
  return v.back().y;
}

}  // namespace

std::vector<double> bruteForceLinfFloor(const TexelSamples& in, int kMax) {
  const int n = in.size();
  std::vector<double> floor(static_cast<size_t>(kMax), n == 0 ? 0.0 : kInf);
  for (uint32_t mask = 1; n > 0 && mask < (uint32_t(1) << n); ++mask) {
    std::vector<glm::dvec2> v;
    for (int k = 0; k < n; ++k)
      if (mask & (uint32_t(1) << k)) v.push_back(vertexAt(in, k));
    if (int(v.size()) > kMax) continue;
    double e = 0;
    for (int k = 0; k < n; ++k)
      e = std::max(e, sampleError(in, k, polylineAlphaDouble(v, double(in.t[size_t(k)]))));
    for (int K = int(v.size()); K <= kMax; ++K)
      floor[size_t(K - 1)] = std::min(floor[size_t(K - 1)], e);
  }
  return floor;
}

}  // namespace vs
