// @brief A progress line on stderr for a long render: only on a terminal, only once the work has
// run over a second, at most ten updates a second, finished by a newline.
#pragma once

#include <cstddef>
#include <mutex>
#include <string>

#include "base/clock.h"

namespace vs::cli {

class Progress {
 public:
  explicit Progress(std::string label, std::string unit = "tiles");
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;
  // `done` of `total` units; callable from any worker thread (a busy line skips the update).
  void operator()(size_t done, size_t total);

 private:
  std::string label_, unit_;
  Clock::time_point start_;
  std::mutex mutex_;
  bool enabled_ = false, printed_ = false;
  double lastMs_ = 0;
};

}  // namespace vs::cli
