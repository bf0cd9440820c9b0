#include "cli/progress.h"

#include <unistd.h>

#include <cstdio>

namespace vs::cli {
namespace {
constexpr double kQuietMs = 1000.0;    // no line for work shorter than this
constexpr double kIntervalMs = 100.0;  // between two updates of the line
}  // namespace

Progress::Progress(std::string label, std::string unit)
    : label_(std::move(label)), unit_(std::move(unit)), start_(Clock::now()) {
  enabled_ = ::isatty(STDERR_FILENO) != 0;
}

Progress::~Progress() {
  if (printed_) std::fprintf(stderr, "\n");
}

void Progress::operator()(size_t done, size_t total) {
  if (!enabled_) return;
  std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock()) return;
  double ms = msSince(start_);
  if (ms < kQuietMs || (ms - lastMs_ < kIntervalMs && done != total)) return;
  lastMs_ = ms;
  printed_ = true;
  std::fprintf(stderr, "\r%s: %5.1f%% (%zu/%zu %s) %.1f s", label_.c_str(),
               100.0 * double(done) / double(total), done, total, unit_.c_str(), ms * 1e-3);
  std::fflush(stderr);
}

}  // namespace vs::cli
