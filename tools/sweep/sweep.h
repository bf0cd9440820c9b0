// @brief `volshadow sweep`: every technique over its parameter grid on one scene, timed and
// measured against the exact reference, into DIR (see README, "Error against run time").
#pragma once

#include "sweep_plan.h"

namespace vs::sweep {

struct RunMode {
  bool listJobs = false;  // print the jobs and stop
  int job = -1;           // run job N only (>= 0)
  bool merge = false;     // write the outputs from the points in DIR, run nothing
};

// Returns the exit code; bad input throws InputError (exit 1 through the caller).
int runSweep(const Options& options, const RunMode& mode);

}  // namespace vs::sweep
