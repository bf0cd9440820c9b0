#include "sweep_pareto.h"

namespace vs::sweep {

std::vector<bool> paretoFront(const std::vector<Cost>& points) {
  std::vector<bool> front(points.size(), true);
  for (std::size_t i = 0; i < points.size(); ++i)
    for (std::size_t j = 0; j < points.size() && front[i]; ++j) {
      const Cost &a = points[j], &b = points[i];
      const bool noWorse = a.error <= b.error && a.ms <= b.ms;
      const bool better = a.error < b.error || a.ms < b.ms;
      if (j != i && noWorse && better) front[i] = false;
    }
  return front;
}

}  // namespace vs::sweep
