// @brief Running the sweep's jobs into DIR: references cached under DIR/references (one file
// set per key, reused by every later run that needs the same image) and points under
// DIR/points, each written atomically with its images, so an interrupted sweep keeps what it
// finished and a re-run does only what is missing.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "sweep_plan.h"

namespace vs::sweep {

// Creates DIR and its subfolders; throws InputError naming --out when it cannot.
void prepareOutDir(const std::string& outDir);

std::string referencePath(const Plan& plan, size_t reference, const std::string& ext);
std::string pointPath(const Plan& plan, size_t point, const std::string& suffix);

// True when the job's files are in DIR (a reference whose recorded scene matches its key's).
bool jobDone(const Plan& plan, size_t job);

// Runs job `job` (a reference, or a point and the references it needs) unless it is done;
// `prepared` is the sweep's base scene, whose scene the job replaces. True when it ran.
bool runJob(const Plan& plan, size_t job, PreparedScene& prepared);

// A point's record as written (throws InputError naming the file when it is missing or bad).
nlohmann::json readPoint(const Plan& plan, size_t point);

}  // namespace vs::sweep
