// @brief The Pareto front of (error, time) points: a point is on it when no other point is at
// least as good in both and better in one.
#pragma once

#include <cstddef>
#include <vector>

namespace vs::sweep {

struct Cost {
  double error = 0, ms = 0;
};

// One flag per point: true on the front. Equal points are all on it (neither beats the other).
// O(n^2): a sweep has tens of points.
std::vector<bool> paretoFront(const std::vector<Cost>& points);

}  // namespace vs::sweep
