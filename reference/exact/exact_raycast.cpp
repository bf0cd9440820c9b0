#include "exact/exact_raycast.h"

#include <vector>

namespace vs {
namespace {

// Q[i][j] = integral from -1 to x_i of the Lagrange polynomial l_j of the nodes x (n of them):
// l_j's monomial coefficients by multiplying out its factors, then integrated term by term.
template <int n>
void lagrangeIntegrals(const double* x, double (&q)[n][n]) {
  for (int j = 0; j < n; ++j) {
    std::vector<double> c(1, 1.0);  // coefficients of l_j, lowest power first
    for (int m = 0; m < n; ++m) {
      if (m == j) continue;
      const double scale = 1.0 / (x[j] - x[m]);
      std::vector<double> next(c.size() + 1, 0.0);
      for (size_t k = 0; k < c.size(); ++k) {
        next[k + 1] += c[k] * scale;
        next[k] -= c[k] * x[m] * scale;
      }
      c.swap(next);
    }
    for (int i = 0; i < n; ++i) {
      double sum = 0, xi = 1, lo = 1;  // x_i^(k+1) and (-1)^(k+1), built up as k grows
      for (size_t k = 0; k < c.size(); ++k) {
        xi *= x[i];
        lo *= -1;
        sum += c[k] * (xi - lo) / double(k + 1);
      }
      q[i][j] = sum;
    }
  }
}

}  // namespace

const SpectralIntegration& spectralIntegration() {
  static const SpectralIntegration q = [] {
    SpectralIntegration r;
    lagrangeIntegrals<7>(GaussKronrod7::node, r.k7);
    const double g3[3] = {GaussKronrod7::node[1], GaussKronrod7::node[3], GaussKronrod7::node[5]};
    lagrangeIntegrals<3>(g3, r.g3);
    return r;
  }();
  return q;
}

}  // namespace vs
