#include "sweep_cli.h"

namespace vs::sweep {

CLI::App* addSweepCommand(CLI::App& app, CliFlags& f) {
  Options& o = f.options;
  auto* sub = app.add_subcommand(
      "sweep",
      "every technique over its parameter grid: error against the exact reference and "
      "run time, the Pareto front, a report");
  sub->add_option("scene", o.scene, "scene JSON file or builtin:<name>")->required();
  sub->add_option("--technique", o.technique, "technique name or all")->capture_default_str();
  sub->add_option("--vary", o.vary,
                  "replace a default grid: key=v1,v2,... (render.step, "
                  "transfer_function.preintegrated or technique.<key>; "
                  "vectors as AxBxC; repeatable)");
  sub->add_option("--set", o.sets, "override a scene value for every point: key=value");
  sub->add_option("--size", o.size, "image size WxH (default: the scene's)");
  sub->add_option("--frames", o.frames, "timed frames per point, after a warm-up (median)")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  sub->add_option("--threads", o.threads, "worker threads (0: all)")->check(CLI::Range(0, 4096));
  sub->add_option("--out", o.outDir, "output folder (references, points, report)")
      ->capture_default_str();
  sub->add_flag("--json", o.asJson, "print the rows (or the jobs) as JSON");
  sub->add_flag("--no-plot", f.noPlot, "skip pareto.png (no matplotlib)");
  auto* list = sub->add_flag("--list-jobs", f.mode.listJobs, "print the jobs and stop");
  auto* job = sub->add_option("--job", f.mode.job, "run job N only (see --list-jobs)")
                  ->check(CLI::Range(0, 1 << 30));
  auto* merge = sub->add_flag("--merge", f.mode.merge,
                              "write the outputs from the points in --out, run nothing");
  list->excludes(job)->excludes(merge);
  job->excludes(merge);
  return sub;
}

int runSweepCommand(CliFlags& f) {
  f.options.plot = !f.noPlot;
  return runSweep(f.options, f.mode);
}

}  // namespace vs::sweep
