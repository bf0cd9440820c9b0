#include "transfer_function.h"

#include <algorithm>
#include <cmath>

namespace vs {

glm::dvec4 TransferFunction::evaluateKeys(double x) const {
  if (keys.empty()) return glm::dvec4(0.0);
  if (x <= keys.front().intensity) return keys.front().rgba;
  if (x >= keys.back().intensity) return keys.back().rgba;
  // First key strictly above x; keys are sorted so the segment is [k-1, k].
  auto it = std::upper_bound(keys.begin(), keys.end(), x,
                             [](double v, const TransferKey& k) { return v < k.intensity; });
  const TransferKey& b = *it;
  const TransferKey& a = *(it - 1);
  double w = b.intensity - a.intensity;
  double f = w > 0 ? (x - a.intensity) / w : 1.0;
  return a.rgba * (1.0 - f) + b.rgba * f;
}

std::vector<glm::vec4> TransferFunction::buildTable() const {
  std::vector<glm::vec4> table(size_t(std::max(tableSize, 1)));
  for (size_t j = 0; j < table.size(); ++j)
    table[j] = glm::vec4(evaluateKeys((double(j) + 0.5) / double(table.size())));
  return table;
}

float TransferTable::maxAlphaOver(float lo, float hi) const {
  const int n = size();
  // Lookup coordinate u = x*n - 0.5 touches entries floor(u) and floor(u)+1 (clamped).
  int j0 = int(std::floor(std::clamp(lo, 0.0f, 1.0f) * float(n) - 0.5f)) - 1;
  int j1 = int(std::floor(std::clamp(hi, 0.0f, 1.0f) * float(n) - 0.5f)) + 2;
  j0 = std::clamp(j0, 0, n - 1);
  j1 = std::clamp(j1, 0, n - 1);
  float m = 0.0f;
  for (int j = j0; j <= j1; ++j) m = std::max(m, entries[size_t(j)].a);
  return m;
}

}  // namespace vs
