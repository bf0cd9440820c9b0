#include "sweep.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "base/clock.h"
#include "base/error.h"
#include "cli/exit_codes.h"
#include "sweep_jobs.h"
#include "sweep_mpi.h"
#include "sweep_report.h"

namespace vs::sweep {
namespace {

using nlohmann::json;

// A progress line on stderr when it is a terminal: the job about to run and the time so far.
class JobProgress {
 public:
  JobProgress() : tty_(::isatty(STDERR_FILENO) != 0), start_(Clock::now()) {}
  ~JobProgress() {
    if (tty_ && printed_) std::fprintf(stderr, "\r\033[K");
  }
  void operator()(size_t job, size_t jobs, const std::string& what) {
    if (!tty_) return;
    printed_ = true;
    const double s = std::chrono::duration<double>(Clock::now() - start_).count();
    std::fprintf(stderr, "\r\033[Ksweep: job %zu/%zu %s (%.0f s)", job + 1, jobs, what.c_str(), s);
    std::fflush(stderr);
  }

 private:
  bool tty_, printed_ = false;
  Clock::time_point start_;
};

json jobsJson(const Plan& plan) {
  json jobs = json::array();
  for (size_t j = 0; j < plan.jobCount(); ++j)
    jobs.push_back({{"job", j},
                    {"kind", j < plan.references.size() ? "reference" : "point"},
                    {"describe", plan.describeJob(j)},
                    {"done", jobDone(plan, j)}});
  return jobs;
}

int listJobs(const Plan& plan, bool asJson) {
  if (asJson) {
    std::cout << json({{"command", "sweep"}, {"jobs", jobsJson(plan)}}).dump(2) << "\n";
    return exit_code::kOk;
  }
  for (size_t j = 0; j < plan.jobCount(); ++j)
    std::printf("%zu %s%s\n", j, plan.describeJob(j).c_str(), jobDone(plan, j) ? " (done)" : "");
  return exit_code::kOk;
}

void printSummary(const json& result, const json& counts, bool asJson) {
  if (asJson) {
    json j = result;
    j["jobs_run"] = counts;
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::printf("%-24s %-40s %10s %10s %10s %11s %10s  %s\n", "technique", "parameters", "ms build",
              "ms render", "ms total", "colour RMSE", "S RMSE", "front");
  for (const auto& r : result["rows"]) {
    const std::string params =
        r["axis"].get<std::string>().empty()
            ? std::string("scene values")
            : r["axis"].get<std::string>() + "=" + r["value"].get<std::string>();
    std::printf("%-24s %-40s %10.1f %10.1f %10.1f %11.3e %10.3e  %s\n",
                r["technique"].get<std::string>().c_str(), params.c_str(),
                r["ms_build"].get<double>(), r["ms_render"].get<double>(),
                r["ms_total"].get<double>(), r["metrics"]["colour_rmse"].get<double>(),
                r["metrics"]["shadow_rmse"].get<double>(), r["pareto"].get<bool>() ? "*" : "");
  }
}

}  // namespace

int runSweep(const Options& options, const RunMode& mode) {
  // Bad flags and an unusable folder are refused before the volume loads.
  (void)checkOptions(options);
  if (!mode.listJobs) prepareOutDir(options.outDir);
  // One prepared volume serves every point (other techniques, tau, classification).
  PreparedScene prepared = prepareScene(baseScene(options), CropTo::Content);
  const Plan plan = makePlan(options, prepared);
  if (mode.listJobs) return listJobs(plan, options.asJson);
  if (mode.job >= 0) {
    if (size_t(mode.job) >= plan.jobCount())
      throw InputError("<command line>", "--job",
                       std::to_string(mode.job) + " is past the last job (" +
                           std::to_string(plan.jobCount()) + " jobs; see --list-jobs)");
    const bool ran = runJob(plan, size_t(mode.job), prepared);
    if (options.asJson)
      std::cout << json({{"command", "sweep"},
                         {"job", mode.job},
                         {"describe", plan.describeJob(size_t(mode.job))},
                         {"ran", ran}})
                       .dump(2)
                << "\n";
    return exit_code::kOk;
  }
  json counts = {{"references", 0}, {"points", 0}};
  if (mode.merge) {
    printSummary(mergeSweep(plan), counts, options.asJson);
    return exit_code::kOk;
  }
  auto job = [&](size_t j) {
    const bool ran = runJob(plan, j, prepared);
    if (!ran) return;
    json& n = counts[j < plan.references.size() ? "references" : "points"];
    n = n.get<int>() + 1;
  };
  if (launchedByMpi())
    return runMpi(plan, job, [&] { printSummary(mergeSweep(plan), counts, options.asJson); });
  {
    JobProgress progress;
    for (size_t j = 0; j < plan.jobCount(); ++j) {
      progress(j, plan.jobCount(), plan.describeJob(j));
      job(j);
    }
  }
  printSummary(mergeSweep(plan), counts, options.asJson);
  return exit_code::kOk;
}

}  // namespace vs::sweep
