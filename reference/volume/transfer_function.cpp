#include "volume/transfer_function.h"

#include <algorithm>
#include <cfloat>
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

namespace {

// The smallest table: entries at intensity 0 and 1.
constexpr size_t kMinTableSize = 2;

// How far a trilinear sample of texels in [lo, hi] can lie outside [lo, hi], relative to
// hi - lo. One lerp a + t (b - a) with t in [0, 1] overshoots its ends by at most
// 2 (2u + u^2) |b - a| (u = 2^-24, the float unit roundoff; twice since the last rounding goes
// to the float nearest, and b is one), and three nested lerps by under 13u (hi - lo). 64 float
// epsilons (128u) leave a wide margin and cover a double build too. Texels all equal give
// exactly their value (a + t * 0 = a): the slack is 0 there.
constexpr double kSampleRangeSlack = 64.0 * FLT_EPSILON;

}  // namespace

double sampleUpperBound(float lo, float hi) {
  return double(hi) + kSampleRangeSlack * (double(hi) - double(lo));
}

std::vector<glm::vec4> TransferFunction::buildTable() const {
  std::vector<glm::vec4> table(std::max(size_t(std::max(tableSize, 0)), kMinTableSize));
  const double last = double(table.size() - 1);
  for (size_t j = 0; j < table.size(); ++j) table[j] = glm::vec4(evaluateKeys(double(j) / last));
  return table;
}

EntryRange TransferTable::entriesWeighed(float lo, float hi) const {
  const int n = size();
  const double slack = kSampleRangeSlack * (double(hi) - double(lo));
  // The lookup u = x (n - 1) returns e[floor(u)] + f (e[floor(u) + 1] - e[floor(u)]) with
  // f = u - floor(u): entry floor(u) always counts, entry floor(u) + 1 only when f > 0. Over
  // u in [uLo, uHi] that is entries floor(uLo) .. ceil(uHi), clamped. The float rounding of
  // x (n - 1) moves u by under an ulp, never across an integer (integers are floats).
  const double uLo = (double(lo) - slack) * double(n - 1);
  const double uHi = (double(hi) + slack) * double(n - 1);
  return {int(std::clamp(std::floor(uLo), 0.0, double(n - 1))),
          int(std::clamp(std::ceil(uHi), 0.0, double(n - 1)))};
}

float TransferTable::maxAlphaOver(float lo, float hi) const {
  const EntryRange e = entriesWeighed(lo, hi);
  float m = 0.0f;
  for (int j = e.first; j <= e.last; ++j) m = std::max(m, entries[size_t(j)].a);
  return m;
}

NonZeroAlphaQuery::NonZeroAlphaQuery(const TransferTable& table)
    : table_(&table), positiveBefore_(table.entries.size() + 1, 0) {
  for (size_t j = 0; j < table.entries.size(); ++j)
    positiveBefore_[j + 1] = positiveBefore_[j] + (table.entries[j].a > 0.0f ? 1 : 0);
}

}  // namespace vs
