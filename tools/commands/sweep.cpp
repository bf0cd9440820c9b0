// `volshadow sweep`: every technique over its parameter grid, error against the exact reference
// and run time, the Pareto front, a report (tools/sweep/sweep.h runs it).
#include "sweep.h"

#include <memory>

#include "cli/scene_options.h"
#include "commands/commands.h"

namespace vs::cli {
namespace {

constexpr int kMaxFrames = 10000;
constexpr int kMaxJob = 1 << 30;

struct SweepArgs {
  sweep::Options options;  // the sweep's own flags
  sweep::RunMode mode;
  bool noPlot = false;
  SceneOptions scene;  // the scene, --set, --threads, --json and --memory-limit
};

void addGridOptions(CLI::App& app, SweepArgs& a) {
  sweep::Options& o = a.options;
  a.scene.addScene(app);
  app.add_option("--technique", o.technique, "technique name or all")->capture_default_str();
  app.add_option("--vary", o.vary,
                 "replace a default grid: key=v1,v2,... (render.step, "
                 "transfer_function.preintegrated or technique.<key>; "
                 "vectors as AxBxC; repeatable)");
  a.scene.addSets(app, "override a scene value for every point: key=value");
  app.add_option("--size", o.size, "image size WxH (default: the scene's)");
  app.add_option("--frames", o.frames, "timed frames per point, after a warm-up (median)")
      ->check(CLI::Range(1, kMaxFrames))
      ->capture_default_str();
  a.scene.addThreads(app);
  app.add_option("--out", o.outDir, "output folder (references, points, report)")
      ->capture_default_str();
  a.scene.addJson(app, "print the rows (or the jobs) as JSON");
}

void addRunModeOptions(CLI::App& app, SweepArgs& a) {
  app.add_flag("--no-plot", a.noPlot, "skip pareto.png (no matplotlib)");
  auto* list = app.add_flag("--list-jobs", a.mode.listJobs, "print the jobs and stop");
  auto* job = app.add_option("--job", a.mode.job, "run job N only (see --list-jobs)")
                  ->check(CLI::Range(0, kMaxJob));
  auto* merge = app.add_flag("--merge", a.mode.merge,
                             "write the outputs from the points in --out, run nothing");
  list->excludes(job)->excludes(merge);
  job->excludes(merge);
}

int runSweep(SweepArgs& a) {
  a.scene.applyMemoryLimit();
  sweep::Options& o = a.options;
  o.scene = a.scene.scene;
  o.sets = a.scene.sets;
  o.threads = a.scene.threads;
  o.asJson = a.scene.asJson;
  o.plot = !a.noPlot;
  return sweep::runSweep(o, a.mode);
}

}  // namespace

Command addSweepCommand(CLI::App& parent) {
  auto args = std::make_shared<SweepArgs>();
  CLI::App* app = parent.add_subcommand(
      "sweep",
      "every technique over its parameter grid: error against the exact reference and "
      "run time, the Pareto front, a report");
  addGridOptions(*app, *args);
  addRunModeOptions(*app, *args);
  args->scene.addMemoryLimit(*app);
  return {app, [args] { return runSweep(*args); }, [args] { return args->scene.scene; }};
}

}  // namespace vs::cli
