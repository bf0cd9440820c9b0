// `volshadow sweep`: every technique over its parameter grid, error against the exact reference
// and run time, the Pareto front, a report. Its flags and run are the sweep's own
// (tools/sweep/sweep_cli.h); this adds the memory budget every scene command takes.
#include <memory>

#include "cli/scene_options.h"
#include "commands/commands.h"
#include "sweep_cli.h"

namespace vs::cli {
namespace {

struct SweepArgs {
  sweep::CliFlags flags;
  SceneOptions options;  // --memory-limit alone: the sweep registers the rest
};

int runSweep(SweepArgs& args) {
  args.options.applyMemoryLimit();
  return sweep::runSweepCommand(args.flags);
}

}  // namespace

Command addSweepCommand(CLI::App& parent) {
  auto args = std::make_shared<SweepArgs>();
  CLI::App* app = sweep::addSweepCommand(parent, args->flags);
  args->options.addMemoryLimit(*app);
  return {app, [args] { return runSweep(*args); }, [args] { return args->flags.options.scene; }};
}

}  // namespace vs::cli
