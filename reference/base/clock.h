// @brief Wall-clock timing of the stages every command reports (in milliseconds).
#pragma once

#include <chrono>

namespace vs {

using Clock = std::chrono::steady_clock;

// Milliseconds from `t0` to now.
inline double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

}  // namespace vs
