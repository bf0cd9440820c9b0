// @brief The MPI driver: under `mpirun -np K volshadow sweep ...` the ranks share the jobs
// (references first, round robin, then points) and rank 0 merges. Built with VOLSHADOW_MPI
// (ON when CMake finds MPI); without it a launch under mpirun is refused, since K ranks would
// each run the whole sweep into the same DIR.
#pragma once

#include <functional>

#include "sweep_plan.h"

namespace vs::sweep {

// True when an MPI launcher started this process among several ranks (OpenMPI's or PMI's
// world size over 1).
bool launchedByMpi();

// Runs `job(j)` for this rank's share of jobs [0, references) and then of the points, with a
// check between the phases (a point needs its references); then `merge()` on rank 0. Returns
// the exit code, the same on every rank (the largest any rank had).
int runMpi(const Plan& plan, const std::function<void(size_t)>& job,
           const std::function<void()>& merge);

}  // namespace vs::sweep
